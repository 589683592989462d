"""Gymnasium environments: importing this registers ``xytable/XYTable-v0`` (:class:`.table.XYTableEnv`)."""

from __future__ import annotations

import gymnasium

ENV_ID = "xytable/XYTable-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="xytable.envs.table:XYTableEnv")

from xytable.envs.table import OBSERVATION, XYTableEnv  # noqa: E402

__all__ = ["ENV_ID", "OBSERVATION", "XYTableEnv"]

"""Gymnasium environments: importing this registers ``xytable/XYTable-v0``: one table
(:class:`.table.XYTableEnv`, ``gymnasium.make``) or many stepped at once (:class:`.vector.XYTableVectorEnv`,
``gymnasium.make_vec``)."""

from __future__ import annotations

import gymnasium

from xytable.sim.bounds import MAX_SAMPLES

ENV_ID = "xytable/XYTable-v0"
# The longest episode a run allows (less the sample the reset runs): every episode truncates itself at its
# duration_s, and a time limit of the default 1 s (3999 steps) would silently cut a longer one short.
MAX_EPISODE_STEPS = MAX_SAMPLES - 1

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="xytable.envs.table:XYTableEnv",
        vector_entry_point="xytable.envs.vector:XYTableVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )

from xytable.envs.table import OBSERVATION, OBSERVATION_MOTOR, XYTableEnv  # noqa: E402
from xytable.envs.vector import XYTableVectorEnv  # noqa: E402

__all__ = ["ENV_ID", "MAX_EPISODE_STEPS", "OBSERVATION", "OBSERVATION_MOTOR", "XYTableEnv", "XYTableVectorEnv"]

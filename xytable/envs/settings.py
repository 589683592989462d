"""The environment's own settings, apart from the run it steps: what dm_control calls ``environment_kwargs``.

The run (the path, the plant and its friction, the servo, the compensator,
the duration) is a :class:`~xytable.sim.scenario.Scenario`, the task; these
say how an agent meets it: how long an action is held, what it is rewarded
for, how the spaces are typed and scaled, and how long each reset warms up.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.core.validate import InputError, InputTypeError, check_number
from xytable.envs.rewards import RewardKind, reward_kind

DTYPES = {"float64": np.float64, "float32": np.float32}


def _dtype(dtype: Any) -> type:
    for name, kind in DTYPES.items():
        if dtype in (name, kind) or (isinstance(dtype, np.dtype) and dtype == kind):
            return kind
    raise InputError(f"dtype must be one of {', '.join(DTYPES)}, got {dtype!r}")


@dataclass(frozen=True)
class EnvSettings:
    """The env-only arguments of :class:`~xytable.envs.table.XYTableEnv` and the batched environment, checked
    when made; ``dtype`` becomes the numpy type and ``reward`` its :class:`~xytable.envs.rewards.RewardKind`.

    ``action_repeat`` samples (250 us each) per action; ``reward`` a name of
    :data:`~xytable.envs.rewards.REWARDS`; ``reward_scale_per_m`` the reward per m of error (1e6: um);
    ``warmup_s`` the time (s) each reset runs with no action; ``dtype`` the spaces' (float64 or float32);
    ``normalize`` actions over the amplifier's limit and observations over the travel, 1 m/s and that limit;
    ``observe_motor`` adds the compliant table's motor position to the observation
    (:data:`~xytable.envs.episode.OBSERVATION_MOTOR`).
    """

    action_repeat: int = 1
    reward: str | RewardKind = "contour"
    reward_scale_per_m: float = 1e6
    warmup_s: float = 0.0
    dtype: Any = "float64"
    normalize: bool = False
    observe_motor: bool = False

    def __post_init__(self) -> None:
        repeat = self.action_repeat
        if isinstance(repeat, bool) or not isinstance(repeat, int | np.integer) or repeat < 1:
            raise InputError(f"action_repeat must be a positive integer, got {repeat!r}")
        check_number("XYTableEnv", "reward_scale_per_m", self.reward_scale_per_m, positive=True, allow_zero=False)
        if not isinstance(self.normalize, bool):
            raise InputTypeError(f"normalize must be True or False, got {self.normalize!r}")
        if not isinstance(self.observe_motor, bool):
            raise InputTypeError(f"observe_motor must be True or False, got {self.observe_motor!r}")
        check_number("XYTableEnv", "warmup_s", self.warmup_s, positive=True)
        object.__setattr__(self, "action_repeat", int(repeat))
        object.__setattr__(self, "reward_scale_per_m", float(self.reward_scale_per_m))
        object.__setattr__(self, "warmup_s", float(self.warmup_s))
        object.__setattr__(self, "dtype", _dtype(self.dtype))
        object.__setattr__(self, "reward", reward_kind(self.reward))

    @property
    def reward_kind(self) -> RewardKind:
        assert isinstance(self.reward, RewardKind)  # __post_init__ made it one
        return self.reward


NAMES = tuple(f.name for f in dataclasses.fields(EnvSettings))

"""The X-Y table as a Gymnasium environment: the agent adds a compensating force to the servo's command.

* **Action**: the force (N) per axis added to the command, within the
  amplifier's limit (±142 N at the carriage).  The servo, the friction and the
  plant run between actions on the compiled engine, one action per 250 µs
  sample, or held for ``action_repeat`` samples.
* **Observation** (float64, SI units, 10 values): the measured position (m)
  and velocity (m/s) of X and Y as the chosen sensors read them, the
  reference position and velocity, and the last command (N), each (X, Y).
* **Reward**: minus the contour error in µm (``reward_scale_per_m`` = 1e6),
  averaged over the samples of the step: the distance of the true position
  from the commanded path (exact for the circle and the polygons), the error
  that shapes the part and that G measures.  A divergence costs the whole
  travel once.
* **Episode**: the path (a registry name and ``path_params``) for
  ``duration_s``; it is truncated at the end and terminated if the loop
  diverges (``info["error"]`` says why).
* **Domain randomisation**: each reset draws a friction scale from
  ``friction_scale_range`` and a per-axis spread of ``friction_spread_pct``
  (seeded from the env's generator), on any plant friction law.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from xytable.analysis.contour import PathDistance
from xytable.core.validate import InputError, InputTypeError, check_number
from xytable.engine import layout as L
from xytable.engine.errors import DivergenceError
from xytable.engine.plants import MujocoPlant
from xytable.physics.params import Params
from xytable.physics.variation import Variation
from xytable.sim.simulation import Simulation

OBSERVATION = ("x_meas_m", "y_meas_m", "x_vel_meas_m_s", "y_vel_meas_m_s", "x_ref_m", "y_ref_m",
               "x_ref_vel_m_s", "y_ref_vel_m_s", "x_command_n", "y_command_n")  # fmt: skip


def _checked(action_repeat: Any, scale_range: Any, spread_pct: Any, reward_scale: Any) -> tuple[float, float]:
    """The constructor's numbers, refused by name when made (not at the first reset); the scale range."""
    if isinstance(action_repeat, bool) or not isinstance(action_repeat, int) or action_repeat < 1:
        raise InputError(f"action_repeat must be a positive integer, got {action_repeat!r}")
    if not isinstance(scale_range, tuple | list) or len(scale_range) != 2:
        raise InputTypeError(f"friction_scale_range must be (lo, hi), got {scale_range!r}")
    for name, value in zip(("lo", "hi"), scale_range, strict=True):
        check_number("friction_scale_range", name, value, positive=True, allow_zero=False)
    lo, hi = (float(v) for v in scale_range)
    if not lo <= hi:
        raise InputError(f"friction_scale_range must be (lo, hi) with 0 < lo <= hi, got {scale_range!r}")
    check_number("XYTableEnv", "reward_scale_per_m", reward_scale, positive=True, allow_zero=False)
    check_number("XYTableEnv", "friction_spread_pct", spread_pct, positive=True)
    try:
        Variation(spread_pct=spread_pct)
    except InputError as exc:
        raise InputError(f"friction_spread_pct {spread_pct:g}: {exc}") from None
    return lo, hi


class XYTableEnv(gymnasium.Env):
    """See the module docstring; the constructor's arguments are the scenario and its randomisation."""

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        path: str = "circle",
        *,
        path_params: dict[str, float] | None = None,
        duration_s: float | None = 1.0,
        friction: Any = "karnopp",
        sensors: str = "paper",
        compensator: Any = "none",
        friction_scale_range: tuple[float, float] = (1.0, 1.0),
        friction_spread_pct: float = 0.0,
        action_repeat: int = 1,
        params: Params | None = None,
        engine: str = "auto",
        reward_scale_per_m: float = 1e6,
    ) -> None:
        lo, hi = _checked(action_repeat, friction_scale_range, friction_spread_pct, reward_scale_per_m)
        self.params = (params or Params()).with_changes(controller={"sensors": sensors})
        if params is not None and params.controller_y is not None:
            self.params = self.params.with_changes(controller_y={"sensors": sensors})
        self.scenario = {"path": path, "duration_s": duration_s, "friction": friction, "compensator": compensator,
                         **(path_params or {})}  # fmt: skip
        self.friction_scale_range = (lo, hi)
        self.friction_spread_pct = float(friction_spread_pct)
        self.action_repeat = action_repeat
        self.reward_scale_per_m = float(reward_scale_per_m)
        self._plant = MujocoPlant(self.params, engine=engine)
        limit = self.params.force_limit_n
        self.action_space = spaces.Box(-limit, limit, shape=(2,), dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(len(OBSERVATION),), dtype=np.float64)
        self.sim: Simulation | None = None
        for scale in (hi, lo):  # both ends of the randomisation checked now (breakaway, ...), not at a reset
            try:
                self._new_sim(Variation(scale=scale, spread_pct=self.friction_spread_pct))
            except InputError as exc:
                raise InputError(f"friction_scale_range {scale:g}: {exc}") from None
        self._distance = PathDistance(self.sim.path, self.params.controller.sample_s)  # type: ignore[union-attr]

    def _new_sim(self, variation: Variation) -> None:
        if self.sim is not None:
            self.sim.close()
        sc = dict(self.scenario)
        path, duration, friction, compensator = (sc.pop(k) for k in ("path", "duration_s", "friction", "compensator"))
        self.sim = Simulation(path, compensator=compensator, friction=friction, plant=self._plant, duration_s=duration,
                              params=self.params, variation=variation, **sc)  # fmt: skip
        ctx = self.sim.setup.ctx
        self._held = (int(ctx[L.AXIS_X]) + L.HELD, int(ctx[L.AXIS_Y]) + L.HELD)  # the commands' words

    def _observation(self) -> np.ndarray:
        """The last sample's row of the record and reference, and the held commands: :data:`OBSERVATION`."""
        sim = self.sim
        k = sim.samples_done - 1  # type: ignore[union-attr]
        row, ref, ctx = sim.setup.rec[k], sim.setup.inp[k], sim.setup.ctx  # type: ignore[union-attr]
        obs = np.empty(len(OBSERVATION))
        obs[0:4] = row[L.R_XM_X : L.R_VM_Y + 1]
        obs[4:8] = ref[L.IN_X : L.IN_VY + 1]
        obs[8], obs[9] = ctx[self._held[0]], ctx[self._held[1]]
        return obs

    def _reward(self, first: int, last: int) -> float:
        pos = self.sim.setup.rec[first:last, L.R_POS_X : L.R_POS_Y + 1]  # type: ignore[union-attr]
        return -float(np.mean(self._distance(pos))) * self.reward_scale_per_m

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        lo, hi = self.friction_scale_range
        scale = float(self.np_random.uniform(lo, hi)) if hi > lo else lo
        spread_seed = int(self.np_random.integers(2**31))
        self._new_sim(Variation(scale=scale, spread_pct=self.friction_spread_pct, seed=spread_seed))
        self.sim.advance(1)  # type: ignore[union-attr]
        return self._observation(), {"friction_scale": scale, "friction_seed": spread_seed}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        sim = self.sim
        if sim is None:
            raise RuntimeError("call reset() before step()")
        first = sim.samples_done
        force = np.clip(np.asarray(action, dtype=float).reshape(2), -self.params.force_limit_n,
                        self.params.force_limit_n)  # fmt: skip
        sim.set_action(force)
        try:
            sim.advance(self.action_repeat)
        except DivergenceError as exc:  # the run is over; the penalty is a contour error of the whole travel
            penalty = -self.reward_scale_per_m * self.params.table.travel_m
            return self._observation(), penalty, True, False, {"error": str(exc)}
        reward = self._reward(first, sim.samples_done)
        return self._observation(), reward, False, sim.done, {}

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None

"""What the serial and the batched environment share: the episode, its spaces, and the observation, reward and
info of a batch of tables.

Both environments compute these from the same arrays with the same
functions (the serial one as a batch of one), so the batched environment
gives the serial one's numbers bit for bit on the same seeds.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from xytable.analysis.contour import PathDistance
from xytable.core.validate import InputError, InputTypeError, check_number
from xytable.engine import words as W
from xytable.engine.plants import AnalyticPlant, make_plant
from xytable.envs.rewards import ideal_positions, reward_kind
from xytable.physics.params import Params
from xytable.physics.variation import Variation
from xytable.sim.reference import reference
from xytable.sim.scenario import Scenario
from xytable.sim.scenario_checks import resolved

OBSERVATION = (
    "x_meas_m",
    "y_meas_m",
    "x_vel_meas_m_s",
    "y_vel_meas_m_s",
    "x_ref_m",
    "y_ref_m",
    "x_ref_vel_m_s",
    "y_ref_vel_m_s",
    "x_command_n",
    "y_command_n",
)
VELOCITY_SCALE_M_S = 1.0  # a normalised velocity's unit: the fastest feed of the circle grid (1 m/s)
DTYPES = {"float64": np.float64, "float32": np.float32}
# the scenario's own arguments, which path_params (the path's fields) may not set behind the env's back
RESERVED = {"path", "duration_s", "friction", "compensator", "plant", "engine", "params", "variation", "metrics"}
RENDER_MODES = ("rgb_array",)


def check_render_mode(render_mode: Any) -> str | None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise InputError(f"unknown render_mode {render_mode!r}: choose one of {', '.join(RENDER_MODES)}, or None")
    return render_mode


def _dtype(dtype: Any) -> type:
    for name, kind in DTYPES.items():
        if dtype in (name, kind) or (isinstance(dtype, np.dtype) and dtype == kind):
            return kind
    raise InputError(f"dtype must be one of {', '.join(DTYPES)}, got {dtype!r}")


def _check_randomisation(action_repeat: Any, scale_range: Any, spread_pct: Any, reward_scale: Any) -> None:
    if isinstance(action_repeat, bool) or not isinstance(action_repeat, int | np.integer) or action_repeat < 1:
        raise InputError(f"action_repeat must be a positive integer, got {action_repeat!r}")
    if not isinstance(scale_range, tuple | list) or len(scale_range) != 2:
        raise InputTypeError(f"friction_scale_range must be (lo, hi), got {scale_range!r}")
    for name, value in zip(("lo", "hi"), scale_range, strict=True):
        check_number("friction_scale_range", name, value, positive=True, allow_zero=False)
    if not float(scale_range[0]) <= float(scale_range[1]):
        raise InputError(f"friction_scale_range must be (lo, hi) with 0 < lo <= hi, got {scale_range!r}")
    check_number("XYTableEnv", "reward_scale_per_m", reward_scale, positive=True, allow_zero=False)
    check_number("XYTableEnv", "friction_spread_pct", spread_pct, positive=True)
    try:
        Variation(spread_pct=spread_pct)
    except InputError as exc:
        raise InputError(f"friction_spread_pct {spread_pct:g}: {exc}") from None


class Episode:
    """One episode's definition, checked when made (not at the first reset): the scenario, its randomisation,
    the spaces, and how an action becomes a force and a sample becomes an observation."""

    def __init__(
        self,
        path: str,
        *,
        path_params: dict[str, float] | None,
        duration_s: float | None,
        friction: Any,
        sensors: str,
        compensator: Any,
        friction_scale_range: tuple[float, float],
        friction_spread_pct: float,
        action_repeat: int,
        params: Params | None,
        plant: str,
        engine: str,
        reward_scale_per_m: float,
        dtype: Any,
        normalize: bool,
        warmup_s: float,
        reward: Any = "contour",
    ) -> None:
        _check_randomisation(action_repeat, friction_scale_range, friction_spread_pct, reward_scale_per_m)
        if not isinstance(normalize, bool):
            raise InputTypeError(f"normalize must be True or False, got {normalize!r}")
        if params is not None and not isinstance(params, Params):
            raise InputTypeError(f"params must be an xytable.Params, got {params!r}")
        if path_params is not None and not isinstance(path_params, dict):
            raise InputTypeError(f"path_params must be a dict of the path's fields, got {path_params!r}")
        taken = sorted(set(path_params or {}) & RESERVED)
        if taken:
            raise InputError(f"path_params {taken[0]!r} is not a field of the path: give it as the env's own argument")
        self.dtype, self.normalize = _dtype(dtype), normalize
        base = params or Params()
        both = {"controller": {"sensors": sensors}, "controller_y": {"sensors": sensors}}
        self.params = base.with_changes(
            **(both if base.controller_y is not None else {"controller": both["controller"]})
        )
        if not isinstance(plant, str):
            raise InputTypeError(f"plant must be a name (mujoco or analytic), got {plant!r}")
        self.plant = make_plant(plant, self.params, engine=engine)  # one plant for every episode: loaded once
        self.names = {
            "path": path,
            "duration_s": duration_s,
            "friction": friction,
            "compensator": compensator,
            "plant": self.plant,
            "engine": engine,
            **(path_params or {}),
        }
        self.scale_range = (float(friction_scale_range[0]), float(friction_scale_range[1]))
        self.spread_pct = float(friction_spread_pct)
        self.action_repeat, self.reward_scale_per_m = int(action_repeat), float(reward_scale_per_m)
        self.sample_s = self.params.controller.sample_s
        self.force_limit_n = self.params.force_limit_n
        travel = self.params.table.travel_m
        pos, vel, force = travel, VELOCITY_SCALE_M_S, self.force_limit_n
        self.obs_scale = np.array([pos, pos, vel, vel, pos, pos, vel, vel, force, force]) if normalize else None
        first = self.scenario(Variation(spread_pct=self.spread_pct))  # the scenario's own errors, as they are
        ends = [e for e in dict.fromkeys(self.scale_range[::-1]) if e != 1.0]  # the high end first: breakaway
        for scale in ends:  # then each end of the randomisation, now rather than at a reset
            try:
                self.scenario(Variation(scale=scale, spread_pct=self.spread_pct))
            except InputError as exc:
                raise InputError(f"friction_scale_range {scale:g}: {exc}") from None
        laws = resolved(first)[0]
        self.native_friction = any(law.native for law in laws)  # MuJoCo's own: friction not known per sample
        if isinstance(self.plant, AnalyticPlant):
            self.plant.check_laws(laws)
        self.path = first.path
        self.n_samples: int = resolved(first)[2]
        self.distance = PathDistance(self.path, self.sample_s)
        self._offset_cache: dict[tuple[int, int], np.ndarray] = {}
        self.reward = reward_kind(reward)
        inputs = reference(self.path, self.n_samples, self.sample_s) if self.reward.needs_ideal_loop else None
        self.ideal = None if inputs is None else ideal_positions(self.params, inputs)
        check_number("XYTableEnv", "warmup_s", warmup_s, positive=True)
        self.reset_samples = 1 + round(float(warmup_s) / self.sample_s)  # the samples a reset runs, no action
        if self.reset_samples >= self.n_samples:
            run_s = self.n_samples * self.sample_s
            raise InputError(
                f"warmup_s {warmup_s:g} leaves no episode: the run is {self.n_samples} samples "
                f"({run_s:g} s); make duration_s longer than the warm-up"
            )

    def scenario(self, variation: Variation) -> Scenario:
        return Scenario.from_names(metrics=False, params=self.params, variation=variation, **self.names)

    def draw(self, rng: np.random.Generator) -> tuple[Variation, dict[str, Any]]:
        """A reset's friction: its scale and spread seed drawn from ``rng``, and what the reset's info says."""
        lo, hi = self.scale_range
        scale = float(rng.uniform(lo, hi)) if hi > lo else lo
        seed = int(rng.integers(2**31))
        return Variation(scale=scale, spread_pct=self.spread_pct, seed=seed), {
            "friction_scale": scale,
            "friction_seed": seed,
        }

    def spaces(self) -> tuple[spaces.Box, spaces.Box]:
        """The action and observation spaces of one table."""
        limit = 1.0 if self.normalize else self.force_limit_n
        action = spaces.Box(-limit, limit, shape=(2,), dtype=self.dtype)
        observation = spaces.Box(-np.inf, np.inf, shape=(len(OBSERVATION),), dtype=self.dtype)
        return action, observation

    @property
    def penalty(self) -> float:
        """A divergence's reward: minus the contour error of the whole travel."""
        return -self.reward_scale_per_m * self.params.table.travel_m

    @property
    def episode_steps(self) -> int:
        """Steps from a reset (which runs the first sample and the warm-up) to the truncation."""
        return math.ceil((self.n_samples - self.reset_samples) / self.action_repeat)

    def forces(self, actions: Any, shape: tuple[int, ...]) -> np.ndarray:
        """The force (N) per axis of each action, clipped to the amplifier's limit; refuses a NaN by name."""
        given = np.asarray(actions)
        if given.dtype.kind not in "fiu":
            raise InputTypeError(f"the action must be forces, numbers, got {actions!r}"[:200])
        if given.shape != shape:
            raise InputError(f"the action must have shape {shape} (a force per axis), got shape {given.shape}")
        a = given.astype(np.float64).reshape(-1, 2)
        if not np.isfinite(a).all():
            bad = int(np.argwhere(~np.isfinite(a))[0][0])
            raise InputError(f"the action must be finite forces, got {a[bad].tolist()} (table {bad})")
        if self.normalize:
            a = a * self.force_limit_n
        return np.clip(a, -self.force_limit_n, self.force_limit_n)

    def _offsets(self, n: int, rows: int) -> np.ndarray:
        """Where each of ``n`` runs' records starts in their records flattened to rows."""
        key = (n, rows)
        if key not in self._offset_cache:
            self._offset_cache = {key: np.arange(n, dtype=np.intp) * rows}  # one batch size at a time
        return self._offset_cache[key]

    def observe(
        self, ctxs: np.ndarray, recs: np.ndarray, inp: np.ndarray, held: list[int], contour_m: np.ndarray
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The observation of each table (N, 10) from its last recorded sample (:data:`OBSERVATION`), and
        the info arrays: time (s), contour error (m), friction (N) and reference (m) there, sample time (s)."""
        k = W.samples_done(ctxs) - 1
        rows = recs.reshape(-1, W.RECORD_WIDTH)[k + self._offsets(len(k), recs.shape[1])]
        refs = inp[k]
        obs = np.concatenate(
            (rows[:, W.record_columns("meas")], refs[:, W.input_columns("ref_state")], ctxs[:, held]), axis=1
        )
        friction = rows[:, W.record_columns("friction")]
        if self.native_friction:  # MuJoCo's own friction: not known sample by sample
            friction = np.full_like(friction, np.nan)
        info = {
            "t_s": rows[:, W.record_columns("t")][:, 0],
            "contour_error_m": contour_m,
            "friction_n": friction,
            "ref_m": refs[:, W.input_columns("ref")],
            "sample_s": np.full(len(k), self.sample_s),
        }
        if self.obs_scale is not None:
            obs /= self.obs_scale
        return obs.astype(self.dtype, copy=False), info

    def rewards(self, recs: np.ndarray, first: np.ndarray, ran: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Minus the mean error (times ``reward_scale_per_m``) over each table's samples ``first[j]`` ..
        ``first[j] + ran[j] - 1`` (at least one), and the contour error (m) at the last of them.  The error is
        the contour error, or for a reward that needs the ideal loop (``reward="ideal"``) the distance from
        where the ideal loop would be."""
        n, width = len(first), int(ran.max(initial=1))
        flat = recs.reshape(-1, W.RECORD_WIDTH)
        if width == 1:  # one sample a step: no window to gather
            pos = flat[first + self._offsets(n, recs.shape[1]), W.record_columns("pos")]
            contour = self.distance(pos)
            if self.ideal is None:
                return -contour * self.reward_scale_per_m, contour
            gap = pos - self.ideal[first]
            return -np.hypot(gap[:, 0], gap[:, 1]) * self.reward_scale_per_m, contour
        ran = np.maximum(ran, 1)
        rows = first[:, None] + np.minimum(np.arange(width)[None, :], ran[:, None] - 1)  # (n, width) in each run
        pos = flat[(rows + self._offsets(n, recs.shape[1])[:, None]).reshape(-1), W.record_columns("pos")]
        if self.ideal is None:
            d = self.distance(pos).reshape(n, width)
            contour = d[np.arange(n), ran - 1]
        else:
            gap = pos - self.ideal[rows.reshape(-1)]
            d = np.hypot(gap[:, 0], gap[:, 1]).reshape(n, width)
            contour = self.distance(pos.reshape(n, width, 2)[np.arange(n), ran - 1])
        reward = d.mean(axis=1)
        for j in np.flatnonzero(ran != width):  # a shorter last step
            reward[j] = d[j, : ran[j]].mean()
        return -reward * self.reward_scale_per_m, contour

"""What the serial and the batched environment share: the episode, its spaces, and the observation, reward and
info of a batch of tables.

Both environments compute these from the same arrays with the same
functions (the serial one as a batch of one), so the batched environment
gives the serial one's numbers bit for bit on the same seeds.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from gymnasium import spaces

from xytable.analysis.contour import PathDistance
from xytable.core.validate import InputError, InputTypeError
from xytable.engine import words as W
from xytable.engine.plants import AnalyticPlant
from xytable.envs.randomize import Randomization
from xytable.envs.rewards import ideal_positions
from xytable.envs.settings import EnvSettings
from xytable.physics.variation import Variation
from xytable.sim.reference import reference
from xytable.sim.run import scenario_plant
from xytable.sim.scenario import Scenario
from xytable.sim.scenario_checks import resolved
from xytable.sim.scenario_key import COMPLIANT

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
# observe_motor=True appends these: the compliant table's motor position (m, in screw units), the drive record's
OBSERVATION_MOTOR = ("x_motor_m", "y_motor_m")
VELOCITY_SCALE_M_S = 1.0  # a normalised velocity's unit: the fastest feed of the circle grid (1 m/s)
RENDER_MODES = ("rgb_array",)


def check_render_mode(render_mode: Any) -> str | None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise InputError(f"unknown render_mode {render_mode!r}: choose one of {', '.join(RENDER_MODES)}, or None")
    return render_mode


def _with_plant(scenario: Scenario) -> Scenario:
    """The scenario with its plant made (once, for every episode) and without metrics, which a step-wise run
    of any length reports from ``result()``."""
    if not isinstance(scenario, Scenario):
        raise InputTypeError(f"scenario must be an xytable.Scenario, got {type(scenario).__name__}")
    if scenario.repeats != 1:
        raise InputError(
            f"run.repeats {scenario.repeats}: an episode is one run; randomize= draws what changes between episodes"
        )
    s = scenario
    plant = scenario_plant(s) if isinstance(s.plant, str) else s.plant  # a compliant one with its drive's keys
    return dataclasses.replace(s, plant=plant, metrics=False)


class Episode:
    """One episode's definition, checked when made (not at the first reset): the scenario, its randomisation,
    the spaces, and how an action becomes a force and a sample becomes an observation.

    Built from the :class:`~xytable.sim.scenario.Scenario` (the task), the env-only
    :class:`~xytable.envs.settings.EnvSettings`, and the :class:`~xytable.envs.randomize.Randomization` each
    reset draws."""

    def __init__(
        self, scenario: Scenario, settings: EnvSettings | None = None, randomize: Randomization | None = None
    ) -> None:
        self.settings = settings = EnvSettings() if settings is None else settings
        self.randomization = randomize = Randomization() if randomize is None else randomize
        self.dtype, self.normalize = settings.dtype, settings.normalize
        self.action_repeat, self.reward_scale_per_m = settings.action_repeat, settings.reward_scale_per_m
        self.reward = settings.reward_kind
        self.base = _with_plant(scenario)  # the scenario's own errors, as they are
        assert not isinstance(self.base.plant, str)  # made, once for every episode
        self.plant, self.params = self.base.plant, self.base.params
        self.sample_s = self.params.controller.sample_s
        self.force_limit_n = self.params.force_limit_n
        travel = self.params.table.travel_m
        pos, vel, force = travel, VELOCITY_SCALE_M_S, self.force_limit_n
        self.observe_motor = settings.observe_motor
        scale = [pos, pos, vel, vel, pos, pos, vel, vel, force, force] + [pos, pos] * self.observe_motor
        self.obs_scale = np.array(scale) if self.normalize else None
        self.compliant = self.plant.name in COMPLIANT  # two bodies an axis: the info adds the motor side
        if self.observe_motor and not self.compliant:
            raise InputError(
                f"observe_motor=True: the motor side is the compliant table's (plant.model compliant or "
                f"compliant-analytic), and plant.model {self.plant.name!r} has one body an axis"
            )
        randomize.check_plant(self.base)
        randomize.check_ends(self.base)  # each end of the randomisation, now rather than at a reset
        laws, _, self.n_samples = resolved(self.base)
        self.native_friction = any(law.native for law in laws)  # MuJoCo's own: friction not known per sample
        if isinstance(self.plant, AnalyticPlant):
            self.plant.check_laws(laws)
        self.path = self.base.path
        self.distance = PathDistance(self.path, self.sample_s)
        self._offset_cache: dict[tuple[int, int], np.ndarray] = {}
        inputs = reference(self.path, self.n_samples, self.sample_s) if self.reward.needs_ideal_loop else None
        self.ideal = None if inputs is None else ideal_positions(self.params, inputs)
        self.reset_samples = self._reset_samples(settings.warmup_s)

    def _reset_samples(self, warmup_s: float) -> int:
        """The samples a reset runs with no action: the first, and the warm-up's."""
        samples = 1 + round(warmup_s / self.sample_s)
        if samples >= self.n_samples:
            run_s = self.n_samples * self.sample_s
            raise InputError(
                f"warmup_s {warmup_s:g} leaves no episode: the run is {self.n_samples} samples "
                f"({run_s:g} s); make duration_s longer than the warm-up"
            )
        return samples

    def draw(self, rng: np.random.Generator) -> tuple[Scenario, dict[str, Any]]:
        """A reset's scenario, its randomised keys drawn from ``rng``, and what the reset's info says: the
        friction's scale and spread seed, and each drawn key's value by its dotted name."""
        drawn = self.randomization.draw(rng)
        s = self.base.replace(**drawn) if drawn else self.base
        v = s.variation or Variation()
        return s, {"friction_scale": v.scale, "friction_seed": v.seed, **drawn}

    def info_dtypes(self) -> dict[str, Any]:
        """The numpy type of each value :meth:`draw` puts in a reset's info."""
        return {"friction_scale": np.float64, "friction_seed": np.int64, **self.randomization.info_dtypes()}

    def spaces(self) -> tuple[spaces.Box, spaces.Box]:
        """The action and observation spaces of one table."""
        limit = 1.0 if self.normalize else self.force_limit_n
        action = spaces.Box(-limit, limit, shape=(2,), dtype=self.dtype)
        width = len(OBSERVATION) + len(OBSERVATION_MOTOR) * self.observe_motor
        observation = spaces.Box(-np.inf, np.inf, shape=(width,), dtype=self.dtype)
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
        self,
        ctxs: np.ndarray,
        recs: np.ndarray,
        inp: np.ndarray,
        held: list[int],
        contour_m: np.ndarray,
        drecs: np.ndarray | None = None,
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The observation of each table (N, 10; 12 with ``observe_motor``) from its last recorded sample
        (:data:`OBSERVATION`, then :data:`OBSERVATION_MOTOR`), and the info arrays: time (s), contour error
        (m), friction (N) and reference (m) there, sample time (s); with the compliant table's drive records
        ``drecs``, the motor's position (m, in screw units) too."""
        k = W.samples_done(ctxs) - 1
        at = k + self._offsets(len(k), recs.shape[1])
        rows = recs.reshape(-1, W.RECORD_WIDTH)[at]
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
        if drecs is not None:  # the same rows of the second record: the motor side's
            info["motor_pos_m"] = drecs.reshape(-1, W.DRIVE_WIDTH)[at, W.drive_columns("motor_pos")]
            if self.observe_motor:
                obs = np.concatenate((obs, info["motor_pos_m"]), axis=1)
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

"""The X-Y table as a Gymnasium environment: the agent adds a compensating force to the servo's command.

    env = XYTableEnv(Scenario.from_names("square", plant="analytic", duration_s=0.5, metrics=False),
                     randomize={"plant.scale": (0.8, 1.2)}, action_repeat=4)

The run is a :class:`~xytable.sim.scenario.Scenario` (the task: the path, the
plant and its friction, the servo and its sensors, the compensator, the
duration), or a path name for ``Scenario.from_names(name, duration_s=1.0,
metrics=False)``; ``randomize`` draws some of its keys per episode; the other
arguments are the environment's own (:class:`~xytable.envs.settings.EnvSettings`).

* **Action**: the force (N) per axis added to the command, within the
  amplifier's limit (±142 N at the carriage), or that force over the limit
  with ``normalize=True`` (so within ±1).  The servo, the friction and the
  plant run between actions on the compiled engine, one action per 250 µs
  sample, or held for ``action_repeat`` samples.
* **Observation** (10 values, SI units, ``float64`` or ``dtype="float32"``):
  the measured position (m) and velocity (m/s) of X and Y as the scenario's
  sensors read them, the reference position and velocity, and the last
  command (N), each (X, Y).  ``normalize=True`` divides positions by the
  travel, velocities by 1 m/s and forces by the amplifier's limit.
* **Reward**: minus the contour error in µm (``reward_scale_per_m`` = 1e6),
  averaged over the samples of the step: the distance of the true position
  from the commanded path (exact for the circle and the polygons), the error
  that shapes the part.  On the paper's circle most of it is the P loop's
  own lag (the table traces a circle 11 mm small), which G, about the
  least-squares circle, leaves out and no compensation removes;
  ``reward="ideal"`` is minus the distance from where the ideal loop (the
  same cascade, frictionless, with exact sensors) would have the table: the
  error that friction and the converters add (the kinds:
  :data:`xytable.envs.rewards.REWARDS`).  A divergence costs the whole
  travel once.
* **Info**: the time (s), the contour error (m), the friction per axis (N;
  the guideway's on the compliant table) and the reference (m) at the
  step's last sample, and the sample time (s);
  a reset's adds the friction it runs (``friction_scale``, ``friction_seed``:
  its variation's scale and spread seed) and each randomised key's draw by its
  dotted name, a divergence's its reason (``error``).
* **Episode**: the scenario's path for its duration; it is truncated at the
  end and terminated if the loop diverges.  ``warmup_s`` runs the loop that
  long with no action at each reset, so that the start-up transient (no
  compensation shortens it) is not in the rewards.  The registration's
  ``max_episode_steps`` is the longest episode a run allows, so Gymnasium's
  time limit never cuts one short; a smaller one given to ``gymnasium.make``
  truncates as it always does.
* **Plant**: the scenario's ``plant.model``, made once for every episode:
  ``"mujoco"`` (the MJCF table) or ``"analytic"`` (the twin, which the
  batched environment, :mod:`.vector`, runs), or the compliant table,
  ``"compliant"`` (MuJoCo) or ``"compliant-analytic"`` (its twin, which the
  batched environment runs too), with its ``plant.drive``,
  ``plant.feedback`` and friction split.  On the compliant table the
  observation is the same 10 values (the measurements are what the
  scenario's feedback reads: the motor's encoder, or the carriage's scale,
  for the position; the motor for the velocity), the reward and the
  rendering the carriage's, and the info adds the motor's position
  (``motor_pos_m``, m in screw units, X and Y); ``observe_motor=True``
  appends it to the observation (12 values, the last two
  :data:`~xytable.envs.episode.OBSERVATION_MOTOR`).
* **Domain randomisation**: ``randomize`` maps the plant's variation keys to
  (lo, hi) ranges, drawn at each reset from the env's seeded generator
  (:mod:`xytable.envs.randomize`): ``{"plant.scale": (0.8, 1.2), "plant.seed":
  (0, 2**31 - 1)}`` scales the friction levels and, with the scenario's
  ``plant.spread_pct``, spreads them per axis anew each episode, on any plant
  friction law.
* **Rendering**: ``render_mode="rgb_array"`` draws the table at the last
  sample offscreen (``render_size`` pixels, height and width).

The keywords of the run the environment took before (``path``,
``path_params``, ``duration_s``, ``friction``, ``sensors``, ``compensator``,
``params``, ``plant``, ``engine``, ``friction_scale_range``,
``friction_spread_pct``) still work for one release, with a
DeprecationWarning naming what replaces each (:mod:`xytable.envs.task`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np

from xytable.core.validate import InputError
from xytable.engine import words as W
from xytable.engine.errors import DivergenceError
from xytable.envs.episode import OBSERVATION, OBSERVATION_MOTOR, RENDER_MODES, Episode, check_render_mode
from xytable.envs.settings import EnvSettings
from xytable.envs.task import split, task
from xytable.sim.scenario import Scenario
from xytable.sim.simulation import Simulation

__all__ = ["OBSERVATION", "OBSERVATION_MOTOR", "XYTableEnv"]

PLAYBACK_FPS = 50.0  # frames per second a recorded video plays at, at most: what every player takes


class XYTableEnv(gymnasium.Env):
    """The X-Y table as a Gymnasium environment: the agent adds a compensating force to the servo's command.

    An action is the force (N) per axis added to the command, held for ``action_repeat`` 250 us samples; the
    observation is the 10 values of :data:`OBSERVATION` (measured position and velocity, reference position
    and velocity, last command, each X and Y, SI units); the reward is minus the mean contour error in um over
    the step's samples.  An episode runs the scenario for its duration and is truncated at its end, terminated
    with a penalty of the whole travel if the loop diverges.  See the module docstring for the details.
    ``gymnasium.make("xytable/XYTable-v0", scenario=..., randomize=...)`` makes one.

    Parameters
    ----------
    scenario : str or Scenario, optional
        The run (path, plant, friction, servo and sensors, compensator, duration in s): an
        :class:`xytable.Scenario`, or a registered path name for ``Scenario.from_names(name, duration_s=1.0,
        metrics=False)``; default ``"circle"``.  Its ``plant.model`` is made once, for every episode.
    randomize : dict, optional
        Dotted keys of the plant's friction variation and the (lo, hi) range each reset draws each from:
        ``{"plant.scale": (0.8, 1.2), "plant.seed": (0, 2**31 - 1)}`` (see :mod:`xytable.envs.randomize`).
    action_repeat : int, default 1
        Samples each action is held for.
    reward : {"contour", "ideal"}, default "contour"
        Minus the contour error, or minus the distance from where the ideal loop (frictionless, exact sensors)
        would have the table: the error that friction and the converters add.
    reward_scale_per_m : float, default 1e6
        The reward per m of error (1e6: in um).
    warmup_s : float, default 0.0
        Time (s) the loop runs with no action at each reset, so that the start-up transient is not rewarded.
    dtype : {"float64", "float32"}, default "float64"
        The spaces' dtype.
    normalize : bool, default False
        Actions as fractions of the amplifier's limit (142 N), observations divided by the travel (m), 1 m/s
        and that limit.
    observe_motor : bool, default False
        On the compliant table, append the motor's position (m, in screw units, X and Y:
        :data:`~xytable.envs.episode.OBSERVATION_MOTOR`) to the observation, 12 values; refused on the rigid one.
    render_mode : {"rgb_array"}, optional
        Draw the table at the last sample offscreen.
    render_size : tuple of int, default (480, 640)
        (height, width) of a frame in pixels, each 16..4096.
    **deprecated
        The keywords of the run taken before (``path``, ``duration_s``, ``sensors``, ``friction_scale_range``,
        ...; the module docstring lists them): a DeprecationWarning naming what replaces each.

    Raises
    ------
    InputError
        A bad value (an unknown render mode, reward or dtype, a render size out of bounds, a randomised key
        that is unknown or not drawn per episode, a range that is not (lo, hi) with lo <= hi, a ``warmup_s``
        that leaves no episode, a scenario of several repeats, ``observe_motor`` on the rigid table, an unknown
        argument), or a scenario that cannot run, at either end of a range (named by its key).
    InputTypeError
        A value of the wrong type.

    Examples
    --------
    >>> import numpy as np
    >>> from xytable import Scenario
    >>> from xytable.envs import XYTableEnv
    >>> s = Scenario.from_names("circle", duration_s=0.2, plant="analytic", metrics=False)
    >>> env = XYTableEnv(s, randomize={"plant.scale": (0.8, 1.2)}, action_repeat=4)
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, env.action_space.shape, sorted(info)[:3]
    ((10,), (2,), ['contour_error_m', 'friction_n', 'friction_scale'])
    >>> bool(0.8 <= info["plant.scale"] <= 1.2), info["plant.scale"] == info["friction_scale"]
    (True, True)
    >>> obs, reward, terminated, truncated, info = env.step(np.array([1.0, -1.0]))   # N
    >>> bool(reward <= 0.0), terminated, truncated, info["t_s"]                     # s
    (True, False, False, 0.001)
    >>> env.close()
    """

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": 50}  # noqa: RUF012

    def __init__(
        self,
        scenario: str | Scenario | None = None,
        *,
        randomize: Mapping[str, Any] | None = None,
        action_repeat: int = 1,
        reward: str = "contour",
        reward_scale_per_m: float = 1e6,
        warmup_s: float = 0.0,
        dtype: Any = "float64",
        normalize: bool = False,
        observe_motor: bool = False,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 640),
        **deprecated: Any,
    ) -> None:
        self.render_mode = check_render_mode(render_mode)
        settings = EnvSettings(action_repeat, reward, reward_scale_per_m, warmup_s, dtype, normalize, observe_motor)
        _, old = split("XYTableEnv", deprecated, ())
        run, randomization = task("XYTableEnv", scenario, randomize, old, plant="mujoco")
        self.episode = Episode(run, settings, randomization)
        view = _View.checked(render_size)  # checked whether it renders or not: a bad size is a bad argument
        self._view = view if render_mode else None
        ep = self.episode
        self.params, self.action_repeat = ep.params, ep.action_repeat
        # RecordVideo keeps a frame per step and plays them at render_fps: the steps' own rate is real time, but
        # 4000/s (one sample a step) is a rate players refuse, so past PLAYBACK_FPS the video is slow motion,
        # by the factor the metadata states
        steps_per_s = 1.0 / (ep.sample_s * ep.action_repeat)
        fps = min(steps_per_s, PLAYBACK_FPS)
        self.metadata = {**self.metadata, "render_fps": fps, "render_slow_motion": steps_per_s / fps}
        self.action_space, self.observation_space = ep.spaces()
        self.sim: Simulation | None = None

    def _new_sim(self, scenario: Scenario) -> None:
        if self.sim is not None:
            self.sim.close()
        self.sim = Simulation(scenario)
        self._held = list(W.axis_words(self.sim.setup.ctx, "held"))  # the commands' words

    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        setup = self.sim.setup  # type: ignore[union-attr]
        return setup.ctx[None], setup.rec[None], setup.inp

    def _observe(self, contour_m: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """The observation and the info (scalars, and arrays per axis) at the last sample."""
        ctxs, recs, inp = self._arrays()
        drive = self.sim.setup.drive_rec  # type: ignore[union-attr]
        obs, info = self.episode.observe(ctxs, recs, inp, self._held, contour_m, None if drive is None else drive[None])
        return obs[0], {k: (v[0] if v.ndim > 1 else float(v[0])) for k, v in info.items()}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        scenario, drawn = self.episode.draw(self.np_random)
        self._new_sim(scenario)
        self.sim.advance(self.episode.reset_samples)  # type: ignore[union-attr]
        last = np.full(1, self.sim.samples_done - 1, np.intp)  # type: ignore[union-attr]
        _, contour = self.episode.rewards(self._arrays()[1], last, np.ones(1, np.intp))
        obs, info = self._observe(contour)
        return obs, {**info, **drawn}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        sim = self.sim
        if sim is None:
            raise RuntimeError("call reset() before step()")
        first = sim.samples_done
        sim.set_action(self.episode.forces(action, (2,))[0])
        try:
            ran = sim.advance(self.action_repeat)
        except DivergenceError as exc:  # the run is over; the penalty is a contour error of the whole travel
            penalty = self.episode.penalty
            last = np.array([sim.samples_done - 1], np.intp)
            _, contour = self.episode.rewards(self._arrays()[1], last, np.ones(1, np.intp))
            obs, info = self._observe(contour)
            return obs, penalty, True, False, {**info, "error": str(exc)}
        reward, contour = self.episode.rewards(self._arrays()[1], np.array([first]), np.array([ran]))
        obs, info = self._observe(contour)
        return obs, float(reward[0]), False, sim.done, info

    def render(self) -> np.ndarray | None:
        if self._view is None or self.sim is None or self.sim.samples_done == 0:
            return None
        k = self.sim.samples_done - 1
        return self._view.frame(self.sim.setup.rec[k, W.record_columns("pos")], self.episode.path.camera)

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None
        if self._view is not None:
            self._view.close()


class _View:
    """The offscreen renderer of the table (MuJoCo's ``Renderer`` on ``models/scene.xml``), made at the first
    frame and closed with the environment."""

    MAX_PIXELS = 4096

    def __init__(self, height: int, width: int) -> None:
        self.height, self.width = height, width
        self._renderer: Any = None

    @classmethod
    def checked(cls, size: Any) -> _View:
        ok = isinstance(size, tuple | list) and len(size) == 2
        if not ok or any(isinstance(v, bool) or not isinstance(v, int) or not 16 <= v <= cls.MAX_PIXELS for v in size):
            raise InputError(f"render_size must be (height, width) in pixels, each 16..{cls.MAX_PIXELS}, got {size!r}")
        return cls(*size)

    def frame(self, pos_m: np.ndarray, camera: str) -> np.ndarray:
        import mujoco

        from xytable.physics.model import renderer, scene_model

        if self._renderer is None:
            self.model = scene_model()
            self.data = mujoco.MjData(self.model)
            self._renderer = renderer(self.model, self.height, self.width)
        self.data.qpos[:2] = pos_m
        mujoco.mj_kinematics(self.model, self.data)  # not mj_forward: it would call the control callback
        mujoco.mj_camlight(self.model, self.data)
        self._renderer.update_scene(self.data, camera=camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

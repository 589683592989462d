"""The X-Y table as a Gymnasium environment: the agent adds a compensating force to the servo's command.

* **Action**: the force (N) per axis added to the command, within the
  amplifier's limit (±142 N at the carriage), or that force over the limit
  with ``normalize=True`` (so within ±1).  The servo, the friction and the
  plant run between actions on the compiled engine, one action per 250 µs
  sample, or held for ``action_repeat`` samples.
* **Observation** (10 values, SI units, ``float64`` or ``dtype="float32"``):
  the measured position (m) and velocity (m/s) of X and Y as the chosen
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
  error that friction and the converters add.  A divergence costs the whole
  travel once.
* **Info**: the time (s), the contour error (m), the friction per axis (N)
  and the reference (m) at the step's last sample, and the sample time (s);
  a reset's adds the friction it drew, a divergence's its reason (``error``).
* **Episode**: the path (a registry name and ``path_params``) for
  ``duration_s``; it is truncated at the end and terminated if the loop
  diverges.  ``warmup_s`` runs the loop that long with no action at each
  reset, so that the start-up transient (no compensation shortens it) is
  not in the rewards.  The registration's ``max_episode_steps`` is the longest
  episode a run allows, so Gymnasium's time limit never cuts one short; a
  smaller one given to ``gymnasium.make`` truncates as it always does.
* **Plant**: ``"mujoco"`` (the MJCF table) or ``"analytic"`` (the twin,
  which the batched environment, :mod:`.vector`, runs).
* **Domain randomisation**: each reset draws a friction scale from
  ``friction_scale_range`` and a per-axis spread of ``friction_spread_pct``
  (seeded from the env's generator), on any plant friction law.
* **Rendering**: ``render_mode="rgb_array"`` draws the table at the last
  sample offscreen (``render_size`` pixels, height and width).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from xytable.core.validate import InputError
from xytable.engine import words as W
from xytable.engine.errors import DivergenceError
from xytable.envs.episode import OBSERVATION, RENDER_MODES, Episode, check_render_mode
from xytable.physics.params import Params
from xytable.sim.simulation import Simulation

__all__ = ["OBSERVATION", "XYTableEnv"]

PLAYBACK_FPS = 50.0  # frames per second a recorded video plays at, at most: what every player takes


class XYTableEnv(gymnasium.Env):
    """The X-Y table as a Gymnasium environment: the agent adds a compensating force to the servo's command.

    An action is the force (N) per axis added to the command, held for ``action_repeat`` 250 us samples; the
    observation is the 10 values of :data:`OBSERVATION` (measured position and velocity, reference position
    and velocity, last command, each X and Y, SI units); the reward is minus the mean contour error in um over
    the step's samples.  An episode runs the path for ``duration_s`` and is truncated at its end, terminated
    with a penalty of the whole travel if the loop diverges.  See the module docstring for the details.
    ``gymnasium.make("xytable/XYTable-v0", ...)`` makes one.

    Parameters
    ----------
    path : str, default "circle"
        A registered path name.
    path_params : dict, optional
        The path's fields (``radius_m`` in m, ``frequency_hz`` in Hz, ...).
    duration_s : float or None, default 1.0
        The episode's simulated time (s); None: the path's own.
    friction : str or FrictionLaw or tuple, default "karnopp"
        The plant's friction law per axis, as :func:`xytable.run` takes it.
    sensors : {"paper", "encoder", "ideal"}, default "paper"
        What the servo reads: the paper's converters (0.25 mm and 1 cm/s codes), an encoder on the screw (19 nm
        counts), or exact values.
    compensator : str or CompensatorLaw or tuple, default "none"
        A compensator the agent's force is added to.
    friction_scale_range : tuple of float, default (1.0, 1.0)
        (lo, hi) of the factor on the friction levels each reset draws, 0 < lo <= hi.
    friction_spread_pct : float, default 0.0
        1-sigma random change (%) of the levels per axis, drawn at each reset.
    action_repeat : int, default 1
        Samples each action is held for.
    params : Params, optional
        The machine and the servo (kg, m, 1/s, rad/s, s); its sensors are replaced by ``sensors``.
    plant : {"mujoco", "analytic"}, default "mujoco"
        The MJCF table or its analytic twin (loaded once, for every episode).
    engine : {"auto", "fast", "python"}, default "auto"
        The engine that steps the loop.
    reward_scale_per_m : float, default 1e6
        The reward per m of error (1e6: in um).
    dtype : {"float64", "float32"}, default "float64"
        The spaces' dtype.
    normalize : bool, default False
        Actions as fractions of the amplifier's limit (142 N), observations divided by the travel (m), 1 m/s
        and that limit.
    render_mode : {"rgb_array"}, optional
        Draw the table at the last sample offscreen.
    render_size : tuple of int, default (480, 640)
        (height, width) of a frame in pixels, each 16..4096.
    warmup_s : float, default 0.0
        Time (s) the loop runs with no action at each reset, so that the start-up transient is not rewarded.
    reward : {"contour", "ideal"}, default "contour"
        Minus the contour error, or minus the distance from where the ideal loop (frictionless, exact sensors)
        would have the table: the error that friction and the converters add.

    Raises
    ------
    InputError
        A bad value (an unknown render mode, reward or dtype, a render size out of bounds, a randomisation out
        of range, a ``warmup_s`` that leaves no episode, a path field given in ``path_params`` that is the env's
        own argument), or a scenario that cannot run, at either end of the randomisation.
    InputTypeError
        A value of the wrong type.

    Examples
    --------
    >>> import numpy as np
    >>> from xytable.envs import XYTableEnv
    >>> env = XYTableEnv("circle", duration_s=0.2, plant="analytic", action_repeat=4)
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, env.action_space.shape, sorted(info)[:3]
    ((10,), (2,), ['contour_error_m', 'friction_n', 'friction_scale'])
    >>> obs, reward, terminated, truncated, info = env.step(np.array([1.0, -1.0]))   # N
    >>> bool(reward <= 0.0), terminated, truncated, info["t_s"]                     # s
    (True, False, False, 0.001)
    >>> env.close()
    """

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": 50}  # noqa: RUF012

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
        plant: str = "mujoco",
        engine: str = "auto",
        reward_scale_per_m: float = 1e6,
        dtype: Any = "float64",
        normalize: bool = False,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 640),
        warmup_s: float = 0.0,
        reward: str = "contour",
    ) -> None:
        self.render_mode = check_render_mode(render_mode)
        self.episode = Episode(
            path,
            path_params=path_params,
            duration_s=duration_s,
            friction=friction,
            sensors=sensors,
            compensator=compensator,
            friction_scale_range=friction_scale_range,
            friction_spread_pct=friction_spread_pct,
            action_repeat=action_repeat,
            params=params,
            plant=plant,
            engine=engine,
            reward_scale_per_m=reward_scale_per_m,
            dtype=dtype,
            normalize=normalize,
            warmup_s=warmup_s,
            reward=reward,
        )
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

    def _new_sim(self, variation: Any) -> None:
        if self.sim is not None:
            self.sim.close()
        self.sim = Simulation(self.episode.scenario(variation))
        self._held = list(W.axis_words(self.sim.setup.ctx, "held"))  # the commands' words

    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        setup = self.sim.setup  # type: ignore[union-attr]
        return setup.ctx[None], setup.rec[None], setup.inp

    def _observe(self, contour_m: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """The observation and the info (scalars, and arrays per axis) at the last sample."""
        ctxs, recs, inp = self._arrays()
        obs, info = self.episode.observe(ctxs, recs, inp, self._held, contour_m)
        return obs[0], {k: (v[0] if v.ndim > 1 else float(v[0])) for k, v in info.items()}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        variation, drawn = self.episode.draw(self.np_random)
        self._new_sim(variation)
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

"""Many X-Y tables stepped in one call: Gymnasium's vector environment on the compiled twin.

    envs = XYTableVectorEnv(64, scenario=Scenario.from_names("circle", plant="analytic", duration_s=0.5,
                                                             metrics=False), randomize={"plant.scale": (0.8, 1.2)})
    envs = gymnasium.make_vec("xytable/XYTable-v0", num_envs=64, vectorization_mode="vector_entry_point")

Each sub-environment is :class:`~xytable.envs.table.XYTableEnv` on a
twin, with the same arguments (the scenario, on ``plant.model``
``analytic``, or ``compliant-analytic``, the compliant table's twin with its
drive, feedback and motor-side record, :mod:`.vector_batch`; ``randomize``;
the env-only settings): every :meth:`step` runs
all the tables' samples in one compiled call that holds no GIL (split over
``workers`` threads if asked), and computes the observations, rewards and
infos for all of them with the serial environment's own functions.  So a
sub-environment gives what :class:`gymnasium.vector.SyncVectorEnv` over the
serial environment gives, bit for bit, on the same seeds: observations,
rewards, endings, infos and autoresets (``NEXT_STEP``, Gymnasium's default,
or ``SAME_STEP``).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from xytable.core.budget import check_memory
from xytable.engine import compiled
from xytable.engine import words as W
from xytable.engine.errors import status_error
from xytable.engine.plants import AnalyticPlant
from xytable.envs.episode import Episode
from xytable.envs.settings import NAMES as SETTINGS
from xytable.envs.settings import EnvSettings
from xytable.envs.task import split, task
from xytable.envs.vector_batch import CompliantBatch, RigidBatch
from xytable.envs.vector_checks import (
    check_compiled,
    check_count,
    check_max_steps,
    check_mode,
    check_no_render,
    check_twin,
    check_workers,
    finals,
    masked,
    restarted,
    seeds,
)
from xytable.sim.run import prepare, servo_setup
from xytable.sim.scenario import Scenario

THREAD_MIN_SAMPLES = 4096  # samples in one call below which a second thread costs more than it saves
ADVICE = "use fewer tables or shorter episodes"  # when the tables' records would not fit in memory


class XYTableVectorEnv(VectorEnv):
    """``num_envs`` tables of :class:`~xytable.envs.table.XYTableEnv` (on a twin); see the module docstring.

    Every :meth:`step` runs all the tables' samples in one compiled call that holds no GIL, and a
    sub-environment gives what :class:`gymnasium.vector.SyncVectorEnv` over the serial environment gives, bit
    for bit, on the same seeds.  ``gymnasium.make_vec("xytable/XYTable-v0", num_envs=...,
    vectorization_mode="vector_entry_point")`` makes one.

    Parameters
    ----------
    num_envs : int, default 1
        The number of tables, 1..4096; their records must fit in the machine's memory.
    scenario : str or Scenario, optional
        The run, as :class:`~xytable.envs.table.XYTableEnv` takes it, on a twin: a Scenario of
        ``plant="analytic"`` or ``plant="compliant-analytic"``, or a path name for ``Scenario.from_names(name,
        duration_s=1.0, metrics=False, plant="analytic")``; default ``"circle"``.
    randomize : dict, optional
        Dotted keys of the plant's friction variation and the (lo, hi) range each table's reset draws each from,
        from the table's own generator (see :mod:`xytable.envs.randomize`).
    max_episode_steps : int, optional
        Truncate each table's episode after this many steps, as Gymnasium's ``TimeLimit`` does on the serial
        environment (:func:`gymnasium.make_vec` passes the registration's, which no episode reaches).
    autoreset_mode : gymnasium.vector.AutoresetMode or str, default NEXT_STEP
        ``NEXT_STEP`` (Gymnasium's default) or ``SAME_STEP``.
    workers : int, optional
        Threads a call of at least :data:`THREAD_MIN_SAMPLES` samples is split over, up to the cores; default 1.
    render_mode : None
        The batched environment does not render (render one table with ``XYTableEnv``).
    **settings
        :class:`~xytable.envs.table.XYTableEnv`'s env-only arguments (``action_repeat``, ``reward``,
        ``reward_scale_per_m``, ``warmup_s`` in s, ``dtype``, ``normalize``, ``observe_motor``), with its
        defaults; the deprecated keywords of the run as it takes them (a path name's plant is the twin here).

    Raises
    ------
    InputError
        ``num_envs``, ``max_episode_steps``, ``autoreset_mode`` or ``workers`` out of range, a ``render_mode``,
        a scenario on another plant than a twin, an engine that is not the compiled one (numba missing),
        records beyond the machine's memory, an argument ``XYTableEnv`` does not take, or one it refuses.

    Examples
    --------
    >>> import numpy as np
    >>> from xytable import Scenario
    >>> from xytable.envs import XYTableVectorEnv
    >>> s = Scenario.from_names("circle", duration_s=0.2, plant="analytic", metrics=False)
    >>> envs = XYTableVectorEnv(4, scenario=s, randomize={"plant.scale": (0.8, 1.2)})
    >>> obs, info = envs.reset(seed=0)                   # table i seeded with 0 + i
    >>> obs.shape, bool(np.all((0.8 <= info["plant.scale"]) & (info["plant.scale"] <= 1.2)))
    ((4, 10), True)
    >>> obs, rewards, terminated, truncated, info = envs.step(np.zeros((4, 2)))   # N per table and axis
    >>> rewards.shape, terminated.tolist(), truncated.tolist()
    ((4,), [False, False, False, False], [False, False, False, False])
    >>> envs.close()
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        num_envs: int = 1,
        *,
        scenario: str | Scenario | None = None,
        randomize: Mapping[str, Any] | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: Any = AutoresetMode.NEXT_STEP,
        workers: int | None = None,
        render_mode: str | None = None,
        **settings: Any,
    ) -> None:
        n = check_count(num_envs)
        check_no_render(render_mode)
        given, old = split("XYTableVectorEnv", settings, SETTINGS)
        env_settings = EnvSettings(**given)
        run, randomization = task("XYTableVectorEnv", scenario, randomize, old, plant="analytic")
        check_twin(run)
        self.autoreset_mode = check_mode(autoreset_mode)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.episode = ep = Episode(run, env_settings, randomization)
        check_compiled(ep.plant.engine)
        # as Gymnasium's TimeLimit: truncated after this many steps
        self.max_episode_steps = check_max_steps(max_episode_steps)
        kind = RigidBatch if isinstance(ep.plant, AnalyticPlant) else CompliantBatch
        check_memory(
            n * ep.n_samples * kind.bytes_per_sample(), what=f"num_envs {n}: the tables' records", advice=ADVICE
        )
        self.num_envs, self.render_mode = n, None
        self.single_action_space, self.single_observation_space = ep.spaces()
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._workers = check_workers(workers, n)
        self._pool: ThreadPoolExecutor | None = None
        self._start(n)

    def _start(self, n: int) -> None:
        ep = self.episode
        job = prepare(ep.draw(np.random.default_rng(0))[0])  # a template: each episode draws its own
        first = servo_setup(job.plant, job.path, ep.n_samples, job.friction, job.compensator, job.variation)
        self._inp = first.inp
        self._inp_flat = first.inp.reshape(-1)
        self._ctxs = np.zeros((n, len(first.ctx)))
        self._recs = np.full((n, ep.n_samples, W.RECORD_WIDTH), np.nan)
        self._lay = W.run_layout(first.ctx)
        self._tables: RigidBatch | CompliantBatch  # the twin's own arrays and kernel (__init__ checked the twin)
        if isinstance(ep.plant, AnalyticPlant):
            self._tables = RigidBatch(first, n, ep.plant.fine_substeps)
        else:
            self._tables = CompliantBatch(first, n, ep.n_samples)
        self._arrays = self._tables.arrays(self._ctxs, self._inp_flat, self._recs.reshape(n, -1), self._lay)
        self._constants = self._tables.constants
        self._held = list(W.axis_words(first.ctx, "held"))
        self._action = W.axis_words(first.ctx, "action")
        self._batch: Any = None
        self._entry: Callable[..., object] | None = None  # the batch without numba's dispatch, once it has run
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._drawn = {key: np.zeros(n, dtype) for key, dtype in ep.info_dtypes().items()}
        self._ended = np.zeros(n, dtype=bool)
        self._steps = np.zeros(n, dtype=np.int64)  # steps since each table's reset
        self._started = False

    def _new_episode(self, j: int) -> None:
        """Table ``j`` at rest at the path's start, its friction drawn from its own generator."""
        rng = self._rngs[j]
        if rng is None:
            rng = self._rngs[j] = seeding.np_random()[0]
        scenario, drawn = self.episode.draw(rng)
        for key, value in drawn.items():
            self._drawn[key][j] = value
        job = prepare(scenario)
        setup = servo_setup(
            job.plant,
            job.path,
            len(self._inp),
            job.friction,
            job.compensator,
            job.variation,
            inputs=self._inp,
            record=self._recs[j],
            drive_record=self._tables.drive_record(j),
        )
        if len(setup.ctx) != self._ctxs.shape[1] or W.run_layout(setup.ctx) != self._lay:
            raise RuntimeError("a reset changed the run's layout")  # the laws are the same each episode
        batch = self._tables.kernel(compiled.served(setup))  # a law new to the process may have rebuilt it
        if batch is not self._batch:
            self._batch, self._entry = batch, None
        self._ctxs[j] = setup.ctx
        self._tables.at_rest(j, job.path.start_m)

    def _run(self, counts: np.ndarray) -> None:
        """``counts[j]`` samples of each table, in one compiled call, or one per thread when long enough."""
        n = self.num_envs
        args = (*self._arrays, counts)
        if self._entry is None:
            self._batch(*args, 0, n, *self._constants)
            self._entry = compiled.entry_point(self._batch, (*args, 0, n, *self._constants))
            return
        if self._workers == 1 or int(counts.sum()) < THREAD_MIN_SAMPLES:
            self._entry(*args, 0, n, *self._constants)
            return
        if self._pool is None:
            self._pool = ThreadPoolExecutor(self._workers, thread_name_prefix="xytable-vector")
        cuts = np.linspace(0, n, self._workers + 1).astype(int)
        jobs = [self._pool.submit(self._entry, *args, lo, hi, *self._constants) for lo, hi in itertools.pairwise(cuts)]
        for job in jobs:
            job.result()

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        n = self.num_envs
        for j, s in enumerate(seeds(seed, n)):
            if s is not None:
                self._rngs[j] = seeding.np_random(s)[0]
            self._new_episode(j)
        self._run(np.full(n, self.episode.reset_samples, dtype=np.int64))
        self._warmed(np.ones(n, dtype=bool))
        self._ended[:] = False
        self._steps[:] = 0
        self._started = True
        everyone = np.ones(n, dtype=bool)
        _, contour = self._last_contour()
        obs, info = self._observe(contour, everyone)
        return obs, masked(info, self._drawn_info(), everyone)

    def _last_contour(self) -> tuple[np.ndarray, np.ndarray]:
        """The contour error at each table's last sample (what a reset's info reports)."""
        last = W.samples_done(self._ctxs) - 1
        return self.episode.rewards(self._recs, last, np.ones(self.num_envs, np.intp))

    def _warmed(self, tables: np.ndarray) -> None:
        """Raise, as the serial env's reset does, if a table's warm-up diverged: no action of the agent's did it."""
        for j in np.flatnonzero(tables):
            error = status_error(self._ctxs[j])
            if error is not None:
                error.add_note(f"in table {j}'s reset (its warm-up, with no action)")
                raise error

    def _observe(self, contour: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.episode.observe(self._ctxs, self._recs, self._inp, self._held, contour, self._tables.drecs)
        return obs, masked({}, info, mask)

    def _drawn_info(self) -> dict[str, np.ndarray]:
        return {key: values.copy() for key, values in self._drawn.items()}

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        n, ep = self.num_envs, self.episode
        forces = ep.forces(actions, (n, 2))
        resetting = self._ended if self.autoreset_mode == AutoresetMode.NEXT_STEP else np.zeros(n, dtype=bool)
        for j in np.flatnonzero(resetting):
            self._new_episode(int(j))
        ctxs = self._ctxs
        ctxs[:, self._action[0]] = np.where(resetting, 0.0, forces[:, 0])
        ctxs[:, self._action[1]] = np.where(resetting, 0.0, forces[:, 1])
        first = W.samples_done(ctxs)
        counts = np.where(resetting, ep.reset_samples, np.minimum(ep.action_repeat, ep.n_samples - first))
        counts = counts.astype(np.int64)
        self._run(counts)
        self._warmed(resetting)
        done = W.samples_done(ctxs)
        diverged = W.stopped(ctxs) & ~resetting
        self._steps = np.where(resetting, 0, self._steps + 1)
        truncated = (done == ep.n_samples) & ~diverged & ~resetting
        if self.max_episode_steps is not None:
            truncated |= (self._steps >= self.max_episode_steps) & ~resetting
        at_last = diverged | resetting  # only the last sample's contour error counts for these
        ran = np.where(at_last, 1, done - first)
        rewards, contour = ep.rewards(self._recs, np.where(at_last, done - 1, first), ran)
        rewards[diverged] = ep.penalty
        rewards[resetting] = 0.0
        obs, info = self._observe(contour, np.ones(n, dtype=bool))
        if diverged.any():
            errors = np.full(n, None, dtype=object)
            for j in np.flatnonzero(diverged):
                errors[j] = str(status_error(ctxs[j]))
            masked(info, {"error": errors}, diverged)
        masked(info, self._drawn_info(), resetting)
        self._ended = diverged | truncated
        if self.autoreset_mode == AutoresetMode.SAME_STEP and self._ended.any():
            obs, info = self._reset_now(obs, info, self._ended)
            self._steps[self._ended] = 0
            self._ended = np.zeros(n, dtype=bool)
        return obs, rewards, diverged, truncated, info

    def _reset_now(self, obs: np.ndarray, info: dict[str, Any], ended: np.ndarray) -> tuple[np.ndarray, dict]:
        """SAME_STEP: the ended tables' last observation and info go to ``final_obs`` and ``final_info``,
        and they start again at once."""
        out = finals(obs, info, ended)
        for j in np.flatnonzero(ended):
            self._new_episode(int(j))
        self._run(ended.astype(np.int64) * self.episode.reset_samples)
        self._warmed(ended)
        _, contour = self._last_contour()
        fresh_obs, fresh = self.episode.observe(
            self._ctxs, self._recs, self._inp, self._held, contour, self._tables.drecs
        )
        return fresh_obs, restarted(out, info, fresh, self._drawn_info(), ended)

    def close_extras(self, **kwargs: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

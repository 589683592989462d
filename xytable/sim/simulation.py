"""The step-wise API: a closed-loop run advanced from Python, with a force added to the command per axis.

    sim = xytable.Simulation("circle", compensator="none", duration_s=2.0)
    sim.step((0.5, -0.2))      # one 250 us sample with u_c += (0.5, -0.2) N
    sim.step_samples(400)      # 400 more samples, the last force held
    sim.state                  # the last sample: measurements, reference, command
    result = sim.result()      # a RunResult of the samples run so far, with metrics

It runs the MuJoCo plant, or the analytic twin (``plant="analytic"``), of
the rigid table or of the compliant one (``plant="compliant"``,
``"compliant-analytic"``: a sample is its 8 physics steps), on the engine a
whole :func:`~xytable.sim.run.run` uses (the compiled one where numba is,
else Python).  The force the caller
sets goes into each axis' ``action`` word, which the step adds to the
compensator's output: with a zero force every sample is bit for bit the
whole run's.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.core.validate import InputError, InputTypeError
from xytable.engine import words as W
from xytable.engine.stepwise import Stepper
from xytable.sim.run import RunResult, as_scenario, evaluate, finish, prepare, servo_setup
from xytable.sim.scenario import Scenario


@dataclass(frozen=True)
class State:
    """The last sample run: time (s), true and measured position (m) and velocity (m/s), the reference,
    and the command (N) the servo computed there, which acts over the next sample; arrays are (X, Y)."""

    t_s: float
    pos_m: np.ndarray
    vel_m_s: np.ndarray
    pos_meas_m: np.ndarray
    vel_meas_m_s: np.ndarray
    vel_est_m_s: np.ndarray  # the velocity the loop read: the converter's, or its estimator's
    ref_m: np.ndarray
    ref_vel_m_s: np.ndarray
    command_n: np.ndarray
    action_n: np.ndarray
    sample: int


class Simulation:
    """A run that Python advances: a :class:`~xytable.sim.scenario.Scenario`, or :func:`xytable.run`'s
    arguments (the MuJoCo plant or the analytic twin).

    Each :meth:`step` runs one 250 us sample with a force per axis added to the compensator's output; with a
    zero force every sample is bit for bit the whole run's.  A ``MujocoPlant`` given as ``plant`` is reused
    (its model is loaded once): one run at a time on it.  Close the simulation (or use it as a context manager)
    to free its engine.

    Parameters
    ----------
    scenario : Scenario or str or xytable.paths.Path, default "circle"
        The run, or its path with ``names`` describing the rest, as :func:`xytable.run` takes them.
    **names
        What :func:`xytable.run` takes: :meth:`Scenario.from_names <xytable.sim.scenario.Scenario.from_names>`'s
        object keywords, and the dotted keys or their aliases (``compensator``, ``plant``, ``duration_s`` in s,
        ...; the API reference's "Scenario keys"), refused with a Scenario.  Unless given, ``metrics`` is False: a
        step-wise run may stop at any length, and :meth:`result` evaluates what has run.

    Attributes
    ----------
    setup : xytable.engine.context.Setup
        The run's arrays: its context (``ctx``), record (``rec``) and reference (``inp``).
    force_limit_n : float
        The amplifier's force limit at the carriage (N).
    sample_s : float
        The sample time (s).

    Raises
    ------
    InputError
        A scenario of several repeats, or a scenario that cannot run (as :func:`xytable.run` refuses it).
    InputTypeError
        A Scenario given with keywords, or a value of the wrong type.

    Examples
    --------
    >>> import xytable
    >>> with xytable.Simulation("circle", plant="analytic", duration_s=0.2) as sim:
    ...     first = sim.step((0.5, -0.2))             # one sample with u_c += (0.5, -0.2) N
    ...     last = sim.step_samples(400)              # 400 more, the force held
    ...     result = sim.result()
    >>> first.action_n.tolist(), first.t_s
    ([0.5, -0.2], 0.0)
    >>> last.sample, last.t_s, sim.n_samples
    (400, 0.1, 800)
    >>> result.trace.pos_m.shape, "rms_tracking_error_m" in result.metrics
    ((401, 2), True)
    """

    def __init__(self, scenario: Scenario | Any = None, **names: Any) -> None:
        # metrics are result()'s, over what has run: a step-wise run may be of any length
        s = as_scenario(scenario, names if isinstance(scenario, Scenario) else {"metrics": False, **names})
        if s.repeats != 1:
            raise InputError(f"a Simulation is one run; the scenario has {s.repeats} repeats")
        job = prepare(s)
        variation = job.variation
        self._job = job
        self.setup = servo_setup(job.plant, job.path, job.n_samples, job.friction, job.compensator, variation)
        self._stepper = Stepper(job.plant, self.setup, job.path.start_m)
        self._held_words = W.axis_words(self.setup.ctx, "held")
        self._action_words = W.axis_words(self.setup.ctx, "action")
        self.force_limit_n = job.params.force_limit_n
        self.sample_s = job.params.controller.sample_s

    @property
    def path(self) -> Any:
        """The run's path object."""
        return self._job.path

    @property
    def engine(self) -> str:
        return self._stepper.engine

    @property
    def samples_done(self) -> int:
        return self._stepper.samples_done

    @property
    def n_samples(self) -> int:
        return self.setup.n_samples

    @property
    def done(self) -> bool:
        return self._stepper.remaining == 0

    def set_action(self, force_n: Any) -> None:
        """The force (N) per axis added to the compensator's output from the next sample on."""
        items = list(force_n) if isinstance(force_n, list | tuple) else None
        if items is not None and any(isinstance(v, bool) or not isinstance(v, numbers.Real) for v in items):
            raise InputTypeError(f"the action is two forces in N, numbers, got {force_n!r}")
        if np.asarray(force_n).dtype.kind not in "fiu":
            raise InputTypeError(f"the action is two forces in N, numbers, got {force_n!r}")
        f = np.asarray(force_n, dtype=float).reshape(-1)
        if f.shape != (2,):
            raise InputError(f"the action is a force per axis, shape (2,), got shape {np.shape(force_n)}")
        fx, fy = float(f[0]), float(f[1])
        if not (math.isfinite(fx) and math.isfinite(fy)):
            raise InputError(f"the action must be finite forces in N, got {fx!r}, {fy!r}")
        self._stepper.write(self._action_words[0], fx)
        self._stepper.write(self._action_words[1], fy)

    def step(self, force_n: Any = (0.0, 0.0)) -> State:
        """One sample with ``force_n`` added to the command; returns its state.

        Parameters
        ----------
        force_n : sequence of 2 floats, default (0.0, 0.0)
            The force (N) per axis (X, Y) added to the compensator's output, held until set again.

        Returns
        -------
        State
            The sample's time (s), positions (m), velocities (m/s), reference and command (N).

        Raises
        ------
        InputError
            A force not of shape (2,) or not finite.
        InputTypeError
            A force that is not numbers.
        RuntimeError
            The run is over (all its samples have run).
        xytable.engine.errors.DivergenceError
            The loop diverged; the run is then over.
        """
        self.set_action(force_n)
        return self.step_samples(1)

    def step_samples(self, k: int) -> State:
        """``k`` samples with the force last set held (fewer at the run's end); returns the last one's state.

        Parameters
        ----------
        k : int
            Samples (250 us each) to run, at least 1.

        Returns
        -------
        State
            The last sample's state.

        Raises
        ------
        InputError
            ``k`` not a whole number of at least 1.
        RuntimeError
            The run is over.
        """
        self.advance(k)
        return self.state

    def advance(self, k: int) -> int:
        """As :meth:`step_samples`, returning how many samples ran rather than the state."""
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise InputError(f"the number of samples must be a whole number of at least 1, got {k!r}")
        if self.done:
            raise RuntimeError(f"the run is over: all {self.n_samples} samples have run")
        return self._stepper.advance(int(k))

    @property
    def state(self) -> State:
        k = self.samples_done - 1
        if k < 0:
            raise RuntimeError("no sample has run yet: call step() or step_samples() first")
        row, ref, ctx = self.setup.rec[k], self.setup.inp[k], self.setup.ctx
        pair = lambda field: row[W.record_columns(field)].copy()  # noqa: E731
        return State(
            t_s=float(row[W.record_columns("t")][0]),
            pos_m=pair("pos"),
            vel_m_s=pair("vel"),
            pos_meas_m=pair("pos_meas"),
            vel_meas_m_s=pair("vel_meas"),
            vel_est_m_s=pair("vel_est"),
            ref_m=ref[W.input_columns("ref")].copy(),
            ref_vel_m_s=ref[W.input_columns("ref_vel")].copy(),
            command_n=np.array([ctx[w] for w in self._held_words]),
            action_n=np.array([ctx[w] for w in self._action_words]),
            sample=k,
        )

    def result(self, *, metrics: bool = True) -> RunResult:
        """The samples run so far as a :class:`~xytable.sim.run.RunResult` (copies: the run may go on).

        Parameters
        ----------
        metrics : bool, default True
            Whether to evaluate the metrics over the samples run (a family the run is too short for is listed
            under ``skipped``).

        Returns
        -------
        RunResult
            The trace of the samples run so far, and their metrics.

        Raises
        ------
        RuntimeError
            No sample has run yet.
        InputTypeError
            ``metrics`` that is not a bool (``"no"`` is true).
        """
        if not isinstance(metrics, bool):
            raise InputTypeError(f"result(metrics=...) must be True or False, got {metrics!r}")
        n = self.samples_done
        if n == 0:
            raise RuntimeError("no sample has run yet: call step() or step_samples() before result()")
        res = finish(self._job, self.setup, self.engine, n, metrics=False)
        res.trace = type(res.trace).from_record(self.setup.rec[:n].copy(), self.setup.inp[:n].copy(), servo=True)
        if metrics:
            res.metrics = evaluate(res)
        return res

    def close(self) -> None:
        self._stepper.close()

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        stepper = getattr(self, "_stepper", None)
        if stepper is not None:
            # no module globals here: at interpreter exit they may be gone (contextlib is None by then)
            try:  # noqa: SIM105
                stepper.close()
            except Exception:
                pass

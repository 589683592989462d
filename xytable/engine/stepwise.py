"""A run advanced from Python, some samples at a time, by the same engines as a whole run: on the MuJoCo plant
or on the analytic twin, of the rigid table or of the compliant one (whose sample is ``substeps`` physics
steps: a run advances by whole samples).

Between calls the caller may write context words (the axes' action words:
a force added to the command).  The compiled engine works on ``setup.ctx``; the
Python engine on a list, copied back after each advance.  Either way the
step function, the callback (or the twin's integrator) and the record are
the ones a whole run uses, so stepping a run sample by sample gives the whole
run's trace bit for bit.
"""

from __future__ import annotations

from xytable.core.validate import InputError, InputTypeError
from xytable.engine import layout as L
from xytable.engine.compliant_plants import CompliantPlant, CompliantTwin
from xytable.engine.context import Setup
from xytable.engine.engines import pick
from xytable.engine.errors import status_error
from xytable.engine.plants import AnalyticPlant, MujocoPlant, Plant, quiet_mujoco_log, raise_on_warnings


class Stepper:
    """``setup`` on ``plant``, from rest at ``start_m``; :meth:`advance` runs samples, :meth:`close` ends it."""

    def __init__(
        self, plant: Plant | CompliantPlant | CompliantTwin, setup: Setup, start_m: tuple[float, float]
    ) -> None:
        if not isinstance(plant, MujocoPlant | AnalyticPlant | CompliantPlant | CompliantTwin):
            raise InputTypeError(f"a step-wise run needs a MuJoCo plant or a twin, got {type(plant).__name__}")
        if plant.substeps != 1 and not setup.compliant:  # the compliant sample's 8 steps: advanced whole
            raise InputError("a step-wise run needs one physics step per sample (timestep = sample time)")
        self._closed = True  # until the session exists: a failed start leaves nothing to close
        self.setup, self.plant, self.data = setup, plant, None
        engine = pick(plant.engine, setup)
        self.engine = engine.name
        if isinstance(plant, AnalyticPlant | CompliantTwin):
            if isinstance(plant, AnalyticPlant):
                plant.check_laws(a.friction for a in setup.axes)
            self._session = engine.twin_session(setup, start_m, getattr(plant, "fine_substeps", 1))
            self._closed = False
            return
        plant.claim(self)  # one MjData per plant: a second run on it would step the first one's
        try:
            self.model, self.data = plant.at_rest(setup, start_m)
            self._session = engine.session(self.model, self.data, setup)
        except BaseException:
            plant.release(self)
            raise
        self._closed = False

    @property
    def samples_done(self) -> int:
        """Samples the step has completed: its own row count, so a Ctrl-C between the step and Python's
        bookkeeping cannot leave it behind."""
        return int(self.setup.ctx[L.ROWS])

    @property
    def remaining(self) -> int:
        return self.setup.n_samples - self.samples_done

    def write(self, index: int, value: float) -> None:
        """Set context word ``index`` before the next sample reads it."""
        self._session.ctx[index] = float(value)

    def advance(self, n_samples: int) -> int:
        """Run up to ``n_samples`` samples (fewer at the run's end); returns how many ran.  A divergence
        or a MuJoCo warning raises, and the run is then over."""
        if self._closed:
            raise RuntimeError("this step-wise run is closed")
        n = min(int(n_samples), self.remaining)
        if n <= 0:
            return 0
        with quiet_mujoco_log():
            try:
                self._session.advance(n * self.setup.substeps)  # a session advances by physics steps
            except Exception:
                self.close()
                raise
        error = status_error(self.setup.ctx, self.setup)
        if error is not None:
            self.close()
            if self.data is not None:
                raise_on_warnings(self.data)  # MuJoCo's warning first: it is the cause
            raise error
        if self.data is not None:
            raise_on_warnings(self.data)
        return n

    def close(self) -> None:
        """Detach the context from the MjData and mark the rows not reached as NaN."""
        if self._closed:
            return
        self._closed = True
        self._session.detach()
        self.setup.finish()
        if isinstance(self.plant, MujocoPlant | CompliantPlant):
            self.plant.release(self)

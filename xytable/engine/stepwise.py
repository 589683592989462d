"""A run on the MuJoCo plant advanced from Python, some samples at a time, by the same engines as a whole run.

Between calls the caller may write context words (the axes' action words:
a force added to the command).  The compiled engine works on ``setup.ctx``; the
Python engine on a list, copied back after each advance.  Either way the
step function, the callback and the record are the ones
:meth:`~xytable.engine.plants.MujocoPlant.run` uses, so stepping a run
sample by sample gives the whole run's trace bit for bit.
"""

from __future__ import annotations

import contextlib
from typing import Any

import mujoco
import numpy as np

from xytable.core import interrupts
from xytable.engine import compiled, python_engine
from xytable.engine import layout as L
from xytable.engine.context import EngineUnavailable, Setup
from xytable.engine.errors import status_error
from xytable.engine.plants import MujocoPlant, pick_engine, quiet_mujoco_log, raise_on_warnings


class Stepper:
    """``setup`` on ``plant``, from rest at ``start_m``; :meth:`advance` runs samples, :meth:`close` ends it."""

    def __init__(self, plant: MujocoPlant, setup: Setup, start_m: tuple[float, float]) -> None:
        if not isinstance(plant, MujocoPlant):
            raise TypeError(f"a step-wise run needs the MuJoCo plant, got {type(plant).__name__}")
        if plant.substeps != 1:
            raise ValueError("a step-wise run needs one physics step per sample (timestep = sample time)")
        plant._select_model(setup)
        self.model, self.data = plant.model, plant.data
        self.setup = setup
        mujoco.mj_resetDataKeyframe(self.model, self.data, 0)  # home: both axes at rest
        self.data.qpos[:] = start_m
        self.engine = pick_engine(plant.engine)
        self._closed = False
        if self.engine == "fast":
            if self.model.nuserdata < L.USERDATA_WORDS:
                raise EngineUnavailable(f"the model reserves fewer than {L.USERDATA_WORDS} userdata words")
            compiled._served(setup)
            self._ctx: Any = setup.ctx
            slot = self.data.userdata.view(np.int64)
            slot[0], slot[1] = L.MAGIC, setup.ctx.ctypes.data
        else:
            self._callback, self._ctx, self._failure = python_engine.mujoco_callback(self.data, setup)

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
        self._ctx[index] = float(value)

    def advance(self, n_samples: int) -> int:
        """Run up to ``n_samples`` samples (fewer at the run's end); returns how many ran.  A divergence
        or a MuJoCo warning raises, and the run is then over."""
        if self._closed:
            raise RuntimeError("this step-wise run is closed")
        n = min(int(n_samples), self.remaining)
        if n <= 0:
            return 0
        m, d = self.model, self.data
        # The Python engine's callback runs bytecode, in which a Ctrl-C would be swallowed: it is deferred to
        # after the chunk.  The compiled one runs none, so Python raises it after mj_step returns anyway.
        guard = interrupts.deferred() if self.engine != "fast" else contextlib.nullcontext()
        with guard, quiet_mujoco_log():
            if self.engine == "fast":
                with compiled.installed():
                    mujoco.mj_step(m, d, n)
            else:
                try:
                    with python_engine.installed_callback(self._callback):
                        mujoco.mj_step(m, d, n)
                finally:
                    self.setup.ctx[:] = self._ctx
                if self._failure:
                    self.close()
                    raise self._failure[0]
        error = status_error(self.setup.ctx)
        if error is not None:
            self.close()
            raise_on_warnings(d)  # MuJoCo's warning first: it is the cause
            raise error
        raise_on_warnings(d)
        return n

    def close(self) -> None:
        """Detach the context from the MjData and mark the rows not reached as NaN."""
        if self._closed:
            return
        self._closed = True
        if self.engine == "fast":
            self.data.userdata.view(np.int64)[:2] = 0
        self.setup.finish()

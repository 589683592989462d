"""xytable: a MuJoCo X-Y table for studying friction and friction compensation on servo axes."""

import os as _os

# MuJoCo picks its GL backend when it is imported.  Without a display, default
# to OSMesa (software, always available from Debian's libosmesa6); a user's
# MUJOCO_GL (egl, glfw, ...) is left as it is.
if not (_os.environ.get("MUJOCO_GL") or _os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY")):
    _os.environ["MUJOCO_GL"] = "osmesa"

from xytable.control.compensators import COMPENSATORS
from xytable.core.law import CompensatorLaw, FrictionLaw, offsets
from xytable.core.version import __version__
from xytable.paths import PATHS
from xytable.physics.friction import FRICTION_LAWS
from xytable.physics.lugre import LuGreParams
from xytable.physics.params import ControllerParams, FrictionParams, MotorParams, Params, TableParams
from xytable.physics.variation import Variation
from xytable.report.save import save_run
from xytable.sim.open_loop import run_open_loop
from xytable.sim.run import RunResult, run
from xytable.sim.scenario import Scenario
from xytable.sim.simulation import Simulation

__all__ = [
    "COMPENSATORS",
    "FRICTION_LAWS",
    "PATHS",
    "CompensatorLaw",
    "ControllerParams",
    "FrictionLaw",
    "FrictionParams",
    "LuGreParams",
    "MotorParams",
    "Params",
    "RunResult",
    "Scenario",
    "Simulation",
    "TableParams",
    "Variation",
    "__version__",
    "offsets",
    "run",
    "run_open_loop",
    "save_run",
]

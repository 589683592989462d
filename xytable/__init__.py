"""xytable: a MuJoCo X-Y table for studying friction and friction compensation on servo axes."""

import os as _os

# MuJoCo picks its GL backend when it is imported.  Without a display, default
# to OSMesa (software, always available from Debian's libosmesa6); a user's
# MUJOCO_GL (egl, glfw, ...) is left as it is.
if not (_os.environ.get("MUJOCO_GL") or _os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY")):
    _os.environ["MUJOCO_GL"] = "osmesa"

from xytable.params import ControllerParams, FrictionParams, MotorParams, Params, TableParams
from xytable.sim import RunResult, run, run_open_loop

__all__ = [
    "ControllerParams",
    "FrictionParams",
    "MotorParams",
    "Params",
    "RunResult",
    "TableParams",
    "run",
    "run_open_loop",
]
__version__ = "0.1.0"

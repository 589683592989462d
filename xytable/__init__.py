"""xytable: a MuJoCo X-Y table for studying friction and friction compensation on servo axes."""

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

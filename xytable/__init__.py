"""xytable: a MuJoCo X-Y table for studying friction and friction compensation on servo axes."""

TYPE_CHECKING = False  # typing's own costs the command line's first instant; type checkers read the name

# The names below are imported when first used (PEP 562), so that `import xytable` and the command
# line's first instant are light: a Ctrl-C while MuJoCo and numba load is caught by the CLI's handler.
_EXPORTS = {
    "COMPENSATORS": "xytable.control.compensators",
    "CompensatorLaw": "xytable.core.law",
    "FrictionLaw": "xytable.core.law",
    "offsets": "xytable.core.law",
    "__version__": "xytable.core.version",
    "PATHS": "xytable.paths",
    "FRICTION_LAWS": "xytable.physics.friction",
    "LuGreParams": "xytable.physics.lugre",
    "ControllerParams": "xytable.physics.params",
    "FrictionParams": "xytable.physics.params",
    "MotorParams": "xytable.physics.params",
    "Params": "xytable.physics.params",
    "TableParams": "xytable.physics.params",
    "Variation": "xytable.physics.variation",
    "save_run": "xytable.report.save",
    "load_run": "xytable.report.load",
    "load_sweep": "xytable.report.load",
    "SavedRun": "xytable.report.load",
    "run_open_loop": "xytable.sim.open_loop",
    "RunResult": "xytable.sim.run",
    "run": "xytable.sim.run",
    "Scenario": "xytable.sim.scenario",
    "Simulation": "xytable.sim.simulation",
    "InputError": "xytable.core.validate",
    "InputTypeError": "xytable.core.validate",
    "MachineError": "xytable.core.validate",
}


__all__ = [
    "COMPENSATORS",
    "FRICTION_LAWS",
    "PATHS",
    "CompensatorLaw",
    "ControllerParams",
    "FrictionLaw",
    "FrictionParams",
    "InputError",
    "InputTypeError",
    "LuGreParams",
    "MachineError",
    "MotorParams",
    "Params",
    "RunResult",
    "SavedRun",
    "Scenario",
    "Simulation",
    "TableParams",
    "Variation",
    "__version__",
    "load_run",
    "load_sweep",
    "offsets",
    "run",
    "run_open_loop",
    "save_run",
]


def __getattr__(name: str) -> object:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'xytable' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # what type checkers and editors see
    from xytable.control.compensators import COMPENSATORS
    from xytable.core.law import CompensatorLaw, FrictionLaw, offsets
    from xytable.core.validate import InputError, InputTypeError, MachineError
    from xytable.core.version import __version__
    from xytable.paths import PATHS
    from xytable.physics.friction import FRICTION_LAWS
    from xytable.physics.lugre import LuGreParams
    from xytable.physics.params import ControllerParams, FrictionParams, MotorParams, Params, TableParams
    from xytable.physics.variation import Variation
    from xytable.report.load import SavedRun, load_run, load_sweep
    from xytable.report.save import save_run
    from xytable.sim.open_loop import run_open_loop
    from xytable.sim.run import RunResult, run
    from xytable.sim.scenario import Scenario
    from xytable.sim.simulation import Simulation

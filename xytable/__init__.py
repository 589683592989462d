"""xytable: a MuJoCo X-Y table for studying friction and friction compensation on servo axes."""

TYPE_CHECKING = False  # typing's own costs the command line's first instant; type checkers read the name

# The one list of the package's exports.  Type checkers and editors read these imports; at run time each name
# is imported when first used (PEP 562, :func:`__getattr__`), so that `import xytable` and the command line's
# first instant are light: a Ctrl-C while MuJoCo and numba load is caught by the CLI's handler.
if TYPE_CHECKING:
    from xytable.control.compensators import COMPENSATORS as COMPENSATORS
    from xytable.core.law import CompensatorLaw as CompensatorLaw
    from xytable.core.law import FrictionLaw as FrictionLaw
    from xytable.core.law import offsets as offsets
    from xytable.core.validate import InputError as InputError
    from xytable.core.validate import InputTypeError as InputTypeError
    from xytable.core.validate import MachineError as MachineError
    from xytable.core.version import __version__ as __version__
    from xytable.paths import PATHS as PATHS
    from xytable.physics.estimators import ESTIMATORS as ESTIMATORS
    from xytable.physics.estimators import Estimator as Estimator
    from xytable.physics.friction import FRICTION_LAWS as FRICTION_LAWS
    from xytable.physics.lugre import LuGreParams as LuGreParams
    from xytable.physics.params import ControllerParams as ControllerParams
    from xytable.physics.params import FrictionParams as FrictionParams
    from xytable.physics.params import MotorParams as MotorParams
    from xytable.physics.params import Params as Params
    from xytable.physics.params import TableParams as TableParams
    from xytable.physics.sensors import SENSORS as SENSORS
    from xytable.physics.sensors import Sensor as Sensor
    from xytable.physics.variation import Variation as Variation
    from xytable.report.load import SavedRun as SavedRun
    from xytable.report.load import load_run as load_run
    from xytable.report.load import load_sweep as load_sweep
    from xytable.report.save import save_run as save_run
    from xytable.sim.open_loop import run_open_loop as run_open_loop
    from xytable.sim.run import RunResult as RunResult
    from xytable.sim.run import run as run
    from xytable.sim.scenario import Scenario as Scenario
    from xytable.sim.simulation import Simulation as Simulation


def _exports() -> dict[str, str]:
    """Each name of the block above and its module, read from this file's lines (the block never runs; string
    methods, not ``ast``, which would cost the first instant 20 ms)."""
    with open(__file__, encoding="utf-8") as f:
        lines = [line.split() for line in f if line.startswith("    from xytable")]
    return {words[3]: words[1] for words in lines}  # "from MODULE import NAME as NAME"


_EXPORTS = _exports()
__all__ = sorted(_EXPORTS)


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

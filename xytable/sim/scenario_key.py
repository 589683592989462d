"""A run option's declaration, :class:`Key`, and how a file's value becomes the key's (:func:`convert`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.core.validate import InputTypeError

KINDS = ("float", "int", "str", "bool", "list", "params")
FORMATS = ("npz", "csv", "parquet")
ENGINES = ("auto", "fast", "python")
PLANTS = ("mujoco", "analytic", "compliant", "compliant-analytic")
COMPLIANT = ("compliant", "compliant-analytic")  # the plants with a compliant feed drive (plant.drive, ...)
FEEDBACKS = ("semi-closed", "closed")
MISSING = object()  # a key the scenario does not write (a field of another path, a variation it has none of)

Draft = dict[str, Any]


@dataclass(frozen=True)
class Key:
    """One run option.  ``option`` is the CLI's (``--kp``), None for a key the file records but no option sets."""

    dotted: str
    kind: str
    help: str
    get: Callable[[Any], Any]
    set: Callable[[Draft, Any], None] | None  # None: recorded (a digest), read back and not used
    option: str | None = None
    positive: bool = True  # a number's CLI check: > 0 (else any finite number)
    choices: tuple[str, ...] = ()
    show_default: bool = True  # the help shows the default Scenario's value (not where it depends on the path)
    alias: str = ""  # its short name among Scenario.from_names' keywords (radius_m for path.radius_m), "" none

    @property
    def section(self) -> str:
        return self.dotted.split(".")[0]


def convert(key: Key, value: Any) -> Any:
    """A file's (or a sweep's) value of ``key`` as the key takes it, or a TypeError saying what was expected."""
    kind = key.kind
    if isinstance(value, np.generic) and value.ndim == 0:  # np.float32(0.05), np.int64(3), np.True_: as Python's
        value = value.item()
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputTypeError(f"must be a finite number, got {value!r}")
        try:
            number = float(value)
        except OverflowError:  # an integer past the largest float
            raise InputTypeError(f"must be a finite number, got an integer of {len(str(abs(value)))} digits") from None
        if not math.isfinite(number):
            raise InputTypeError(f"must be a finite number, got {value!r}")
        return number
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputTypeError(f"must be an integer, got {value!r}")
        if not -(2**63) <= value < 2**63:  # what numpy's integers and the files' readers hold
            raise InputTypeError(f"must be an integer of 64 bits at most, got one of {len(str(abs(value)))} digits")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise InputTypeError(f"must be true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise InputTypeError(f"must be a string, got {value!r}")
        if key.choices and value not in key.choices:
            what = key.section if key.dotted.endswith(".name") else key.dotted.split(".")[-1]
            raise InputTypeError(f"unknown {what} {value!r}: choose one of {', '.join(key.choices)}")
        return value
    if kind == "list":
        if not isinstance(value, list | tuple) or not value:
            raise InputTypeError(f"must be a list of {', '.join(FORMATS)}, got {value!r}")
        wrong = [v for v in value if v not in FORMATS]
        if wrong:
            raise InputTypeError(f"must be a list of {', '.join(FORMATS)}: unknown format {wrong[0]!r}")
        return list(value)
    if not isinstance(value, dict):  # params: NAME = VALUE of the friction law
        raise InputTypeError(f"must be a table of NAME = number, got {value!r}")
    bad = [k for k, v in value.items() if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)]
    if bad:
        raise InputTypeError(f"{bad[0]} must be a finite number, got {value[bad[0]]!r}")
    return dict(value)

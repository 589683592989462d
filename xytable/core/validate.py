"""Checks of values that every layer shares, and the family of errors that bad input raises.

``InputError`` is what a value from the user that cannot be used raises, naming
the value; the CLI exits 2 for it.  Everything else is a bug.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any


class InputError(ValueError):
    """A value from the user (an argument, a file's key, an option) that cannot be used; the message names it."""


class MachineError(RuntimeError):
    """A failure of the machine or of a tool xytable runs (ffmpeg, a render process): neither the input's nor
    a bug in xytable.  The CLI says it and exits 1, as for a full disk."""


class InputTypeError(InputError, TypeError):
    """A value of the wrong type: also a TypeError, as Python's own checks raise."""


def check_number(owner: str, name: str, value: Any, *, positive: bool = False, allow_zero: bool = True) -> None:
    """Refuse a bool, a non-number or a non-finite number (and, if asked, a sign), naming the field."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputTypeError(f"{owner}.{name} must be a real number (not {type(value).__name__}), got {value!r}")
    if not math.isfinite(value):
        raise InputError(f"{owner}.{name} must be a finite number, got {value!r}")
    if positive and (value < 0 or (value == 0 and not allow_zero)):
        raise InputError(f"{owner}.{name} must be {'positive' if not allow_zero else 'non-negative'}, got {value!r}")


def check_fields_positive(obj: Any) -> None:
    """Every numeric field of a parameter dataclass must be a positive finite number."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if f.type in ("bool", bool):
            continue
        check_number(type(obj).__name__, f.name, value, positive=True, allow_zero=False)


class PositiveFields:
    """Base of parameter dataclasses whose every numeric field is a positive finite number."""

    def __post_init__(self) -> None:
        check_fields_positive(self)

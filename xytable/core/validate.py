"""Checks of values that every layer shares, and the family of errors that bad input raises.

``InputError`` is what a value from the user that cannot be used raises, naming
the value; the CLI exits 2 for it.  Everything else is a bug.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
from typing import Any

LONGEST_WORD = 120  # characters of one word (a value, a path, a header) that a message repeats whole
LONGEST_MESSAGE = 1500  # characters of a whole message: a few lines, whatever the input was


class InputError(ValueError):
    """A value from the user (an argument, a file's key, an option) that cannot be used; the message names it."""


class MachineError(RuntimeError):
    """A failure of the machine or of a tool xytable runs (ffmpeg, a render process): neither the input's nor
    a bug in xytable.  The CLI says it and exits 1, as for a full disk."""


class InputTypeError(InputError, TypeError):
    """A value of the wrong type: also a TypeError, as Python's own checks raise."""


def brief(message: str) -> str:
    """``message`` with each over-long word cut to its ends and the whole held to a few lines, so that a
    400-digit number or a 200 kB header is named, not repeated."""

    def cut(m: re.Match[str]) -> str:
        word = m.group(0)
        return f"{word[:40]}...({len(word):,} characters)...{word[-20:]}"

    out = re.sub(rf"\S{{{LONGEST_WORD + 1},}}", cut, message)
    return out if len(out) <= LONGEST_MESSAGE else f"{out[:LONGEST_MESSAGE]}... ({len(out):,} characters in all)"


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

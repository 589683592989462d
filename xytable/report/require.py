"""``--require EXPR``: a user's own bound on a comparison's measurements, for gating a pipeline.

``[COMPENSATOR:]KEY OP NUMBER``, e.g. ``G_ratio_hi<=1.05`` or
``nn:closure_G>=0.9``.  KEY is a numeric key of a comparison row
(:data:`KEYS`); OP is one of ``<=``, ``<``, ``>=``, ``>``.  Without a
compensator the bound applies to every row but ``none`` and the
``frictionless`` reference.  A row where the key was not measured (no gap to
close, a metric of another path) fails the bound, saying so: a gate that
passes on a missing number passes on nothing.
"""

from __future__ import annotations

import math
import operator
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from xytable.core.validate import InputError
from xytable.report.compare import COLUMNS, GAPPED, REFERENCE
from xytable.report.learners import TREND_KEYS, drift

OPS: dict[str, Callable[[float, float], bool]] = {
    "<=": operator.le,
    ">=": operator.ge,
    "<": operator.lt,
    ">": operator.gt,
}
KEYS = (
    *(f"{k}{p}" for k in COLUMNS for p in ("", "_std", "_lo", "_hi")),
    *(f"{s}_ratio{p}" for s in GAPPED for p in ("", "_lo", "_hi")),
    *(f"closure_{s}" for s in GAPPED),
    *(f"{k}{p}" for k in TREND_KEYS for p in ("", "_lo", "_hi")),
)
SPREAD_SUFFIXES = ("_std", "_lo", "_hi")  # what an ensemble of one run cannot give
_FORM = re.compile(r"^\s*(?:([A-Za-z0-9_+\-]+)\s*:)?\s*([A-Za-z_]+)\s*(<=|>=|<|>)\s*(\S+)\s*$")


@dataclass(frozen=True)
class Requirement:
    text: str
    compensator: str | None
    key: str
    op: str
    bound: float

    def failures(self, rows: Sequence[dict[str, Any]]) -> list[str]:
        """What in ``rows`` breaks this bound, one line each; empty if it holds."""
        chosen = (
            [r for r in rows if r["compensator"] == self.compensator]
            if self.compensator
            else [r for r in rows if r["compensator"] not in ("none", REFERENCE)]
        )
        if self.compensator and not chosen:
            return [f"{self.text}: no row {self.compensator!r} in the comparison"]
        out = []
        for r in chosen:
            value = r.get(self.key)
            if value is None and r["repeats"] == 1 and self.key.endswith(SPREAD_SUFFIXES):
                out.append(
                    f"{self.text}: {r['compensator']} has no {self.key}: one run has no spread "
                    "(--repeats 2 or more gives one)"
                )
            elif value is None:
                out.append(f"{self.text}: {r['compensator']} has no {self.key} here (not measured)")
            elif not OPS[self.op](value, self.bound):
                out.append(f"{self.text}: {r['compensator']} has {self.key} = {value:.4g}")
            why = drift(r)
            if why is not None:
                out.append(f"{self.text}: {why}")
        return out


def parse(text: str, compensators: Sequence[str] = ()) -> Requirement:
    """A requirement, or ValueError naming what is wrong with ``text``."""
    m = _FORM.match(text)
    if m is None:
        raise InputError(
            f"--require {text!r}: write [COMPENSATOR:]KEY OP NUMBER, e.g. 'G_ratio_hi<=1.05' "
            f"(OP one of {', '.join(OPS)})"
        )
    name, key, op, number = m.groups()
    if key not in KEYS:
        raise InputError(f"--require {text!r}: unknown metric {key!r}; choose from {', '.join(KEYS)}")
    try:
        bound = float(number)
    except ValueError:
        raise InputError(f"--require {text!r}: {number!r} is not a number") from None
    if not math.isfinite(bound):
        raise InputError(f"--require {text!r}: the bound must be finite, got {number}")
    if name is not None and compensators and name not in (*compensators, "none", REFERENCE):
        raise InputError(f"--require {text!r}: {name!r} is not compared here ({', '.join(compensators)})")
    return Requirement(text, name, key, op, bound)

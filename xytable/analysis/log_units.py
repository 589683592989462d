"""A log column's unit to SI, with ``pint``: the drive's own units, and the machine constants some of them need.

pint rather than a table of factors: it parses any unit expression a drive
writes (``mm``, ``um``, ``µm``, ``mm/min``, ``rpm``, ``in/s``, ``kN``,
``mN*m``), checks its dimension, and converts compound units the way they
compose, so that rpm times a lead in m/rev is m/s and a torque over the lead
is a force (F = 2 pi T / lead) with no factor written by hand.  An encoder
count is its own dimension here, so that a count is never taken for a
metre.

Per role (what the column is): time to s; position to m (a length; counts
with ``counts_per_m``, or ``counts_per_rev`` and ``lead_m``; an angle with
``lead_m``); velocity to m/s (the same, per time); force to N (a force; a
current with ``kt_n_per_a``; a torque with ``lead_m``; a percentage of the
rated torque with ``rated_torque_n_m`` and ``lead_m``).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from xytable.core.validate import InputError

if TYPE_CHECKING:
    import pint

ROLE_UNITS = {"t": "s", "x": "m", "ref": "m", "v": "m/s", "force": "N", "current": "A"}  # the SI defaults
OPTIONS = {
    "counts_per_m": "counts-per-m",
    "counts_per_rev": "counts-per-rev",
    "lead_m": "lead-m",
    "kt_n_per_a": "kt",
    "rated_torque_n_m": "rated-torque-n-m",
}
KINDS = {"t": "time", "x": "position", "ref": "position", "v": "velocity", "force": "force", "current": "force"}


@functools.cache
def registry() -> pint.UnitRegistry[float]:
    import pint  # imported here: only reading a log needs it

    # on_redefinition: pint reads "Nm" as something other than N*m; float: every quantity here is made of one
    ureg: pint.UnitRegistry[float] = pint.UnitRegistry(on_redefinition="ignore")
    ureg.define("encoder_count = [encoder_count] = count_ = counts = cts = cnt = inc = increments")
    ureg.define("@alias revolution = rev")
    ureg.define("newton_metre = newton * meter = Nm")
    return ureg


@dataclass(frozen=True)
class Machine:
    """The constants that turn a drive's units into the table's: each None unless given."""

    counts_per_m: float | None = None
    counts_per_rev: float | None = None
    lead_m: float | None = None  # travel per revolution of the screw
    kt_n_per_a: float | None = None
    rated_torque_n_m: float | None = None

    def quantity(self, name: str, unit: str, needs: str) -> Any:
        value = getattr(self, name)
        if value is None:
            raise InputError(f"{needs} needs --{OPTIONS[name]}")
        return registry().Quantity(value, unit)

    def per_m(self, needs: str) -> Any:
        """Counts per metre: given, or counts per revolution over the lead."""
        if self.counts_per_m is not None:
            return registry().Quantity(self.counts_per_m, "counts/m")
        if self.counts_per_rev is not None:
            return self.quantity("counts_per_rev", "counts/rev", needs) / self.quantity("lead_m", "m/rev", needs)
        raise InputError(f"{needs} needs --counts-per-m (or --counts-per-rev and --lead-m)")


def parse(unit: str, what: str) -> Any:
    """The pint unit of ``unit``, refused naming ``what`` (the option or the file and line) if unknown."""
    text = unit.strip().strip("[]()").strip().replace("µ", "u").replace("μ", "u")
    try:
        return registry().Quantity(1.0, text or "dimensionless")
    except Exception:  # pint's parse errors have several classes, all a unit it does not know
        raise InputError(f"{what}: unknown unit {unit!r}") from None


def _factor(kind: str, one: Any, machine: Machine, needs: str) -> Any:
    """The quantity of one ``one`` in the kind's SI unit, using the machine's constants where needed."""
    dim = one.dimensionality
    target = {"time": "s", "position": "m", "velocity": "m/s", "force": "N"}[kind]
    if one.check(target):
        return one
    if kind in ("position", "velocity") and dim.get("[encoder_count]") == 1:
        return one / machine.per_m(needs)
    if kind == "position" and dim == {}:  # an angle of the screw: rev, deg, rad
        return one * machine.quantity("lead_m", "m/rev", needs)
    if kind == "velocity" and one.check("1/s"):  # rpm, rev/s, rad/s
        return one * machine.quantity("lead_m", "m/rev", needs)
    if kind == "force" and one.check("A"):
        return one * machine.quantity("kt_n_per_a", "N/A", needs)
    if kind == "force" and one.check("N*m"):
        return one / machine.quantity("lead_m", "m/rev", needs)
    if kind == "force" and dim == {}:  # % (or a fraction) of the rated torque
        rated = machine.quantity("rated_torque_n_m", "N*m", needs)
        return one * rated / machine.quantity("lead_m", "m/rev", needs)
    raise InputError(f"{needs}: a {kind} cannot be in {one.units:~} ({dim})")


def scale(role: str, unit: str, machine: Machine, what: str) -> float:
    """The factor from ``unit`` to SI for a column of ``role`` (t, x, ref, v, force, current)."""
    kind = KINDS[role]
    one = parse(unit, what)
    target = {"time": "s", "position": "m", "velocity": "m/s", "force": "N"}[kind]
    return float(_factor(kind, one, machine, f"{what}: {role} in {unit}").to(target).magnitude)


def to_si(values: np.ndarray, role: str, unit: str, machine: Machine, what: str) -> np.ndarray:
    return values * scale(role, unit, machine, what)


def unused(units: set[tuple[str, str]], machine: Machine) -> list[str]:
    """The machine constants given that no column's (role family, unit) uses, by their attribute names."""
    out = []
    for field in dataclasses.fields(Machine):
        if getattr(machine, field.name) is None:
            continue
        without = dataclasses.replace(machine, **{field.name: None})
        try:
            for role, unit in units:
                scale(role, unit, without, "")
        except InputError:
            continue  # needed by some column
        out.append(field.name)
    return out

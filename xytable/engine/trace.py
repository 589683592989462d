"""The per-sample record of a run, as arrays with units."""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.core.provenance import NPZ_KEY
from xytable.core.validate import InputError
from xytable.engine.layout import DRIVE_FIELDS, IN_AX, IN_VX, IN_X, ROW_FIELDS

TRACE_FIELDS = ("ref", "ref_vel", "ref_acc", *ROW_FIELDS)
UNITS = {
    "ref": "_m",
    "ref_vel": "_m_s",
    "ref_acc": "_m_s2",
    "pos": "_m",
    "vel": "_m_s",
    "pos_meas": "_m",
    "vel_meas": "_m_s",
    "vel_est": "_m_s",
    "u_r": "_n",
    "u_c": "_n",
    "force": "_n",
    "friction": "_n",
    "friction_state": "",
}  # fmt: skip  (no unit in the name: the plant law's own state word, in the law's unit; z in m for LuGre)
assert set(UNITS) == set(TRACE_FIELDS)


BYTES_PER_SAMPLE = 8 * (1 + 2 * len(TRACE_FIELDS))  # a kept run's trace: t_s, and X and Y of each field, float64

OLD_NAMES = {"t": "t_s", **{f: f + UNITS[f] for f in TRACE_FIELDS}}  # the names before the units were in them


@dataclass
class Trace:
    """``t_s`` is (n,), every other field (n, 2) with columns X, Y.  Samples never reached are NaN.

    ``ref_m``/``ref_vel_m_s``/``ref_acc_m_s2``: the reference (NaN on an open-loop run); ``pos_m``,
    ``vel_m_s`` the true state and ``pos_meas_m``, ``vel_meas_m_s`` what the converters read; ``vel_est_m_s`` the
    velocity the loop read (the converter's, or the velocity estimator's where the run has one); ``u_r_n`` the
    feedback and ``u_c_n`` the compensator's part of the command; ``force_n`` the force applied over the
    sample and ``friction_n`` the friction acting against it; forces at the carriage.  ``friction_state``
    is the plant friction law's first state word after the sample's step, in the law's own unit, so its name
    has none: LuGre's bristle deflection z in m; NaN for a law without state (Karnopp, the continuous law,
    frictionless) or one that MuJoCo computes; a law of the user's own says what its state is.  The names
    without units (``pos``, ``t``, ...) read the same arrays, as code and ``trace.npz`` files written before
    the units were in the names use them.
    """

    t_s: np.ndarray
    ref_m: np.ndarray
    ref_vel_m_s: np.ndarray
    ref_acc_m_s2: np.ndarray
    pos_m: np.ndarray
    vel_m_s: np.ndarray
    pos_meas_m: np.ndarray
    vel_meas_m_s: np.ndarray
    vel_est_m_s: np.ndarray
    u_r_n: np.ndarray
    u_c_n: np.ndarray
    force_n: np.ndarray
    friction_n: np.ndarray
    friction_state: np.ndarray

    @classmethod
    def from_record(cls, rec: np.ndarray, inp: np.ndarray, *, servo: bool) -> Trace:
        """From the record (n, ROW_WIDTH) and the driver's input (n, IN_WIDTH); views, not copies."""
        cols = {OLD_NAMES[f]: rec[:, 1 + 2 * i : 3 + 2 * i] for i, f in enumerate(ROW_FIELDS)}
        if servo:
            ref = {OLD_NAMES[k]: inp[:, c : c + 2] for k, c in (("ref", IN_X), ("ref_vel", IN_VX), ("ref_acc", IN_AX))}
        else:
            ref = {OLD_NAMES[k]: np.full((len(inp), 2), np.nan) for k in ("ref", "ref_vel", "ref_acc")}
        return cls(t_s=rec[:, 0], **ref, **cols)

    @classmethod
    def load(cls, file: Any) -> Trace:
        """A ``trace.npz``: its arrays by name, with units or, as xytable 0.2 wrote them, without (with a
        :class:`DeprecationWarning` that names the renames)."""
        with np.load(file) as data:  # its provenance is what wrote it, not a field of the trace
            arrays = {k: np.array(data[k]) for k in data.files if k != NPZ_KEY}
        return cls.from_arrays(arrays, what=f"trace {file}")

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], *, what: str = "the trace") -> Trace:
        """The trace of ``arrays`` by name.  Older layouts read too: names without units (xytable 0.2) are
        mapped to today's with a :class:`DeprecationWarning`; a trace from before the velocity estimators has
        ``vel_est_m_s = vel_meas_m_s`` (what the loop read), and one from before stateful friction laws a
        NaN ``friction_state``.  A missing array is refused by name."""
        old = sorted(k for k in arrays if k in OLD_NAMES and OLD_NAMES[k] != k)
        if old:
            warnings.warn(
                f"{what} names its arrays without units, as xytable 0.2 wrote them; read as "
                f"{', '.join(f'{k} -> {OLD_NAMES[k]}' for k in old)}.  Save it again to write today's names "
                "(a later version may stop reading the old ones)",
                DeprecationWarning,
                stacklevel=3,
            )
        arrays = {OLD_NAMES.get(k, k): v for k, v in arrays.items()}
        if "vel_meas_m_s" in arrays:
            arrays.setdefault("vel_est_m_s", arrays["vel_meas_m_s"])
        if "pos_m" in arrays:
            arrays.setdefault("friction_state", np.full_like(arrays["pos_m"], np.nan))
        names = [f.name for f in dataclasses.fields(cls)]
        missing = [n for n in names if n not in arrays]
        if missing:
            raise InputError(f"{what} has no {missing[0]} array (it holds {', '.join(sorted(arrays)) or 'none'})")
        return cls(**{n: arrays[n] for n in names})

    @classmethod
    def from_columns(cls, columns: dict[str, np.ndarray], *, what: str = "the trace") -> Trace:
        """The trace of a table whose columns :meth:`columns` names (trace.csv, trace.parquet)."""
        arrays: dict[str, np.ndarray] = {}
        if "t_s" in columns:
            arrays["t_s"] = np.asarray(columns["t_s"], dtype=float)
        for name in OLD_NAMES.values():
            pair = [columns.get(f"{axis}_{name}") for axis in "xy"]
            if pair[0] is not None and pair[1] is not None:
                arrays[name] = np.column_stack([np.asarray(c, dtype=float) for c in pair])
        return cls.from_arrays(arrays, what=what)

    def columns(self) -> dict[str, np.ndarray]:
        """One unit-suffixed column per axis and field: ``t_s``, ``x_ref_m``, ..., ``y_friction_state``."""
        out = {"t_s": self.t_s}
        for name in TRACE_FIELDS:
            for i, axis in enumerate("xy"):
                out[f"{axis}_{OLD_NAMES[name]}"] = getattr(self, OLD_NAMES[name])[:, i]
        return out

    def as_dict(self) -> dict[str, np.ndarray]:
        """The arrays by their names with units, as ``trace.npz`` holds them."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


DRIVE_UNITS = {"motor_pos": "_m", "motor_vel": "_m_s", "motor_friction": "_n", "screw_force": "_n"}
assert set(DRIVE_UNITS) == set(DRIVE_FIELDS)


@dataclass
class DriveTrace:
    """The compliant table's motor side, per sample, (n, 2) with columns X, Y: the rotor's position and
    velocity in screw units (its angle times lead / 2 pi, m and m/s), the motor side's friction (N), and
    the screw's force on the carriage (N: spring and damper; 0 while the nut crosses its play)."""

    motor_pos_m: np.ndarray
    motor_vel_m_s: np.ndarray
    motor_friction_n: np.ndarray
    screw_force_n: np.ndarray

    @classmethod
    def from_record(cls, drec: np.ndarray) -> DriveTrace:
        return cls(**{f + DRIVE_UNITS[f]: drec[:, 2 * i : 2 + 2 * i] for i, f in enumerate(DRIVE_FIELDS)})

    @classmethod
    def from_arrays(cls, arrays: Any) -> DriveTrace | None:
        """From a trace.npz's arrays by name, or a table's ``x_``/``y_`` columns; None for a rigid run's."""
        names = [f.name for f in dataclasses.fields(cls)]
        if all(n in arrays for n in names):
            return cls(**{n: np.asarray(arrays[n]) for n in names})
        if all(f"{a}_{n}" in arrays for n in names for a in "xy"):
            return cls(
                **{n: np.column_stack([np.asarray(arrays[f"{a}_{n}"], dtype=float) for a in "xy"]) for n in names}
            )
        return None

    def as_dict(self) -> dict[str, np.ndarray]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def columns(self) -> dict[str, np.ndarray]:
        """One column per axis and field, as :meth:`Trace.columns` names them: ``x_motor_pos_m``, ..."""
        return {f"{axis}_{name}": v[:, i] for name, v in self.as_dict().items() for i, axis in enumerate("xy")}


def _alias(name: str) -> property:
    return property(lambda self: getattr(self, name), doc=f"``{name}``, by its name without units")


# The names without units, for code written before them: made at run time and so not seen by type checkers,
# which steer new code (and this package's, which uses only the unit names) to the canonical ones.
for _old, _new in OLD_NAMES.items():
    if _old != _new:
        setattr(Trace, _old, _alias(_new))

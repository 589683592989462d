"""The per-sample record of a run, as arrays with units."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xytable.engine.layout import IN_AX, IN_VX, IN_X, ROW_FIELDS

TRACE_FIELDS = ("ref", "ref_vel", "ref_acc", *ROW_FIELDS)
UNITS = {
    "ref": "_m",
    "ref_vel": "_m_s",
    "ref_acc": "_m_s2",
    "pos": "_m",
    "vel": "_m_s",
    "pos_meas": "_m",
    "vel_meas": "_m_s",
    "u_r": "_n",
    "u_c": "_n",
    "force": "_n",
    "friction": "_n",
    "friction_state": "",
}  # fmt: skip  (the friction law's own state: z in m for LuGre)
assert set(UNITS) == set(TRACE_FIELDS)


@dataclass
class Trace:
    """``t`` is (n,), every other field (n, 2) with columns X, Y.  Samples never reached are NaN.

    ``ref``/``ref_vel``/``ref_acc`` in m, m/s, m/s^2 (NaN on an open-loop run);
    ``pos``, ``vel`` the true state and ``pos_meas``, ``vel_meas`` what the
    converters read; ``u_r`` the feedback and ``u_c`` the compensator's part
    of the command; ``force`` the force applied over the sample and
    ``friction`` the friction acting against it; forces in N at the carriage.
    ``friction_state`` is the friction law's first state word after the
    sample's step (z in m for LuGre), NaN for a law without state or one
    that MuJoCo computes.
    """

    t: np.ndarray
    ref: np.ndarray
    ref_vel: np.ndarray
    ref_acc: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    pos_meas: np.ndarray
    vel_meas: np.ndarray
    u_r: np.ndarray
    u_c: np.ndarray
    force: np.ndarray
    friction: np.ndarray
    friction_state: np.ndarray

    @classmethod
    def from_record(cls, rec: np.ndarray, inp: np.ndarray, *, servo: bool) -> Trace:
        """From the record (n, ROW_WIDTH) and the driver's input (n, IN_WIDTH); views, not copies."""
        cols = {f: rec[:, 1 + 2 * i : 3 + 2 * i] for i, f in enumerate(ROW_FIELDS)}
        if servo:
            ref = {k: inp[:, c : c + 2] for k, c in (("ref", IN_X), ("ref_vel", IN_VX), ("ref_acc", IN_AX))}
        else:
            ref = {k: np.full((len(inp), 2), np.nan) for k in ("ref", "ref_vel", "ref_acc")}
        return cls(t=rec[:, 0], **ref, **cols)

    def columns(self) -> dict[str, np.ndarray]:
        """One unit-suffixed column per axis and field: ``t_s``, ``x_ref_m``, ..., ``y_friction_state``."""
        out = {"t_s": self.t}
        for name in TRACE_FIELDS:
            for i, axis in enumerate("xy"):
                out[f"{axis}_{name}{UNITS[name]}"] = getattr(self, name)[:, i]
        return out

    def as_dict(self) -> dict[str, np.ndarray]:
        return {"t": self.t, **{f: getattr(self, f) for f in TRACE_FIELDS}}

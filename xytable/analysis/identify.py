"""Friction identified from a log of constant-velocity plateaus: the slip law per axis and direction, with CIs.

At steady sliding the applied force balances friction, so each plateau
gives one point (v, F) of the Stribeck curve: v the travel over the time of
the plateau's cruise, F the mean force over it less the inertia's share (the
mass times the change of velocity between the cruise's ends, over its time).
Plateaus are found without knowing the reference: a plateau is a stretch of
motion in one direction between two reversals (the experiment,
:mod:`xytable.sim.experiment`, comes back after each), and its cruise is
where the local velocity stays within 2% (plus the sensor's resolution) of
the stretch's central speed; the first :data:`SETTLE_FRACTION` of a cruise is
left out.  The slip law of Eqs. 4-6 is then fitted per direction by
``scipy.optimize.curve_fit``, whose covariance gives 95% intervals:

    F(v) = Fs - dF (1 - exp(-|v| / x_cr)) + B |v|      (magnitudes, each direction its own)

scipy's least squares is used rather than ``mujoco.sysid``: the points are
already steady-state, so the fit is a four-parameter curve, not a
simulation.  A fit whose intervals exceed half of Fs, dF or x_cr is refused.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from xytable.core.files import NOMINAL_MAX_BYTES, read_text
from xytable.core.validate import InputError
from xytable.physics.params import FrictionParams

SETTLE_FRACTION = 0.1
MIN_TRAVEL_M = 2e-3  # a stretch shorter than this is jitter about a stop, not a plateau
MIN_POINTS = 5  # per direction: the four parameters and one more
NAMES = ("static_n", "drop_n", "stribeck_m_s", "viscous_n_s_per_m")


def slip(v: np.ndarray, fs: float, df: float, xcr: float, b: float) -> np.ndarray:
    """The slip law's magnitude at speeds |v|."""
    v = np.abs(v)
    return fs - df * (1.0 - np.exp(-v / xcr)) + b * v


def _runs(x: np.ndarray) -> list[slice]:
    """Stretches of motion in one direction: split where the position turns back by more than jitter."""
    out, start, extreme, sense = [], 0, 0, 0
    for i in range(1, len(x)):
        if sense == 0:
            if abs(x[i] - x[start]) >= MIN_TRAVEL_M / 4:
                sense, extreme = (1 if x[i] > x[start] else -1), i
            continue
        if sense * (x[i] - x[extreme]) >= 0:
            extreme = i
        elif sense * (x[extreme] - x[i]) >= MIN_TRAVEL_M / 4:  # turned back
            out.append(slice(start, extreme + 1))
            start, extreme, sense = extreme, i, -sense
    out.append(slice(start, len(x)))
    return [s for s in out if abs(x[s.stop - 1] - x[s.start]) >= MIN_TRAVEL_M]


def plateaus(t: np.ndarray, x: np.ndarray, force: np.ndarray) -> list[dict[str, Any]]:
    """The (v, F) points of one axis' log: t (n,) s, x (n,) m, force (n,) N.

    A point's speed is the cruise's travel over its time; its mean acceleration is the change of velocity
    (a straight line's over a window at each end) over the time, so that the inertia's share of the mean force can be
    taken out in the fit, whatever the shape of the settling.  A point
    is flagged ``steady: False`` when the position strays from a straight line by more than the sensor's
    quantization explains (twice q / sqrt(12), rms) plus 0.1% of the travel: the axis was not sliding
    steadily (stick-slip under a coarse velocity sensor), so the mean force is not the slip law at the
    mean speed.
    """
    points, q, dt = [], _resolution(x), float(np.median(np.diff(t)))
    for run in _runs(x):
        tt, xx, ff = t[run], x[run], force[run]
        cruise = _cruise(tt, xx, q, dt)
        if cruise is None:
            continue
        w = _window(xx[cruise], tt[cruise], q, dt)
        if cruise.stop - cruise.start < 4 * w:
            continue
        # the velocity a window's length inside each end of the cruise; between those instants the mean
        # acceleration is exactly their difference over the time, whatever the settling's shape
        inner = slice(cruise.start + w, cruise.stop - w)
        v_start = np.polyfit(tt[cruise.start : inner.start + w], xx[cruise.start : inner.start + w], 1)[0]
        v_end = np.polyfit(tt[inner.stop - w : cruise.stop], xx[inner.stop - w : cruise.stop], 1)[0]
        tc, xc = tt[inner], xx[inner]
        slope, icpt = np.polyfit(tc, xc, 1)
        wander = float(np.sqrt(np.mean((xc - (slope * tc + icpt)) ** 2)))
        travel = abs(float(xc[-1] - xc[0]))
        points.append({"v_m_s": float((xc[-1] - xc[0]) / (tc[-1] - tc[0])),
                       "a_m_s2": float((v_end - v_start) / (tc[-1] - tc[0])), "force_n": float(np.mean(ff[inner])),
                       "t0_s": float(tc[0]), "duration_s": float(tc[-1] - tc[0]), "wander_m": wander,
                       "steady": wander <= 2 * q / math.sqrt(12) + 1e-3 * travel})  # fmt: skip
    return points


def _cruise(tt: np.ndarray, xx: np.ndarray, q: float, dt: float) -> slice | None:
    """The cruise of a stretch: the longest run where the local velocity stays within 2% of the velocity
    over the stretch's middle half in time, less its first :data:`SETTLE_FRACTION`.

    The local velocity is a centred difference over a window long enough for ten position codes (and at
    least 10 ms), so that the sensor's resolution is under 10% of it; the run is shrunk by a window at each
    end, so no sample of the ramps, where the force also accelerates the carriage, is averaged.
    """
    n = len(tt)
    mid = slice(n // 4, 3 * n // 4)
    if mid.stop - mid.start < 4:
        return None
    v_mid = float(np.median(np.diff(xx[mid]) / np.diff(tt[mid]))) if q < 1e-6 else float(
        (xx[mid.stop - 1] - xx[mid.start]) / (tt[mid.stop - 1] - tt[mid.start]))  # fmt: skip
    if v_mid == 0.0:
        return None
    w = _window_for(v_mid, q, dt)
    if n <= 4 * w + 8:
        return None
    v_loc = (xx[2 * w :] - xx[: -2 * w]) / (tt[2 * w :] - tt[: -2 * w])
    resolution = q / (2 * w * dt)  # of v_loc: one position code over the window
    steady = np.concatenate([[False], np.abs(v_loc - v_mid) <= 0.02 * abs(v_mid) + resolution, [False]])
    edges = np.flatnonzero(np.diff(steady.astype(int)))
    if len(edges) < 2:
        return None
    starts, stops = edges[::2], edges[1::2]
    k = int(np.argmax(stops - starts))
    first, last = starts[k] + 2 * w, stops[k] - 1  # indices into the stretch, shrunk by a window each side
    first += int(SETTLE_FRACTION * (last - first))
    return slice(first, last + 1) if last - first >= 4 else None


def _window_for(v: float, q: float, dt: float) -> int:
    """Half-window (samples) of a velocity estimate: ten position codes at ``v``, and at least 10 ms."""
    return max(math.ceil(5 * q / (abs(v) * dt)), int(0.01 / dt), 1)


def _window(xx: np.ndarray, tt: np.ndarray, q: float, dt: float) -> int:
    v = (xx[-1] - xx[0]) / (tt[-1] - tt[0])
    return _window_for(v, q, dt) if v else 1


def _resolution(x: np.ndarray) -> float:
    """The log's position resolution: its smallest step (the sensor's code), at least 1 nm."""
    steps = np.abs(np.diff(x))
    steps = steps[steps > 1e-12]
    return max(float(np.min(steps)) if len(steps) else 1e-9, 1e-9)


def fit_direction(points: list[dict[str, Any]], sign: float, mass_kg: float | None, *,
                  strict: bool = True) -> dict[str, Any]:  # fmt: skip
    """The slip law fitted to one direction's steady points, with 95% intervals and the residual.

    A point's force is the slip law plus the inertia's share M a; with ``mass_kg`` None, M is fitted too.
    ``strict=False`` (a start for the loop fit, not a result) takes every point where too few are steady and
    lets a loose fit through.
    """
    from scipy.optimize import curve_fit  # imported here: only identification needs it

    pts = [p for p in points if np.sign(p["v_m_s"]) == sign and p["steady"]]
    if not strict and len(pts) < MIN_POINTS:
        pts = [p for p in points if np.sign(p["v_m_s"]) == sign]
    if len(pts) < MIN_POINTS:
        raise InputError(f"{len(pts)} steady plateaus in the {'+' if sign > 0 else '-'} direction; the fit needs "
                         f"{MIN_POINTS}: log more constant-velocity plateaus")  # fmt: skip
    va = np.array([[abs(p["v_m_s"]), sign * p["a_m_s2"]] for p in pts]).T
    f = np.array([sign * p["force_n"] for p in pts])
    fixed = mass_kg is not None

    def model(v_a: np.ndarray, fs: float, df: float, xcr: float, b: float, m: float = 0.0) -> np.ndarray:
        return slip(v_a[0], fs, df, xcr, b) + (mass_kg if fixed else m) * v_a[1]

    p0 = [float(f[np.argmin(va[0])]), max(float(f.max() - f.min()), 1e-3), float(np.median(va[0])), 0.0]
    lo, hi = [0, 0, 1e-5, 0], [np.inf, np.inf, 10.0, np.inf]
    if not fixed:
        p0, lo, hi = [*p0, 1.0], [*lo, 0.0], [*hi, np.inf]
    try:
        popt, pcov = curve_fit(model, va, f, p0=p0, bounds=(lo, hi), maxfev=20000)
    except (ValueError, RuntimeError) as exc:  # scipy's: a start outside the bounds, no convergence
        raise InputError(f"the {'+' if sign > 0 else '-'} direction's plateaus cannot be fitted ({exc}): the "
                         "forces or speeds of the log do not fit a slip law") from None  # fmt: skip
    err = 1.96 * np.sqrt(np.maximum(np.diag(pcov), 0.0))
    names = NAMES if fixed else (*NAMES, "mass_kg")
    loose = [f"{n} {v:.3g} +- {e:.2g}" for n, v, e in zip(names[:3], popt, err, strict=False) if not e <= 0.5 * v]
    if loose and strict:  # never a plausible-looking law the data do not determine
        raise InputError(f"the {'+' if sign > 0 else '-'} direction's plateaus do not determine the slip law "
                         f"({'; '.join(loose)}, 95%): the axis did not slide steadily, or the plateaus do not "
                         "span the Stribeck velocity")  # fmt: skip
    return {
        **{n: float(x) for n, x in zip(names, popt, strict=True)},
        "ci95": {n: float(e) for n, e in zip(names, err, strict=True)},
        "residual_rms_n": float(np.sqrt(np.mean((model(va, *popt) - f) ** 2))),
        "plateaus": len(pts),
        "speed_range_m_s": [float(va[0].min()), float(va[0].max())],
        "mass_kg": float(mass_kg if fixed else popt[-1]),
    }


def identify_axis(t: np.ndarray, x: np.ndarray, force: np.ndarray, mass_kg: float | None = None) -> dict[str, Any]:
    """Both directions of one axis: the fits, and every point they were fitted to."""
    points = plateaus(t, x, force)
    return {"positive": fit_direction(points, 1.0, mass_kg), "negative": fit_direction(points, -1.0, mass_kg),
            "points": points}  # fmt: skip


def karnopp_params(axis: dict[str, Any]) -> dict[str, float]:
    """The fit as :class:`~xytable.physics.params.FrictionParams` fields (the stick band left at its default)."""
    pos, neg = axis["positive"], axis["negative"]
    return {
        "static_pos_n": pos["static_n"], "static_neg_n": neg["static_n"],
        "drop_pos_n": min(pos["drop_n"], pos["static_n"]), "drop_neg_n": min(neg["drop_n"], neg["static_n"]),
        "stribeck_pos_m_s": pos["stribeck_m_s"], "stribeck_neg_m_s": neg["stribeck_m_s"],
        "viscous_pos_n_s_per_m": pos["viscous_n_s_per_m"], "viscous_neg_n_s_per_m": neg["viscous_n_s_per_m"],
    }  # fmt: skip


def check_log(t: np.ndarray, columns: dict[str, np.ndarray], source: str) -> None:
    """Refuse a log the fit cannot use, naming what is wrong."""
    if len(t) < 100 or not np.all(np.diff(t) > 0):
        raise InputError(f"{source}: time must increase over at least 100 samples")
    for name, col in columns.items():
        if not np.all(np.isfinite(col)):
            raise InputError(
                f"{source}: column {name!r} has a non-finite value at row {int(np.argmin(np.isfinite(col))) + 2}"
            )
    if math.isclose(float(np.ptp(next(iter(columns.values())))), 0.0):
        raise InputError(f"{source}: the position never changes")


def load_identified(path: str, axis: str) -> dict[str, float]:
    """The Karnopp parameters of ``axis`` ("x" or "y") from an ``identified.json`` (of a LuGre fit: its steady
    curve's); refused naming the file."""
    import json

    text = read_text(path, what="file", max_bytes=NOMINAL_MAX_BYTES)
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError):
        raise InputError(f"{path}: not an identified.json (not JSON)") from None
    if not isinstance(doc, dict) or doc.get("law") not in ("karnopp", "lugre") or not isinstance(doc.get("axes"), dict):
        raise InputError(f"{path}: not an identified.json of xytable identify (law karnopp or lugre, axes)")
    if axis not in doc["axes"]:
        raise InputError(f"{path}: holds axes {', '.join(doc['axes'])}, not {axis!r}")
    entry = doc["axes"][axis]
    params = entry.get("karnopp") if isinstance(entry, dict) else None
    if not isinstance(params, dict):
        raise InputError(f"{path}: axis {axis!r} has no karnopp parameters")
    fields = dataclasses.fields(FrictionParams)
    known = [f.name for f in fields]
    unknown = [k for k in params if k not in known]
    if unknown:
        raise InputError(
            f"{path}: axis {axis!r}: karnopp.{unknown[0]} is not one of its parameters ({', '.join(known)})"
        )
    missing = [f.name for f in fields if f.name not in params and f.default is dataclasses.MISSING]
    if missing:
        raise InputError(f"{path}: axis {axis!r}: karnopp.{missing[0]} is missing")
    return params

"""Tracking and contouring metrics of a run, in m.

The circle metrics follow the circular test of ISO 230-4: radii about the
least-squares centre, over whole revolutions.  :mod:`xytable.analysis.circular` builds
the full two-direction report on the same functions.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from xytable.core.validate import InputError

# Axis reversals on a circle about its centre: X turns where x is extreme.
REVERSAL_ANGLES_DEG = {0.0: "x", 90.0: "y", 180.0: "x", 270.0: "y"}
SPIKE_WINDOW_DEG = 30.0  # half-width of the window searched for a reversal spike
BASELINE_ORDER = 2  # Fourier order of the baseline: centre offset and ovality are not spikes

BLOCK = 1 << 16  # samples a block of the metrics' sums: bounded temporaries, whatever the run's length


def tracking_metrics(t: np.ndarray, ref: np.ndarray, pos: np.ndarray, *, from_s: float = 0.0) -> dict[str, Any]:
    """RMS and max of the tracking error ref - pos, (n, 2) each, over t >= from_s (t sorted); summed a block at
    a time, so that no copy of the run's length is made."""
    i0 = int(np.searchsorted(t, from_s))
    if i0 >= len(t):
        raise InputError(f"no samples after {from_s:.3g} s")
    sq, mx, nsq, nmx = np.zeros(2), np.zeros(2), 0.0, 0.0
    for b in range(i0, len(t), BLOCK):
        err = ref[b : b + BLOCK] - pos[b : b + BLOCK]
        e2 = err * err
        sq += e2.sum(axis=0)
        mx = np.maximum(mx, np.abs(err).max(axis=0))
        n2 = e2[:, 0] + e2[:, 1]
        nsq += float(n2.sum())
        nmx = float(np.maximum(nmx, n2.max()))  # np.maximum: a NaN stays NaN, as np.max kept it
    m = len(t) - i0
    axes = {
        name: {"rms_tracking_error_m": float(np.sqrt(sq[i] / m)), "max_tracking_error_m": float(mx[i])}
        for i, name in enumerate("xy")
    }
    return {"rms_tracking_error_m": float(np.sqrt(nsq / m)), "max_tracking_error_m": float(np.sqrt(nmx)), "axes": axes}


def fit_circle(xy: np.ndarray, iterations: int = 20) -> tuple[float, float, float]:
    """Least-squares circle of points ``xy`` (n, 2): centre and radius minimising sum (|p - c| - R)^2.

    Starts from the algebraic (Kasa) fit and refines with Gauss-Newton, each step's normal equations summed a
    block at a time, so that no (n, 3) matrix is built (3x3 systems: the conditioning is the circle's).
    """
    n = len(xy)
    ata, atb = np.zeros((3, 3)), np.zeros(3)
    for b in range(0, n, BLOCK):
        x, y = xy[b : b + BLOCK, 0], xy[b : b + BLOCK, 1]
        a = np.column_stack([x, y, np.ones_like(x)])
        ata += a.T @ a
        atb += a.T @ (x * x + y * y)
    (p, q, s), *_ = np.linalg.lstsq(ata, atb, rcond=None)
    c = np.array([p / 2.0, q / 2.0])
    radius = math.sqrt(s + c @ c)
    for _ in range(iterations):
        jtj, jtf = np.zeros((3, 3)), np.zeros(3)
        for b in range(0, n, BLOCK):
            d = xy[b : b + BLOCK] - c
            r = np.hypot(d[:, 0], d[:, 1])
            jac = np.column_stack([-d[:, 0] / r, -d[:, 1] / r, -np.ones_like(r)])
            jtj += jac.T @ jac
            jtf += jac.T @ (r - radius)
        step, *_ = np.linalg.lstsq(jtj, -jtf, rcond=None)
        c = c + step[:2]
        radius += step[2]
        if np.max(np.abs(step)) < 1e-15:
            break
    return float(c[0]), float(c[1]), float(radius)


def polar(xy: np.ndarray, centre: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Angle in degrees [0, 360) and radius about ``centre`` for points (n, 2)."""
    d = xy - np.asarray(centre)
    return np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 360.0, np.hypot(d[:, 0], d[:, 1])


def _wrap(deg: np.ndarray) -> np.ndarray:
    return (deg + 180.0) % 360.0 - 180.0


def _fourier(theta_deg: np.ndarray, order: int) -> np.ndarray:
    th = np.radians(theta_deg)
    cols = [np.ones_like(th)]
    for k in range(1, order + 1):
        cols += [np.cos(k * th), np.sin(k * th)]
    return np.column_stack(cols)


PolarAt = Callable[[Any], tuple[np.ndarray, np.ndarray]]  # samples (a slice or indices) -> angle (deg), radius


def _angular_speed_deg_s(polar_at: PolarAt, t: np.ndarray) -> float:
    """The path's median angular speed, from each sample to the next, built a block at a time."""
    rate = np.empty(len(t) - 1)
    for b in range(0, len(rate), BLOCK):
        e = min(b + BLOCK, len(rate))
        theta = polar_at(slice(b, e + 1))[0]
        rate[b:e] = np.abs(_wrap(np.diff(theta))) / (t[b + 1 : e + 1] - t[b:e])
    return float(np.median(rate, overwrite_input=True))


def _baseline(polar_at: PolarAt, n: int, window_deg: float, order: int) -> tuple[np.ndarray, dict]:
    """The Fourier baseline's coefficients, fitted outside every reversal window, and each window's samples;
    the normal equations summed a block at a time."""
    k = 2 * order + 1
    btb, btr, outside = np.zeros((k, k)), np.zeros(k), 0
    windows: dict[float, list[np.ndarray]] = {angle: [] for angle in REVERSAL_ANGLES_DEG}
    for b in range(0, n, BLOCK):
        th, rad = polar_at(slice(b, b + BLOCK))
        near = np.zeros(len(th), bool)
        for angle, found in windows.items():
            w = np.abs(_wrap(th - angle)) <= window_deg
            found.append(np.flatnonzero(w) + b)
            near |= w
        basis = _fourier(th[~near], order)
        btb += basis.T @ basis
        btr += basis.T @ rad[~near]
        outside += int(np.count_nonzero(~near))
    if outside < 4 * k:
        raise InputError("too few samples outside the reversal windows to fit a baseline")
    coef, *_ = np.linalg.lstsq(btb, btr, rcond=None)
    return coef, {angle: np.concatenate(found) for angle, found in windows.items()}


def reversal_spikes(
    theta_deg: np.ndarray,
    r: np.ndarray,
    t: np.ndarray,
    *,
    window_deg: float = SPIKE_WINDOW_DEG,
    order: int = BASELINE_ORDER,
) -> list[dict[str, Any]]:
    """Spikes of the radius r(theta) at the four axis reversals, above a baseline.

    The baseline is a Fourier series of ``order`` fitted to the samples
    outside every window of +-``window_deg`` about a reversal.  A spike's
    height is the signed residual of largest magnitude inside its window
    (positive outwards); its width is the contiguous stretch around the peak
    where the residual is at least half the height, in degrees, and in
    seconds at the path's median angular speed.  Samples (n,) each, in time order.
    """
    return spikes_of(lambda sel: (theta_deg[sel], r[sel]), t, window_deg=window_deg, order=order)


def spikes_of(
    polar_at: PolarAt, t: np.ndarray, *, window_deg: float = SPIKE_WINDOW_DEG, order: int = BASELINE_ORDER
) -> list[dict[str, Any]]:
    """:func:`reversal_spikes` of the samples ``polar_at`` gives (their angles and radii, computed a block
    at a time where they are not kept), with the residual computed inside the windows only."""
    coef, windows = _baseline(polar_at, len(t), window_deg, order)
    deg_per_s = _angular_speed_deg_s(polar_at, t)  # feed as angular speed
    spikes = []
    for angle, axis in REVERSAL_ANGLES_DEG.items():
        idx = windows[angle]
        if len(idx) == 0:
            continue
        theta, rad = polar_at(idx)
        resid = rad - _fourier(theta, order) @ coef
        at_peak = int(np.argmax(np.abs(resid)))
        height = float(resid[at_peak])
        # Width in angle, walking out from the peak through the window's samples
        # sorted by angle (robust to a path that starts at a reversal).
        rel = _wrap(theta - theta[at_peak])
        by_angle = np.argsort(rel, kind="stable")
        rel, big = rel[by_angle], np.abs(resid[by_angle]) >= 0.5 * abs(height)
        at = int(np.searchsorted(rel, 0.0))
        lo, hi = at, at
        while lo > 0 and big[lo - 1]:
            lo -= 1
        while hi < len(rel) - 1 and big[hi + 1]:
            hi += 1
        width_deg = float(rel[hi] - rel[lo])
        spikes.append(
            {
                "axis": axis,
                "angle_deg": angle,
                "peak_angle_deg": float(theta[at_peak]),
                "height_m": height,
                "width_deg": width_deg,
                "width_s": width_deg / deg_per_s,
            }
        )
    return spikes


def steady_revolutions(t: np.ndarray, period_s: float, *, settle_s: float) -> np.ndarray:
    """Boolean mask of the whole revolutions from the first sample at or after ``settle_s``; refuses a run
    too short for one."""
    dt = t[1] - t[0]
    t0 = t[min(int(np.searchsorted(t, settle_s - 0.5 * dt)), len(t) - 1)]
    n_rev = math.floor((t[-1] + dt - t0) / period_s + 1e-9)
    if n_rev < 1:
        raise InputError(
            f"duration {t[-1] + dt:.3g} s holds no whole revolution of {period_s:.3g} s "
            f"after the {settle_s:.3g} s run-in"
        )
    return (t >= t0) & (t < t0 + n_rev * period_s - 0.5 * dt)


def circle_metrics(
    t: np.ndarray, pos: np.ndarray, *, period_s: float, settle_s: float, nominal_radius_m: float
) -> dict[str, Any]:
    """Circular deviation and reversal spikes of the actual path over whole steady revolutions."""
    steady = steady_revolutions(t, period_s, settle_s=settle_s)
    i0 = int(np.argmax(steady))  # the whole revolutions are one stretch: a view, not a copy
    sel = slice(i0, i0 + int(np.count_nonzero(steady)))
    xy = pos[sel]
    cx, cy, radius = fit_circle(xy)
    spikes = spikes_of(lambda s: polar(xy[s], (cx, cy)), t[sel])  # the angles and radii a block at a time
    lo, hi = math.inf, -math.inf
    for b in range(0, len(xy), BLOCK):
        r = polar(xy[b : b + BLOCK], (cx, cy))[1]
        lo, hi = min(lo, float(r.min())), max(hi, float(r.max()))
    return {
        "circular_deviation_m": hi - lo,
        "max_reversal_spike_m": float(max(abs(s["height_m"]) for s in spikes)),
        "reversal_spikes": spikes,
        "fitted_centre_m": [cx, cy],
        "fitted_radius_m": radius,
        "mean_radial_deviation_m": radius - nominal_radius_m,
        "evaluated_from_s": float(t[sel][0]),
        "evaluated_revolutions": round(float((sel.stop - sel.start) * (t[1] - t[0]) / period_s)),
    }


def step_metrics(t: np.ndarray, ref: np.ndarray, pos: np.ndarray, *, interval_s: float | None = None) -> dict[str, Any]:
    """Settling errors of a step-pulse run, per reference edge and axis.

    After each edge the axis moves, decelerates and sticks; friction shows
    as the error left while it should be at rest.  The settling error is the
    mean |ref - pos| over the second half of the interval to the next edge;
    the final error is the error just before that edge.  A start away from
    the reference counts as an edge at t = 0; a last interval cut short by
    the end of the run is left out: shorter than ``interval_s`` (the path's
    spacing of an axis' edges), or where that is not given, than the median
    of the others.
    """
    steps: list[dict[str, str | float]] = []
    settling: list[float] = []  # each step's settling error, as steps holds it
    for i, axis in enumerate("xy"):
        edges = (np.flatnonzero(np.diff(ref[:, i]) != 0) + 1).tolist()
        if ref[0, i] != pos[0, i]:
            edges.insert(0, 0)
        bounds = [*edges, len(t)]
        gaps = np.diff(bounds)
        whole = round(interval_s / (t[1] - t[0])) if interval_s is not None else None
        cut = len(gaps) > 0 and (
            gaps[-1] < whole if whole is not None else len(gaps) > 1 and gaps[-1] < np.median(gaps[:-1])
        )
        if cut:
            bounds.pop()
        for start, stop in itertools.pairwise(bounds):
            lo = start + (stop - start) // 2
            err = ref[lo:stop, i] - pos[lo:stop, i]
            settling.append(float(np.mean(np.abs(err))))
            steps.append(
                {
                    "axis": axis,
                    "t_s": float(t[start]),
                    "settling_error_m": settling[-1],
                    "final_error_m": float(err[-1]),
                }
            )
    if not steps:
        raise InputError(f"a run of {t[-1] + (t[1] - t[0]):.3g} s holds no whole interval between an axis' steps")
    return {
        "step_settling_error_m": float(np.mean(settling)),
        "max_step_settling_error_m": float(np.max(settling)),
        "steps": steps,
    }


def deviation_per_revolution(t: np.ndarray, pos: np.ndarray, *, period_s: float, from_s: float = 0.0) -> list[float]:
    """G of each whole revolution from ``from_s`` (the run-in: before it, the start-up swamps the rest), each
    about its own centre.

    A learning compensator's curve: how the circular deviation falls as it learns.
    """
    dt = t[1] - t[0]
    n_rev = math.floor((t[-1] + dt - from_s) / period_s + 1e-9)
    out = []
    for k in range(n_rev):
        start = from_s + k * period_s
        sel = (t >= start) & (t < start + period_s) & np.isfinite(pos[:, 0])
        if np.count_nonzero(sel) < 8:
            break
        cx, cy, _ = fit_circle(pos[sel])
        _, r = polar(pos[sel], (cx, cy))
        out.append(float(r.max() - r.min()))
    return out

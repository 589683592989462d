"""Constant-velocity plateaus found in a log by their level: staircases, out-and-back runs and mixtures alike.

1. **Velocity.**  The position's slope over a centred window: the shortest
   of a ladder (5 ms, doubling) over which one position code is at most
   :data:`RESOLUTION` of the slope.  A slow plateau gets a long window and a
   fast one a short one, so that the quantization is a tenth of the speed.
2. **Change points.**  Walking the velocity, a stretch ends where the
   velocity leaves the band about the stretch's mean (:data:`BAND` of it
   plus the window's resolution), where the stretch's whole range exceeds
   twice the band (a creep or a slow settling stays near its own running
   mean), or where it changes sign.  A staircase is cut at every level, an
   out-and-back run at every reversal and stop.
3. **Interior.**  A stretch less a window at each end (so that no sample of
   a ramp enters any window of it), less its first :data:`SETTLE_FRACTION`,
   less the ends where the force has left its level (it leads the velocity
   into a ramp).  There the velocity is constant within the quantization,
   so the inertia's share of the force is near zero by construction.
4. **Point.**  The speed is a line's slope through the interior; the force
   is its mean.  The mean acceleration is the more precise of a quadratic's
   curvature and the change between lines at the two ends, with its
   standard error (:func:`mean_acceleration`): ``M a`` is then taken out
   with an interval that is honest about the quantization.  Standard errors
   count the samples' correlation (the residual's correlation length),
   since 10,000 correlated samples are not 10,000 independent ones.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

RESOLUTION = 0.1  # one position code over the velocity's window is at most this fraction of the speed
BAND = 0.02  # a plateau's velocity stays within this fraction of its mean (plus the window's resolution)
SHORTEST_WINDOW_S = 0.005
SETTLE_FRACTION = 0.1
MIN_INTERIOR = 8  # samples
MIN_INTERIOR_S = 0.1  # shorter is a ramp's inflection, not a plateau
FORCE_BAND = 4.0  # the force stays within this many of its robust spreads (or 0.2%) of its median
MIN_TRAVEL_M = 2e-3  # a run of motion shorter than this is jitter about a stop, not a plateau that never settled
MIN_UNSETTLED_S = 0.5  # and one briefer than this is a ramp or an overshoot
ACF_SAMPLES = 65_536  # a correlation length is measured on at most this many samples


def resolution_m(x: np.ndarray) -> float:
    """The log's position resolution: its smallest step (the sensor's code), at least 1 nm."""
    steps = np.abs(np.diff(x))
    steps = steps[steps > 1e-12]
    return max(float(np.min(steps)) if len(steps) else 1e-9, 1e-9)


def velocity(t: np.ndarray, x: np.ndarray, q: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sample: the velocity (m/s, NaN where no window fits), its resolution (m/s), and its half-window."""
    n, dt = len(t), float(np.median(np.diff(t)))
    v, r, w_of = np.full(n, np.nan), np.full(n, np.inf), np.zeros(n, dtype=np.int64)
    todo = np.ones(n, dtype=bool)
    w = max(1, round(SHORTEST_WINDOW_S / (2 * dt)))
    while todo.any() and 2 * w + 1 <= n // 2:
        span = t[2 * w :] - t[: -2 * w]
        slope, res = (x[2 * w :] - x[: -2 * w]) / span, q / span
        ok = np.zeros(n, dtype=bool)
        ok[w:-w] = todo[w:-w] & (res <= RESOLUTION * np.abs(slope))
        last = 2 * (2 * w) + 1 > n // 2  # the longest window: what is still undecided takes it
        take = ok | (todo & last)
        take[:w], take[-w:] = False, False
        v[take], r[take], w_of[take] = slope[take[w:-w]], res[take[w:-w]], w
        todo &= ~take
        w *= 2
    return v, r, w_of


def stretches(v: np.ndarray, r: np.ndarray, step: int) -> list[tuple[int, int, float]]:
    """(start, stop, mean velocity) of each stretch of ``v`` (sampled every ``step``) within the band: each
    sample within the band about the stretch's mean, and the stretch's whole range within twice it, so that a
    slow drift (a creep, a settling) is not one plateau however gently it goes."""
    out, start, total, count, lo, hi = [], -1, 0.0, 0, 0.0, 0.0
    for i in range(0, len(v), step):
        vi = v[i]
        if start >= 0:
            m = total / count
            band = BAND * abs(m) + r[i]
            if math.isfinite(vi) and vi * m > 0 and abs(vi - m) <= band and max(hi, vi) - min(lo, vi) <= 2 * band:
                total, count, lo, hi = total + vi, count + 1, min(lo, vi), max(hi, vi)
                continue
            out.append((start, i, m))
            start = -1
        if math.isfinite(vi) and abs(vi) > r[i]:
            start, total, count, lo, hi = i, vi, 1, vi, vi
        elif math.isfinite(vi):
            out.append((i, i + step, 0.0))  # at rest within the resolution: a stop, an anchor for the mass
    if start >= 0:
        out.append((start, len(v), total / count))
    return _merge_stops(out)


def _merge_stops(out: list[tuple[int, int, float]]) -> list[tuple[int, int, float]]:
    merged: list[tuple[int, int, float]] = []
    for s in out:
        if merged and s[2] == 0.0 and merged[-1][2] == 0.0 and merged[-1][1] == s[0]:
            merged[-1] = (merged[-1][0], s[1], 0.0)
        else:
            merged.append(s)
    return merged


def _force_level(f: np.ndarray, first: int, last: int) -> tuple[int, int]:
    """The part of ``f[first:last]`` about its middle half where the force is at its level.

    The force leads the velocity: a ramp's command changes it by tens of newtons before the velocity has
    moved by the band, so a stretch cut by its velocity alone ends in a ramp's force.  The band is
    :data:`FORCE_BAND` robust spreads of the middle half (its hunting, under a coarse sensor), at least 0.2%."""
    n = last - first
    if n < 4:
        return first, last
    seg = f[first:last]
    core = seg[n // 4 : 3 * n // 4]
    med = float(np.median(core))
    spread = 1.4826 * float(np.median(np.abs(core - med)))
    ok = np.abs(seg - med) <= max(FORCE_BAND * spread, 2e-3 * abs(med), 1e-9)
    bad = np.flatnonzero(~ok)
    lo = bad[bad < n // 4]
    hi = bad[bad >= 3 * n // 4]
    return first + (int(lo[-1]) + 1 if len(lo) else 0), first + (int(hi[0]) if len(hi) else n)


def correlation_length(e: np.ndarray) -> int:
    """Samples to the first zero of ``e``'s autocorrelation (at least 1): the spacing of independent samples."""
    e = e[:ACF_SAMPLES] - np.mean(e[:ACF_SAMPLES])
    if len(e) < 4 or not np.any(e):
        return 1
    spec = np.fft.rfft(e, 2 * len(e))
    acf = np.fft.irfft(spec * np.conj(spec))[: len(e)]
    below = np.flatnonzero(acf <= 0)
    return max(1, int(below[0]) if len(below) else len(e))


def _line(tau: np.ndarray, x: np.ndarray, q: float) -> tuple[float, float, np.ndarray]:
    """A line through (tau, x): its slope, the slope's standard error (correlation counted), the residual."""
    basis = np.column_stack([np.ones_like(tau), tau])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    e = x - basis @ coef
    var = max(float(np.mean(e**2)), q**2 / 12) * 2 * correlation_length(e)
    return float(coef[1]), math.sqrt(var * float(np.linalg.inv(basis.T @ basis)[1, 1])), e


def mean_acceleration(t: np.ndarray, x: np.ndarray, q: float, w: int) -> tuple[float, float]:
    """The interior's mean acceleration (m/s^2) and its standard error, two ways.

    A: a quadratic's curvature over the whole interior: precise under coarse codes, but biased where the
    velocity still settles in a shape no parabola has.  B: the velocity's change between lines over a window at
    each end, over the time: the momentum balance itself, unbiased, but noisy under coarse codes.  The more
    precise is taken; A's error counts what B says of its bias beyond B's own noise."""
    tau, n = t - t.mean(), len(t)
    basis = np.column_stack([np.ones_like(tau), tau, tau**2])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    e = x - basis @ coef
    var = max(float(np.mean(e**2)), q**2 / 12) * 2 * correlation_length(e)
    a_quad, se_quad = 2 * float(coef[2]), 2 * math.sqrt(var * float(np.linalg.inv(basis.T @ basis)[2, 2]))
    w = min(max(w, 2), n // 4)
    v0, s0, _ = _line(tau[: 2 * w], x[: 2 * w], q)
    v1, s1, _ = _line(tau[-2 * w :], x[-2 * w :], q)
    span = float(t[-w - 1] - t[w - 1])  # between the two windows' centres, n - 2w samples apart
    a_ends, se_ends = (v1 - v0) / span, math.hypot(s0, s1) / span
    if se_ends <= se_quad:
        return a_ends, se_ends
    return a_quad, math.hypot(se_quad, max(0.0, abs(a_quad - a_ends) - 2 * se_ends))


def force_noise(f: np.ndarray) -> float:
    """The standard error of a plateau's mean force from the force signal's noise.

    The mean force less the inertia's mean share is friction's mean exactly (the momentum balance), however the
    force moves: a settling transient or a loop's hunting is no error in it.  What is, is the signal's noise,
    which its sample-to-sample differences show (a smooth transient barely moves them)."""
    d = np.diff(f)
    if len(d) < 2:
        return 0.0
    sigma = float(np.std(d)) / math.sqrt(2)
    return sigma / math.sqrt(max(len(f) / (2 * correlation_length(d)), 1.0))


def point(t: np.ndarray, x: np.ndarray, f: np.ndarray, q: float, w: int) -> dict[str, Any]:
    """One plateau interior's (v, F) point, its mean acceleration and their standard errors."""
    slope, _, e = _line(t - t.mean(), x, q)
    wander = float(np.sqrt(np.mean(e**2)))
    travel = abs(float(x[-1] - x[0]))
    a, a_se = mean_acceleration(t, x, q, w)
    return {
        "v_m_s": slope,
        "force_n": float(np.mean(f)),
        "force_se_n": force_noise(f),
        "a_m_s2": a,
        "a_se_m_s2": a_se,
        "t0_s": float(t[0]),
        "duration_s": float(t[-1] - t[0]),
        "wander_m": wander,
        # stick-slip under a coarse velocity code: the mean force is then not the law at the mean speed
        "steady": wander <= 2 * q / math.sqrt(12) + 1e-3 * travel,
    }


def find(t: np.ndarray, x: np.ndarray, f: np.ndarray) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The plateaus of one gap-free piece of a log (t s, x m, f N, each (n,)), and the runs of motion (between
    stops and reversals) that never settled.  A plateau's ``rows`` are its interior's first and last index;
    ``after`` is where its approach began: the previous plateau's index (the same direction, no stop between),
    "stop", ("reversal", index) (the previous plateau, the other way), or None (the log's start), which the
    mass's impulses read."""
    q = resolution_m(x)
    v, r, w_of = velocity(t, x, q)
    step = max(1, int(np.min(w_of[w_of > 0])) // 2) if np.any(w_of > 0) else 1
    points: list[dict[str, Any]] = []
    unsettled: list[dict[str, Any]] = []
    before: Any = None
    stop_row = 0
    run: list[tuple[int, int, float, bool]] = []  # the moving stretches since the last stop or reversal: plateau?

    def end_run() -> None:
        long = t[run[-1][1] - 1] - t[run[0][0]] >= MIN_UNSETTLED_S if run else False
        if long and not any(s[3] for s in run) and abs(x[run[-1][1] - 1] - x[run[0][0]]) >= MIN_TRAVEL_M:
            speeds = [abs(s[2]) for s in run]
            unsettled.append(
                {
                    "t0_s": float(t[run[0][0]]),
                    "duration_s": float(t[run[-1][1] - 1] - t[run[0][0]]),
                    "sign": float(np.sign(run[0][2])),
                    "speed_m_s": [min(speeds), max(speeds)],
                }
            )
        run.clear()

    for a, b, m in stretches(v, r, step):
        b = min(b, len(t))
        if m == 0.0:
            end_run()
            before, stop_row = "stop", b - 1
            continue
        if run and run[-1][2] * m < 0:  # a reversal: the next plateau's ramp starts at the last one, through it
            end_run()
            before = ("reversal", before) if isinstance(before, int) else None
        w = int(np.max(w_of[a:b]))
        first, last = a + w, b - w
        first += int(SETTLE_FRACTION * max(last - first, 0))
        first, last = _force_level(f, first, last)
        if last - first < max(2 * w, MIN_INTERIOR) or t[last - 1] - t[first] < MIN_INTERIOR_S:
            run.append((a, b, m, False))
            continue
        p = point(t[first:last], x[first:last], f[first:last], q, w)
        band = BAND * abs(m) + float(np.max(r[first:last]))
        if isinstance(before, int) and run and abs(p["v_m_s"] - points[before]["v_m_s"]) <= band:
            # the same level, cut in two by a settling wobble: one plateau, the longer piece (two points of one
            # level would count it twice, the floor of their errors weighing a fragment like the whole)
            if p["duration_s"] <= points[before]["duration_s"]:
                run.append((a, b, m, True))
                continue
            p["after"] = points[before]["after"]
            if "stop_row" in points[before]:
                p["stop_row"] = points[before]["stop_row"]
            p["rows"], p["v_band_m_s"] = [first, last - 1], band
            points[before] = p
            run.append((a, b, m, True))
            continue
        p["rows"], p["after"] = [first, last - 1], before
        p["v_band_m_s"] = band  # the instantaneous velocity's bound
        if before == "stop":
            p["stop_row"] = stop_row
        before = len(points)
        points.append(p)
        run.append((a, b, m, True))
    end_run()
    return points, unsettled

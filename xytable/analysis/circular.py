"""The circular test of ISO 230-4, for simulated runs and for measured paths.

Definitions implemented (r(theta) = |p - c|, c the least-squares centre
unless a centre is given):

* radial deviation F: max and min of r - R_nominal;
* circular deviation G (per direction): max r - min r about that direction's own centre;
* bi-directional circular deviation G(b): max r - min r of both paths about one common centre;
* mean radial deviation D: the common fitted radius minus R_nominal;
* circular hysteresis H: max over theta of |r_cw(theta) - r_ccw(theta)|, both about the common centre,
  compared in 1-degree bins;
* reversal spikes at 0, 90, 180, 270 degrees: see :func:`xytable.analysis.metrics.reversal_spikes`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from xytable.analysis.ballbar import diagnose
from xytable.analysis.csv_log import MIN_SAMPLES_PER_REV, check_encloses
from xytable.analysis.metrics import fit_circle, polar, reversal_spikes
from xytable.core.validate import InputError

DEFAULT_PITCH_M = 0.020  # the cyclic error's pitch: the screw lead of TableParams


def direction_of(xy: np.ndarray, centre: tuple[float, float]) -> str:
    """'ccw' or 'cw' from the sign of the swept angle."""
    theta = np.unwrap(np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0]))
    return "ccw" if theta[-1] > theta[0] else "cw"


def whole_revolutions(t: np.ndarray, xy: np.ndarray, centre: tuple[float, float]) -> np.ndarray:
    """Mask of the whole revolutions swept from the first sample; refuses less than one."""
    theta = np.unwrap(np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0]))
    swept = np.abs(theta - theta[0])
    n_rev = math.floor(swept.max() / (2 * math.pi) + 2e-3)  # a sample's worth of tolerance (0.7 degrees)
    if n_rev < 1:
        raise InputError(f"the path sweeps {math.degrees(swept.max()):.0f} degrees, less than one revolution")
    mask = swept <= n_rev * 2 * math.pi
    if np.count_nonzero(mask) < MIN_SAMPLES_PER_REV * n_rev:
        raise InputError(f"too few samples for a revolution: {np.count_nonzero(mask)} (need {MIN_SAMPLES_PER_REV})")
    return mask


def evaluate_direction(
    t: np.ndarray, xy: np.ndarray, *, nominal_radius_m: float, centre: tuple[float, float] | None = None
) -> dict[str, Any]:
    """One direction's figures over its whole revolutions.  ``t`` (n,), ``xy`` (n, 2) in s and m."""
    guess = centre or fit_circle(xy)[:2]
    sel = whole_revolutions(t, xy, guess)
    t, xy = t[sel], xy[sel]
    cx, cy, radius = fit_circle(xy)
    c = centre or (cx, cy)
    check_radius(radius, nominal_radius_m)
    theta, r = polar(xy, c)
    spikes = reversal_spikes(theta, r, t)
    return {
        "direction": direction_of(xy, c),
        "centre_m": list(c),
        "fitted_radius_m": radius,
        "circular_deviation_m": float(r.max() - r.min()),
        "radial_deviation_max_m": float(r.max() - nominal_radius_m),
        "radial_deviation_min_m": float(r.min() - nominal_radius_m),
        "reversal_spikes": [
            {k: s[k] for k in ("axis", "angle_deg", "peak_angle_deg", "height_m", "width_deg", "width_s")}
            for s in spikes
        ],
        "samples": len(t),
        "_t": t,
        "_xy": xy,
    }


def check_radius(fitted: float, nominal: float, tolerance: float = 0.25) -> None:
    if not abs(fitted - nominal) <= tolerance * nominal:
        raise InputError(
            f"radius {nominal} m does not fit the path: its least-squares radius is {fitted:.6g} m "
            f"(more than {100 * tolerance:.0f}% off)"
        )


def _binned(theta: np.ndarray, r: np.ndarray) -> np.ndarray:
    bins = np.floor(theta).astype(int) % 360
    sums = np.bincount(bins, r, minlength=360)
    counts = np.bincount(bins, minlength=360)
    with np.errstate(invalid="ignore"):
        return sums / counts


def bidirectional(dirs: dict[str, dict[str, Any]], *, nominal_radius_m: float, centre: tuple[float, float] | None):
    """G(b), H and D from both directions about one common centre."""
    xy = np.concatenate([d["_xy"] for d in dirs.values()])
    cx, cy, radius = fit_circle(xy)
    c = centre or (cx, cy)
    r_all = polar(xy, c)[1]
    out: dict[str, Any] = {
        "bidirectional_deviation_m": float(r_all.max() - r_all.min()),
        "mean_radial_deviation_m": float(radius - nominal_radius_m),
        "common_centre_m": list(c),
    }
    if {"cw", "ccw"} <= set(dirs):
        b_cw = _binned(*polar(dirs["cw"]["_xy"], c))
        b_ccw = _binned(*polar(dirs["ccw"]["_xy"], c))
        out["hysteresis_m"] = float(np.nanmax(np.abs(b_cw - b_ccw)))
    else:
        out["hysteresis_m"] = None
    return out


TURN_BACK_DEG = 2.0  # a pass that goes back by more than this has turned: noise is 1e-3 degrees


def _turned_back_at(theta: np.ndarray) -> int | None:
    """The first sample where ``theta`` (rad, unwrapped) has gone back by more than :data:`TURN_BACK_DEG` from
    its extreme so far in its direction of travel, or None."""
    sign = 1.0 if theta[-1] >= theta[0] else -1.0
    back = np.maximum.accumulate(sign * theta) - sign * theta
    over = np.flatnonzero(back > math.radians(TURN_BACK_DEG))
    return int(over[0]) if len(over) else None


def split_directions(t: np.ndarray, xy: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """One pass, or two if the path turns back once and sweeps another revolution the other way; a path that
    turns back twice, or comes back less than a revolution, is refused (it would be evaluated as a pass)."""
    c = fit_circle(xy)[:2]
    theta = np.unwrap(np.arctan2(xy[:, 1] - c[1], xy[:, 0] - c[0]))
    k = int(np.argmax(np.abs(theta - theta[0])))
    passes = [(t[: k + 1], xy[: k + 1], theta[: k + 1]), (t[k:], xy[k:], theta[k:])]
    back = abs(theta[-1] - theta[k])
    if back <= math.radians(TURN_BACK_DEG):
        passes = [(t, xy, theta)]
    elif back < 2 * math.pi * 0.99:
        raise InputError(
            f"the path turns back at t = {t[k]:g} s and then sweeps {math.degrees(back):.0f} degrees, "
            "less than a revolution: give whole passes (one, or one each way)"
        )
    elif k < MIN_SAMPLES_PER_REV:
        raise InputError(
            f"the path turns back at t = {t[k]:g} s after {k + 1} samples, too few for a revolution "
            f"(need {MIN_SAMPLES_PER_REV}): give whole passes (one, or one each way)"
        )
    for tt, _, th in passes:
        at = _turned_back_at(th)
        if at is not None:
            raise InputError(
                f"the path turns back more than once (again at t = {tt[at]:g} s): give one pass, or one pass each way"
            )
    return [(tt, pp) for tt, pp, _ in passes]


def evaluate_paths(
    paths: list[tuple[np.ndarray, np.ndarray]],
    *,
    nominal_radius_m: float,
    centre: tuple[float, float] | None = None,
    reference_centre: tuple[float, float] | None = None,
    pitch_m: float = DEFAULT_PITCH_M,
    timed: bool = True,
) -> dict[str, Any]:
    """The report for one or two directions' paths [(t (n,), xy (n, 2)), ...].

    ``centre`` fixes the centre of the ISO figures (default: least squares).  The diagnostics
    (:mod:`xytable.analysis.ballbar`) measure the centre offset from ``reference_centre`` (the
    commanded centre; default ``centre``); with neither they are about the least-squares centre.
    ``timed`` False: ``t`` is a placeholder (an export without a feed), so nothing in seconds is reported.
    """
    dirs: dict[str, dict[str, Any]] = {}
    for t, xy in paths:
        check_encloses(np.asarray(xy, dtype=float), "the measured path")
        d = evaluate_direction(t, xy, nominal_radius_m=nominal_radius_m, centre=centre)
        if d["direction"] in dirs:
            raise InputError(f"the data hold two separate {d['direction']} passes; give one pass per direction")
        dirs[d["direction"]] = d
    report: dict[str, Any] = {k: v for k, v in dirs.items()}
    report.update(bidirectional(dirs, nominal_radius_m=nominal_radius_m, centre=centre))
    report["conditions"] = {
        "nominal_radius_m": nominal_radius_m,
        "directions": sorted(dirs),
        "centring": "given" if centre else "least-squares",
    }
    report["diagnostics"] = diagnostics(dirs, nominal_radius_m, reference_centre or centre, report, pitch_m)
    if timed:
        step = float(np.median(np.diff(paths[0][0]))) if len(paths[0][0]) > 1 else 0.0
        report["conditions"]["sample_rate_hz"] = 1.0 / step if step > 0 else None
    else:
        report["diagnostics"] |= {
            "servo_mismatch_ms": None,
            "feed_m_s": None,
            "servo_note": "the data hold no time: give the feed for the servo mismatch",
        }
        for d in dirs.values():
            for s in d["reversal_spikes"]:
                s["width_s"] = None
        for s in report["diagnostics"]["reversal_spikes"]:
            s["decay_s"] = None
    return report


def diagnostics(
    dirs: dict[str, dict[str, Any]],
    radius_m: float,
    reference: tuple[float, float] | None,
    report: dict[str, Any],
    pitch_m: float,
) -> dict[str, Any]:
    """The ballbar's diagnosis of the passes, about ``reference`` or else the common least-squares centre."""
    cx, cy = reference if reference is not None else report["common_centre_m"]
    c = (float(cx), float(cy))
    passes, speeds = {}, []
    for key, d in dirs.items():
        theta, r = polar(d["_xy"], c)
        passes[key] = (theta, r - radius_m)
        swept = np.unwrap(np.radians(theta))  # the actual feed: angular rate times the radius traced
        speeds.append(abs(swept[-1] - swept[0]) / (d["_t"][-1] - d["_t"][0]) * float(np.mean(r)))
    out = diagnose(passes, radius_m=radius_m, feed_m_s=float(np.mean(speeds)), pitch_m=pitch_m, centre_m=c)
    out["centring"] = (
        "about the reference centre"
        if reference is not None
        else "about the least-squares centre: the centre offset is not measured (give the centre)"
    )
    return out


def strip_private(report: dict[str, Any]) -> dict[str, Any]:
    """The JSON-ready report (drops the per-sample arrays kept for plotting)."""
    out = {}
    for k, v in report.items():
        out[k] = {kk: vv for kk, vv in v.items() if not kk.startswith("_")} if isinstance(v, dict) else v
    return out

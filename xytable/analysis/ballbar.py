"""Ballbar diagnostics: a circular test's radial error split into the causes a commercial ballbar names.

The radial deviation dr(theta) = r - R about a reference centre is, to first
order in small errors, ex cos(theta) + ey sin(theta) for axis errors ex, ey.
Each cause gives ex, ey a known form, and so dr a known shape in theta and
the direction s (+1 ccw, -1 cw).  With R the radius, v the feed, p the
cyclic pitch, and x = R cos(theta) + cx, y = R sin(theta) + cy:

* centre offset cx, cy (the path's centre less the reference centre):
  ``cx cos + cy sin``;
* mean radial deviation D: ``D``;
* scale mismatch k = kx - ky, axes reading (1 + kx) x and (1 + ky) y:
  ``(R / 2) k cos 2theta`` (the common part is in D);
* squareness a (rad; Y leans towards +X by a, so x reads x + a y):
  ``(R / 2) a sin 2theta``, the same in both directions;
* servo mismatch dt = tx - ty, each axis lagging its reference by t:
  ``s (v / 2) dt sin 2theta``, which changes sign with the direction;
* backlash bx, by (lost motion: the axis stays b / 2 behind in the direction
  of motion, ex = -(bx / 2) sign(vx)): ``-(bx / 2) sign(vx) cos`` and
  ``-(by / 2) sign(vy) sin``, a step of b at each reversal of that axis,
  fitted at each end of the axis apart (X+ where cos > 0, X- where cos < 0;
  Y+ and Y- by sin), as a worn screw's lost motion differs along it;
* lateral play lx, ly (the carriage shifts sideways in its guideways with its
  own direction of travel, ey = -(lx / 2) sign(vx)): ``-(lx / 2) sign(vx) sin``
  and ``-(ly / 2) sign(vy) cos``, no step at the reversal but an offset of
  the other axis that flips there; both directions are needed to see it;
* straightness sx, sy (an axis bowed by s over the test's travel, the middle
  off the line through the ends: ey = sx (1 - (x / R)^2)): ``sx sin^3`` and
  ``sy cos^3``;
* cyclic error of amplitude c along each axis at the pitch p:
  ``c sin(2 pi x / p + phi) cos``, and the same in y.

Both directions are fitted together by linear least squares, leaving out
+-:data:`EXCLUDE_DEG` around the four axis reversals, where stick-slip
spikes would bias the steps.  The spikes are then measured on what the fit
leaves: height (the signed extreme) and width (where the residual exceeds half
of it), per axis and direction.  The fit is of the
radial deviation alone, as a ballbar's is; centre offsets need a reference
centre (given, or the commanded one of a simulated run).  About a
least-squares centre they read what the least-squares circle took of the
other causes' first harmonics (3/4 of a straightness, whose sin^3 and cos^3
hold sin and cos), and are 0 only without them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

EXCLUDE_DEG = 8.0  # half-width left out of the fit around each reversal
SPIKE_DEG = 20.0  # half-width searched for a spike in the fit's residual
REVERSALS = ((0.0, "x"), (90.0, "y"), (180.0, "x"), (270.0, "y"))
TERMS = (
    "offset_x",
    "offset_y",
    "radius",
    "scale",
    "squareness",
    "servo",
    "backlash_x_pos",
    "backlash_x_neg",
    "backlash_y_pos",
    "backlash_y_neg",
    "lateral_x",
    "lateral_y",
    "straightness_x",
    "straightness_y",
    "cyclic_x_sin",
    "cyclic_x_cos",
    "cyclic_y_sin",
    "cyclic_y_cos",
)
BOTH_DIRECTIONS = ("servo", "lateral_x", "lateral_y")  # terms one direction cannot tell from others
# The causes ranked by their share of the circularity, each the terms that make it up (the centre offset
# and the mean radius do not change G, which is about the least-squares circle).
CAUSES = {
    "scale mismatch": ("scale",),
    "squareness": ("squareness",),
    "servo mismatch": ("servo",),
    "backlash X+": ("backlash_x_pos",),
    "backlash X-": ("backlash_x_neg",),
    "backlash Y+": ("backlash_y_pos",),
    "backlash Y-": ("backlash_y_neg",),
    "lateral play X": ("lateral_x",),
    "lateral play Y": ("lateral_y",),
    "straightness X": ("straightness_x",),
    "straightness Y": ("straightness_y",),
    "cyclic X": ("cyclic_x_sin", "cyclic_x_cos"),
    "cyclic Y": ("cyclic_y_sin", "cyclic_y_cos"),
}


def _columns(th: np.ndarray, s: np.ndarray, radius_m: float, feed_m_s: float, pitch_m: float) -> np.ndarray:
    """The basis of :data:`TERMS` at angles ``th`` (rad) in directions ``s``: one column per term."""
    c, si = np.cos(th), np.sin(th)
    vx, vy = -s * si, s * c  # the directions of the axes' velocities
    kx, ky = 2 * math.pi * radius_m * c / pitch_m, 2 * math.pi * radius_m * si / pitch_m
    bx, by = -np.sign(vx) * c / 2, -np.sign(vy) * si / 2
    return np.column_stack(
        [
            c,
            si,
            np.ones_like(th),
            radius_m / 2 * np.cos(2 * th),
            radius_m / 2 * np.sin(2 * th),
            s * feed_m_s / 2 * np.sin(2 * th),
            bx * (c > 0),
            bx * (c < 0),
            by * (si > 0),
            by * (si < 0),
            -np.sign(vx) * si / 2,
            -np.sign(vy) * c / 2,
            si**3,
            c**3,
            np.sin(kx) * c,
            np.cos(kx) * c,
            np.sin(ky) * si,
            np.cos(ky) * si,
        ]
    )


def _near_reversal(theta_deg: np.ndarray, half_deg: float) -> np.ndarray:
    d = np.abs((theta_deg[:, None] - np.array([a for a, _ in REVERSALS]) + 180.0) % 360.0 - 180.0)
    return np.any(d < half_deg, axis=1)


def diagnose(
    passes: dict[str, tuple[np.ndarray, np.ndarray]],
    *,
    radius_m: float,
    feed_m_s: float,
    pitch_m: float,
    centre_m: tuple[float, float],
) -> dict[str, Any]:
    """The diagnostic terms of ``passes`` ({"ccw"|"cw": (theta_deg (n,), dr_m (n,))}) about ``centre_m``.

    With one direction only, squareness and servo mismatch (both sin 2theta) cannot be told apart: their
    sum is reported as ``squareness_or_servo``.
    """
    th_deg = np.concatenate([p[0] for p in passes.values()])
    dr = np.concatenate([p[1] for p in passes.values()])
    s = np.concatenate([np.full(len(p[0]), 1.0 if k == "ccw" else -1.0) for k, p in passes.items()])
    a = _columns(np.radians(th_deg), s, radius_m, feed_m_s, pitch_m)
    keep = ~_near_reversal(th_deg, EXCLUDE_DEG)
    names = list(TERMS)
    if len(passes) == 1:  # servo is sin 2theta as squareness is; lateral play is a radius and a scale there
        a = np.delete(a, [names.index(t) for t in BOTH_DIRECTIONS], axis=1)
        names = [t for t in names if t not in BOTH_DIRECTIONS]
    coef, *_ = np.linalg.lstsq(a[keep], dr[keep], rcond=None)
    fit = dict(zip(names, coef.tolist(), strict=True))
    residual = dr - a @ coef
    out = _terms(fit, radius_m, feed_m_s, pitch_m, both=len(passes) == 2)
    out["residual_rms_m"] = float(np.sqrt(np.mean(residual[keep] ** 2)))
    out["contributions"] = _contributions(
        a,
        coef,
        names,
        dr - a[:, names.index("offset_x")] * fit["offset_x"] - a[:, names.index("offset_y")] * fit["offset_y"],
    )
    out["reversal_spikes"] = _spikes(passes, residual)
    out["centre_m"] = list(centre_m)
    return out


def _terms(fit: dict[str, float], radius_m: float, feed_m_s: float, pitch_m: float, *, both: bool) -> dict:
    sq = fit["squareness"]
    out: dict[str, Any] = {
        "centre_offset_x_m": fit["offset_x"],
        "centre_offset_y_m": fit["offset_y"],
        "mean_radial_deviation_m": fit["radius"],
        "scale_mismatch_um_per_m": fit["scale"] * 1e6,  # X less Y
        "backlash_x_m": (fit["backlash_x_pos"] + fit["backlash_x_neg"]) / 2,
        "backlash_y_m": (fit["backlash_y_pos"] + fit["backlash_y_neg"]) / 2,
        "backlash_x_pos_m": fit["backlash_x_pos"],
        "backlash_x_neg_m": fit["backlash_x_neg"],
        "backlash_y_pos_m": fit["backlash_y_pos"],
        "backlash_y_neg_m": fit["backlash_y_neg"],
        "straightness_x_m": fit["straightness_x"],
        "straightness_y_m": fit["straightness_y"],
        "lateral_play_x_m": fit.get("lateral_x"),
        "lateral_play_y_m": fit.get("lateral_y"),
        "cyclic_x_m": math.hypot(fit["cyclic_x_sin"], fit["cyclic_x_cos"]),
        "cyclic_y_m": math.hypot(fit["cyclic_y_sin"], fit["cyclic_y_cos"]),
        "cyclic_pitch_m": pitch_m,
        "feed_m_s": feed_m_s,
    }
    if both:
        out |= {
            "squareness_um_per_m": sq * 1e6,
            "squareness_arcsec": math.degrees(sq) * 3600,
            "servo_mismatch_ms": fit["servo"] * 1e3,  # X lags Y by this much when positive
        }
    else:
        out |= {
            "squareness_um_per_m": None,
            "squareness_arcsec": None,
            "servo_mismatch_ms": None,
            "squareness_or_servo_m": sq * radius_m / 2,
        }
    return out


def _contributions(a: np.ndarray, coef: np.ndarray, names: list[str], dr: np.ndarray) -> list[dict[str, Any]]:
    """Each cause's share of the circularity, largest first: the peak-to-valley of the radial error it alone
    makes over the test, against the peak-to-valley of the measured radial error about the reference centre
    less the fitted centre offset (the circularity the causes make up).  Causes do not add up to 100%:
    their peaks fall at different angles."""
    span = float(np.max(dr) - np.min(dr))
    out = []
    for cause, terms in CAUSES.items():
        cols = [names.index(t) for t in terms if t in names]
        if not cols:
            continue
        if cause == "squareness" and "servo" not in names:  # one direction: the sin 2theta term is both
            cause = "squareness or servo mismatch"
        shape = a[:, cols] @ coef[cols]
        pv = float(np.max(shape) - np.min(shape))
        out.append({"cause": cause, "pv_m": pv, "percent_of_circularity": 100.0 * pv / span if span > 0 else None})
    return sorted(out, key=lambda c: -c["pv_m"])


def _running_median(x: np.ndarray, width: int = 5) -> np.ndarray:
    if len(x) < width:
        return x
    padded = np.pad(x, width // 2, mode="edge")
    return np.median(np.lib.stride_tricks.sliding_window_view(padded, width), axis=1)


def _spikes(passes: dict[str, tuple[np.ndarray, np.ndarray]], residual: np.ndarray) -> list[dict[str, Any]]:
    """Per direction and reversal: the residual's signed extreme near it, and its width at half height."""
    out, start = [], 0
    for direction, (th_deg, _) in passes.items():
        res = residual[start : start + len(th_deg)]
        start += len(th_deg)
        for angle, axis in REVERSALS:
            d = (th_deg - angle + 180.0) % 360.0 - 180.0
            sel = np.abs(d) < SPIKE_DEG
            if not np.any(sel):
                continue
            order = np.argsort(d[sel])
            dd, rr = d[sel][order], _running_median(res[sel][order])  # one sample astride a step is not a spike
            i = int(np.argmax(np.abs(rr)))
            height = float(rr[i])
            wide = dd[np.abs(rr) >= abs(height) / 2]
            out.append(
                {
                    "direction": direction,
                    "axis": axis,
                    "angle_deg": angle,
                    "height_m": height,
                    "width_deg": float(wide.max() - wide.min()) if len(wide) else 0.0,
                }
            )
    return out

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
* backlash bx, by (lost motion that holds: the axis stays b / 2 behind in the
  direction of motion, ex = -(bx / 2) sign(vx), from one reversal to the next):
  ``-(bx / 2) sign(vx) cos`` and ``-(by / 2) sign(vy) sin``, a step of b at each
  reversal of that axis that holds over the half-circle after it, at each end
  of the axis apart (X+ where cos > 0, X- where cos < 0; Y+ and Y- by sin), as
  a worn screw's lost motion differs along it;
* friction's lost motion at each reversal (the axis sticks there and the loop
  then catches up), in two terms continuous at the reversal, each of the form
  ``(phi / 2L)^2 exp(2 - phi / L)``: the reversal spike after it (phi the arc
  travelled since the reversal), of height h, and the approach before it (phi
  the arc still to go), of height a; h and a per reversal and direction, the
  decay length L per axis.  Each starts from 0 with its slope (the axis stands
  still: its position neither jumps nor kinks), peaks at phi = 2L and decays as
  exp(-phi / L), within a fraction of the half-circle (L up to 15 degrees);
* lateral play lx, ly (the carriage shifts sideways in its guideways with its
  own direction of travel, ey = -(lx / 2) sign(vx)): ``-(lx / 2) sign(vx) sin``
  and ``-(ly / 2) sign(vy) cos``, no step at the reversal but an offset of
  the other axis that flips there; both directions are needed to see it;
* straightness sx, sy (an axis bowed by s over the test's travel, the middle
  off the line through the ends: ey = sx (1 - (x / R)^2)): ``sx sin^3`` and
  ``sy cos^3``;
* cyclic error of amplitude c along each axis at the pitch p:
  ``c sin(2 pi x / p + phi) cos``, and the same in y.

So dr = sum of the terms + a residual.  The terms held over the circle (all
but friction's) are fitted jointly over both directions by linear least
squares, leaving out +-:data:`EXCLUDE_DEG` around the four axis reversals, with
each end's step free: over the few tens of degrees a slow loop takes to catch
up, friction's lost motion looks like a step that holds (on a table with
friction and no backlash it is nearly all of that fit's steps), so those steps
are not yet the backlash.  What tells the two apart everywhere is that a table
cannot jump: friction's lost motion is continuous at the reversal (the axis
stands still, then catches up), while backlash is a step there.  Each end's
backlash is therefore measured on its own, as the jump of dr at the reversal: a
least-squares fit, over +-w about the reversal and both directions, of the
step's column beside, per direction, a cubic on each side sharing its value and
slope at the reversal (whatever is continuous there: friction, the other
terms).  w grows from :data:`STEP_MIN_DEG` in doubling steps to
:data:`STEP_MAX_DEG` while the jump agrees with every narrower window's within
:data:`STEP_AGREE` of that one's standard error (Lepski's rule: the widest
window the data's curvature allows), and the step held over the half-circle is
the backlash where it agrees with them all too (it is the more precise, and
there is no friction's lost motion in it); else the jump is.  A jump's standard
error is the fit's own (Bartlett weights over half the window, for the
residual's correlation) with, in quadrature, the spread of the jumps the same
fit reads where no axis reverses (:func:`~xytable.analysis.ballbar_reversals._placebo`: the trace's own noise); a
backlash's noise is :data:`NOISE_SE` of them, and a backlash within its noise
is none the data can tell from 0.  A drive's play does not jump (its carriage
stands at the reversal while the nut crosses the play): it holds once the loop
has caught up.  So where an end's lost motion held over the half-circle,
fitted outside a growing arc after each reversal, settles once friction's has
decayed (:func:`~xytable.analysis.ballbar_hold.settled_holds`), that is the
end's backlash instead, with the noise that module gives it, where it differs
from the jump by more than twice their noise (a jump cannot see a drive's play) or
is the more precise.  Samples within :data:`STEP_GAP_DEG` of the
reversal (or 2.5 samples) are left out of a jump's fit: where the axis actually
turns is off the nominal angle by the other errors over R.  Friction's terms
are then fitted, by least squares with the decay lengths searched
(:data:`DECAY_DEG`), to what the other terms and the backlash leave, and what
they leave is the residual.  The fit is of the radial deviation alone, as a
ballbar's is; centre offsets need a reference centre (given, or the commanded
one of a simulated run).  About a least-squares centre they read what the
least-squares circle took of the other causes' first harmonics (3/4 of a
straightness, whose sin^3 and cos^3 hold sin and cos), and are 0 only without
them.

Each cause's share (:func:`_contributions`) is its share of the variance of the
radial error less the centre offset: cov(cause, total) / var(total).  The
shares of the causes and of the unexplained residual add up to 100%; a cause
correlated with others against the total has a negative share.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from xytable.analysis.ballbar_hold import preferred, settled_holds
from xytable.analysis.ballbar_reversals import (
    BOTH_DIRECTIONS,
    ENDS,
    NOISE_SE,
    REVERSALS,
    TERMS,
    agrees,
    columns,
    decays,
    near_reversal,
    spike_columns,
    step_fits,
)

EXCLUDE_DEG = 8.0  # half-width the fit of the terms held over the circle leaves out around each reversal
HOLD_DEG = 180.0  # a step's window when the fit's step over the half-circle agrees with its jumps
# The causes ranked by their share of the radial error's variance, each the terms that make it up (the centre
# offset and the mean radius do not change G, which is about the least-squares circle).
CAUSES = {
    "scale mismatch": ("scale",),
    "squareness": ("squareness",),
    "servo mismatch": ("servo",),
    "backlash X+": ("backlash_x_pos",),
    "backlash X-": ("backlash_x_neg",),
    "backlash Y+": ("backlash_y_pos",),
    "backlash Y-": ("backlash_y_neg",),
    "reversal spikes X": ("spikes_x",),
    "reversal spikes Y": ("spikes_y",),
    "lateral play X": ("lateral_x",),
    "lateral play Y": ("lateral_y",),
    "straightness X": ("straightness_x",),
    "straightness Y": ("straightness_y",),
    "cyclic X": ("cyclic_x_sin", "cyclic_x_cos"),
    "cyclic Y": ("cyclic_y_sin", "cyclic_y_cos"),
}


def diagnose(
    passes: dict[str, tuple[np.ndarray, np.ndarray]],
    *,
    radius_m: float,
    feed_m_s: float,
    pitch_m: float,
    centre_m: tuple[float, float],
) -> dict[str, Any]:
    """The diagnostic terms of ``passes`` ({"ccw"|"cw": (theta_deg (n,), dr_m (n,))}, each in time order)
    about ``centre_m``.

    With one direction only, squareness and servo mismatch (both sin 2theta) cannot be told apart: their
    sum is reported as ``squareness_or_servo``.
    """
    th_deg = np.concatenate([p[0] for p in passes.values()])
    dr = np.concatenate([p[1] for p in passes.values()])
    s = np.concatenate([np.full(len(p[0]), 1.0 if k == "ccw" else -1.0) for k, p in passes.items()])
    ways = [1.0 if k == "ccw" else -1.0 for k in passes]
    a = columns(np.radians(th_deg), s, radius_m, feed_m_s, pitch_m)
    names = [t for t in TERMS if len(passes) == 2 or t not in BOTH_DIRECTIONS]
    base = a[:, [TERMS.index(t) for t in names]]
    keep = ~near_reversal(th_deg, EXCLUDE_DEG)
    coef, *_ = np.linalg.lstsq(base[keep], dr[keep], rcond=None)  # each end's lost motion held over the half
    fit = dict(zip(names, coef.tolist(), strict=True))
    steps = step_fits(th_deg, dr, s, a, ways)
    for end, st in steps.items():
        if st is None or agrees(fit[end], st["chain"]):  # the hold agrees with the jump at every window: take it
            steps[end] = {"m": fit[end], "se_m": None if st is None else st["se_m"], "window_deg": HOLD_DEG}
    settled = settled_holds(passes, radius_m=radius_m, feed_m_s=feed_m_s, pitch_m=pitch_m)
    for end, held in settled.items():  # a drive's play holds once friction's lost motion has decayed
        if held is not None and preferred(held, steps[end]):
            steps[end] = {**held, "window_deg": None}
    parts = {t: base[:, i] * coef[i] for i, t in enumerate(names) if t not in ENDS}
    parts |= {end: st["m"] * a[:, TERMS.index(end)] for end, st in steps.items()}
    rest = dr - np.sum(list(parts.values()), axis=0)  # friction's lost motion, and what no term explains
    decay = decays(rest, th_deg, s, ways)
    friction = spike_columns(th_deg, s, decay, ways)
    spike, *_ = np.linalg.lstsq(friction, rest, rcond=None)
    residual = rest - friction @ spike
    out = _terms(fit, steps, radius_m, feed_m_s, pitch_m, both=len(passes) == 2)
    out["residual_rms_m"] = float(np.sqrt(np.mean(residual**2)))
    per = len(ways)
    after = {(i, j): i * per + j for i in range(len(REVERSALS)) for j in range(per)}  # (reversal, way): its column
    before = {key: col + len(after) for key, col in after.items()}  # and its approach's
    for axis in "xy":
        keys = [key for key in after if REVERSALS[key[0]][1] == axis]
        cols = [after[key] for key in keys] + [before[key] for key in keys]
        parts[f"spikes_{axis}"] = friction[:, cols] @ spike[cols]
    offset = parts["offset_x"] + parts["offset_y"]
    out["contributions"], out["unexplained_percent"] = _contributions(parts, residual, dr - offset, one_way=per == 1)
    omega = feed_m_s / (radius_m + float(np.mean(dr)))  # rad/s: the feed is along the radius traced
    out["reversal_spikes"] = [
        {
            "direction": k,
            "axis": axis,
            "angle_deg": angle,
            "height_m": float(spike[after[i, j]]),
            "approach_m": float(spike[before[i, j]]),
            "peak_deg": 2.0 * decay[0 if axis == "x" else 1],
            "decay_deg": decay[0 if axis == "x" else 1],
            "decay_s": math.radians(decay[0 if axis == "x" else 1]) / omega,
        }
        for i, (angle, axis) in enumerate(REVERSALS)
        for j, k in enumerate(passes)
    ]
    for axis in "xy":  # each axis' spikes in one: their mean height and their decay length
        heights = [sp["height_m"] for sp in out["reversal_spikes"] if sp["axis"] == axis]
        out[f"spike_{axis}_height_m"] = float(np.mean(heights))
        out[f"spike_{axis}_decay_deg"] = decay[0 if axis == "x" else 1]
    out["centre_m"] = list(centre_m)
    return out


def _terms(
    fit: dict[str, float], steps: dict[str, Any], radius_m: float, feed_m_s: float, pitch_m: float, *, both: bool
) -> dict:
    sq = fit["squareness"]
    out: dict[str, Any] = {
        "centre_offset_x_m": fit["offset_x"],
        "centre_offset_y_m": fit["offset_y"],
        "mean_radial_deviation_m": fit["radius"],
        "scale_mismatch_um_per_m": fit["scale"] * 1e6,  # X less Y
    }
    for axis in "xy":
        ends = [steps[f"backlash_{axis}_{end}"] for end in ("pos", "neg")]
        for end, st in zip(("pos", "neg"), ends, strict=True):
            out[f"backlash_{axis}_{end}_m"] = st["m"]
            out[f"backlash_{axis}_{end}_noise_m"] = None if st["se_m"] is None else NOISE_SE * st["se_m"]
        out[f"backlash_{axis}_m"] = (ends[0]["m"] + ends[1]["m"]) / 2
        ses = [st["se_m"] for st in ends]
        out[f"backlash_{axis}_noise_m"] = None if None in ses else NOISE_SE * math.hypot(*ses) / 2
    labels = {"backlash_x_pos": "X+", "backlash_x_neg": "X-", "backlash_y_pos": "Y+", "backlash_y_neg": "Y-"}
    out["backlash_window_deg"] = {labels[end]: st["window_deg"] for end, st in steps.items()}
    out["backlash_after_deg"] = {labels[end]: st.get("after_deg") for end, st in steps.items()}
    out |= {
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


def _contributions(
    parts: dict[str, np.ndarray], residual: np.ndarray, total: np.ndarray, *, one_way: bool
) -> tuple[list[dict[str, Any]], float | None]:
    """Each cause's share of the radial error, largest first, and the unexplained residual's share (%).

    ``total`` is the radial error less the centre offset (the circularity the causes make up); a part's share
    is cov(part, total) / var(total), so that the causes' shares and the residual's add up to 100% (the mean
    radius is a constant, of no variance).  ``pv_m`` is the peak-to-valley radial error the cause alone makes.
    """
    centred = total - np.mean(total)
    var = float(centred @ centred)
    share = lambda f: 100.0 * float((f - np.mean(f)) @ centred) / var if var > 0 else None  # noqa: E731
    out = []
    for cause, terms in CAUSES.items():
        fs = [parts[t] for t in terms if t in parts]
        if not fs:
            continue
        if cause == "squareness" and one_way:  # one direction: the sin 2theta term is both
            cause = "squareness or servo mismatch"
        f = np.sum(fs, axis=0)
        out.append({"cause": cause, "pv_m": float(np.max(f) - np.min(f)), "share_percent": share(f)})
    return sorted(out, key=lambda c: -(c["share_percent"] or 0.0)), share(residual)

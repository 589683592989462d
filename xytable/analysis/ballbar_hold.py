"""Each end's lost motion held over the half-circle, with the arcs after the reversals left out.

The jump of the radial error at the reversal
(:func:`~xytable.analysis.ballbar_reversals.step_fits`) cannot see a drive's
play, which does not jump there: with friction on the carriage, the
carriage stands while the nut crosses its play, and the play shows only as
the step that holds once the loop has caught up, ``-(b / 2) sign(v)`` along the axis until its next
reversal.  Friction's lost motion is the other thing that follows a
reversal, and it is a transient: with integral action in the loop it decays.
So the terms held over the circle (:func:`~xytable.analysis.ballbar_reversals.columns`)
are fitted here on the samples outside ``after_deg`` of arc after each
reversal, in the direction of travel, where the transient is; what is before
a reversal (the axis in steady motion) stays in.

What this reads is the backlash only where friction's lost motion has
decayed within ``after_deg``; where it has not, the transient's tail is read
as lost motion too, and nothing in the fit tells the two apart.
:func:`settled_holds` tells where it has, and :func:`preferred` whether the
diagnosis (:func:`~xytable.analysis.ballbar.diagnose`) takes it for the jump;
``docs/compliant/make.py`` measures it against ``after_deg`` on the drive with
play and on the rigid table.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from xytable.analysis.ballbar_reversals import BOTH_DIRECTIONS, ENDS, NOISE_SE, REVERSALS, TERMS, _bartlett, columns
from xytable.core.validate import InputError

AFTER_DEG = (10.0, 15.0, 20.0, 30.0, 45.0, 60.0)  # the arcs left out after each reversal, in turn
SETTLE_RATIO = 3.0  # a step between arcs this much smaller than the one before: friction's tail decays
FLAT_REL = 0.02  # or every later step within its noise, or this fraction of the value: flat already


def after_reversals(th_deg: np.ndarray, s: np.ndarray, after_deg: float) -> np.ndarray:
    """Whether each sample (angle ``th_deg``, direction ``s``) is within ``after_deg`` of arc after a reversal."""
    out = np.zeros(len(th_deg), dtype=bool)
    for angle, _ in REVERSALS:
        out |= (s * (th_deg - angle)) % 360.0 < after_deg
    return out


def held_lost_motion(
    passes: dict[str, tuple[np.ndarray, np.ndarray]],
    *,
    radius_m: float,
    feed_m_s: float,
    pitch_m: float,
    after_deg: float,
) -> dict[str, tuple[float, float]]:
    """Each end's (:data:`~xytable.analysis.ballbar_reversals.ENDS`) held lost motion and its standard error
    (m), from ``passes`` ({"ccw"|"cw": (theta_deg (n,), dr_m (n,))}, each in time order), as
    :func:`~xytable.analysis.ballbar.diagnose` takes them; ``after_deg`` (0 < after_deg < 90) the arc left out
    after each reversal.  The standard error is the fit's own, with Bartlett weights per direction for the
    residual's correlation: it holds no part of a transient's tail."""
    if not (isinstance(after_deg, int | float) and 0.0 < after_deg < 90.0):  # NaN fails the comparison
        raise InputError(f"after_deg must be in (0, 90) degrees, got {after_deg!r}")
    th = np.concatenate([p[0] for p in passes.values()])
    dr = np.concatenate([p[1] for p in passes.values()])
    s = np.concatenate([np.full(len(p[0]), 1.0 if k == "ccw" else -1.0) for k, p in passes.items()])
    names = [t for t in TERMS if len(passes) == 2 or t not in BOTH_DIRECTIONS]
    a = columns(np.radians(th), s, radius_m, feed_m_s, pitch_m)[:, [TERMS.index(t) for t in names]]
    keep = ~after_reversals(th, s, after_deg)
    pinv = np.linalg.pinv(a[keep])
    coef = pinv @ dr[keep]
    residual = dr[keep] - a[keep] @ coef
    out = {}
    for end in ENDS:
        part = pinv[names.index(end)] * residual  # each sample's part of this end's error
        var = sum(_bartlett(part[s[keep] == way]) for way in np.unique(s))
        out[end] = (float(coef[names.index(end)]), math.sqrt(var))
    return out


def settled_holds(
    passes: dict[str, tuple[np.ndarray, np.ndarray]], *, radius_m: float, feed_m_s: float, pitch_m: float
) -> dict[str, dict[str, float] | None]:
    """Each end's held lost motion where friction's has decayed, or None where the data do not show it has.

    The held lost motion is fitted with each arc of :data:`AFTER_DEG` left out; friction's tail makes it fall
    (or rise) as the arc grows.  At the arc ``after_deg`` (20 or 30 degrees: a step before the step to it,
    and two wider arcs to check it) it has settled where the step to it is at most 1 / :data:`SETTLE_RATIO`
    of the step before (friction's tail decays), or where every step from there on is within its own noise
    or :data:`FLAT_REL` of the value (it is flat).  Its ``se_m`` holds, beside the fit's own, in
    :data:`~xytable.analysis.ballbar_reversals.NOISE_SE` units, the tail still to come (if every later step
    shrank as much again; the step, where flat), and how far the wider arcs move it, less two of their own
    standard errors (a drift the fit does not model is noise).  Of the arcs that settle, the one of least
    noise is taken."""
    fits = [held_lost_motion(passes, radius_m=radius_m, feed_m_s=feed_m_s, pitch_m=pitch_m, after_deg=w)
            for w in AFTER_DEG]  # fmt: skip
    return {end: _settled([f[end][0] for f in fits], [f[end][1] for f in fits]) for end in ENDS}


def _settled(h: list[float], se: list[float]) -> dict[str, float] | None:
    """The settled value of one end's held lost motion ``h`` (m, with standard errors ``se``) over
    :data:`AFTER_DEG`, as :func:`settled_holds` takes it, or None."""
    steps = [abs(b - a) for a, b in itertools.pairwise(h)]  # steps[k]: from arc k to arc k + 1
    flat = [s <= max(2.0 * math.hypot(se[k], se[k + 1]), FLAT_REL * abs(h[k + 1])) for k, s in enumerate(steps)]
    best = None
    for i in range(2, len(h) - 2):
        if all(flat[i - 1 :]):
            tail = steps[i - 1]  # flat from here on: no decay left to see
        elif steps[i - 1] <= steps[i - 2] / SETTLE_RATIO:
            tail = steps[i - 1] / (SETTLE_RATIO - 1.0)  # what is left if every later step shrank as much again
        else:
            continue  # friction's tail is still moving it
        drift = max(max(abs(h[j] - h[i]) - 2.0 * se[j], 0.0) for j in range(i + 1, len(h)))
        se_m = math.hypot(se[i], tail / NOISE_SE, drift / NOISE_SE)
        if best is None or se_m < best["se_m"]:
            best = {"m": float(h[i]), "se_m": se_m, "after_deg": AFTER_DEG[i]}
    return best


def preferred(held: dict[str, float], other: dict[str, Any]) -> bool:
    """Whether an end's settled held lost motion is its backlash rather than ``other`` (the jump at the
    reversal, or the step held over the half-circle where the jump agreed): where the two differ by more than
    twice their noise, which noise alone does not make (a jump cannot see a drive's play), or where they agree
    and the held one is the more precise."""
    if other["se_m"] is None:
        return True
    apart = abs(held["m"] - other["m"]) > 2.0 * NOISE_SE * math.hypot(held["se_m"], other["se_m"])
    return apart or held["se_m"] < other["se_m"]

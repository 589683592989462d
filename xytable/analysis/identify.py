"""Friction identified from a log of constant-velocity plateaus: the slip law per axis and direction, with CIs.

At steady sliding the applied force balances friction, so each plateau
gives one point (v, F) of the Stribeck curve.  The plateaus are found by
their level (:mod:`xytable.analysis.plateaus`): staircases, out-and-back
runs and mixtures alike, in one log or several.  On a plateau's interior
the velocity is constant within the quantization, so the inertia's share
``M a`` is near zero by construction; it is taken out with the interior's
mean acceleration and its standard error (:func:`~xytable.analysis.plateaus
.mean_acceleration`), and
M is the one given or, from a log, bounded by the impulses of the ramps
between plateaus (:func:`mass_from_impulses`), never by a velocity
differenced at a ramp's end.  The slip law of Eqs. 4-6 is then fitted per
direction by ``scipy.optimize.curve_fit``, each point weighted by its
standard error, whose covariance gives 95% intervals:

    F(v) = Fs - dF (1 - exp(-|v| / x_cr)) + B |v|      (magnitudes, each direction its own)

The covariance is the larger of the points' own errors' and the residual's
(``chi2 / dof`` above one): a law that does not fit the points widens its
intervals.  scipy's least squares is used rather than ``mujoco.sysid``: the
points are already steady-state, so the fit is a four-parameter curve, not
a simulation.  A fit whose intervals exceed half of Fs, dF or x_cr is
refused, naming them.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, TypedDict

import numpy as np

from xytable.analysis import plateaus as plateau_finder
from xytable.core.files import NOMINAL_MAX_BYTES, read_text
from xytable.core.validate import InputError
from xytable.physics.params import FrictionParams

MIN_POINTS = 5  # per direction: the four parameters and one more
NAMES = ("static_n", "drop_n", "stribeck_m_s", "viscous_n_s_per_m")
FRICTION_MARGIN = 0.1  # of the larger plateau force: friction along a ramp between two plateaus' forces, widened
BREAKAWAY = 1.25  # from rest, friction is at most this times the direction's largest plateau force
# A plateau's mean force is not known better than this fraction of it: a stick band at the slowest speeds, or
# a loop hunting about it, biases the mean by as much, which no signal noise shows.
FORCE_FLOOR = 0.001


def slip(v: np.ndarray, fs: float, df: float, xcr: float, b: float) -> np.ndarray:
    """The slip law's magnitude at speeds |v|."""
    v = np.abs(v)
    return fs - df * (1.0 - np.exp(-v / xcr)) + b * v


Piece = tuple[np.ndarray, np.ndarray, np.ndarray]  # t (n,) s, x (n,) m, force (n,) N: one gap-free stretch of a log


def find_plateaus(pieces: list[Piece]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Every piece's plateaus (each with its ``piece`` index) and the runs that never settled."""
    points: list[dict[str, Any]] = []
    unsettled: list[dict[str, Any]] = []
    for k, (t, x, f) in enumerate(pieces):
        pts, uns = plateau_finder.find(t, x, f)
        offset = len(points)
        for p in pts:
            p["piece"] = k
            if isinstance(p["after"], int):
                p["after"] += offset
            elif isinstance(p["after"], tuple):
                p["after"] = ["reversal", p["after"][1] + offset]
        points += pts
        unsettled += [{**u, "piece": k} for u in uns]
    return points, unsettled


def _impulse_bounds(p: dict[str, Any], points: list[dict[str, Any]], piece: Piece) -> tuple[float, float] | None:
    """The masses the momentum between ``p`` and what it came from allows: M dv = the force's impulse less
    friction's, with friction between the two plateaus' forces (or, from rest, between none and breakaway)."""
    t, x, f = piece
    sign = float(np.sign(p["v_m_s"]))
    if isinstance(p["after"], int):
        q = points[p["after"]]
        i0, v0, dv0 = q["rows"][1], q["v_m_s"], q["v_band_m_s"]
        if not _monotone(t, x, i0, p["rows"][0], min(abs(v0), abs(p["v_m_s"]))):
            return None
        margin = FRICTION_MARGIN * max(abs(q["force_n"]), abs(p["force_n"]))
        lo, hi = min(q["force_n"], p["force_n"]) - margin, max(q["force_n"], p["force_n"]) + margin
    elif p["after"] == "stop":
        i0, v0, dv0 = p["stop_row"], 0.0, 0.0
        top = BREAKAWAY * max(abs(o["force_n"]) for o in points if np.sign(o["v_m_s"]) == sign)
        lo, hi = min(0.0, sign * top), max(0.0, sign * top)
    elif isinstance(p["after"], list | tuple):  # through a reversal: friction anywhere within breakaway either way
        q = points[p["after"][1]]
        i0, v0, dv0 = q["rows"][1], q["v_m_s"], q["v_band_m_s"]
        top = BREAKAWAY * max(abs(o["force_n"]) for o in points)
        lo, hi = -top, top
    else:
        return None
    i1 = p["rows"][0]
    if i1 - i0 < 2:
        return None
    impulse, span = float(np.trapezoid(f[i0 : i1 + 1], t[i0 : i1 + 1])), float(t[i1] - t[i0])
    dv, slack = p["v_m_s"] - v0, dv0 + p["v_band_m_s"]
    if abs(dv) <= slack:
        return None
    corners = [(impulse - fr * span) / d for fr in (lo, hi) for d in (dv - slack, dv + slack)]
    return min(corners), max(corners)


def _monotone(t: np.ndarray, x: np.ndarray, i0: int, i1: int, v_slow: float) -> bool:
    """Whether the axis kept moving at least at about ``v_slow`` from ``i0`` to ``i1``: over every window of two
    position codes' travel at that speed (at least 10 samples) it went further than half of it, less a code.
    A stop between two plateaus (a dwell the velocity's long windows did not see) fails it, and friction at rest
    is no longer between the plateaus' forces."""
    q = plateau_finder.resolution_m(x[i0 : i1 + 1])
    dt = float(np.median(np.diff(t[i0 : i1 + 1]))) if i1 > i0 else 0.0
    k = max(10, math.ceil(2 * q / (v_slow * dt))) if dt > 0 and v_slow > 0 else 0
    if k == 0 or i1 - i0 <= k:
        return k > 0
    travel = np.abs(x[i0 + k : i1 + 1] - x[i0 : i1 + 1 - k])
    return bool(np.all(travel > 0.5 * v_slow * k * dt - q))


def mass_from_impulses(points: list[dict[str, Any]], pieces: list[Piece]) -> tuple[float, float] | None:
    """(low, high) of the mass every ramp into a plateau allows: the intersection of each ramp's bounds, each
    of which holds whatever the quantization; None where no ramp bounds it."""
    bounds = [b for p in points if (b := _impulse_bounds(p, points, pieces[p["piece"]])) is not None]
    if not bounds:
        return None
    lo, hi = max(b[0] for b in bounds), min(b[1] for b in bounds)
    if lo > hi:  # bounds that do not meet: a ramp the assumptions do not describe; the hull still holds
        lo, hi = min(b[0] for b in bounds), max(b[1] for b in bounds)
    return max(lo, 0.0), hi


def correct_inertia(points: list[dict[str, Any]], mass: tuple[float, float]) -> None:
    """Each point's friction (its force less M a) and standard error, for M within ``mass`` (low, high)."""
    m_mid, m_half = (mass[0] + mass[1]) / 2, (mass[1] - mass[0]) / 2
    for p in points:
        p["friction_n"] = p["force_n"] - m_mid * p["a_m_s2"]
        inertia = m_half * abs(p["a_m_s2"]) + mass[1] * p["a_se_m_s2"]
        p["friction_se_n"] = math.hypot(p["force_se_n"], inertia)


def _speeds(points: list[dict[str, Any]]) -> str:
    """ "at 2, 4.5 mm/s", or "at no speed"."""
    speeds = ", ".join(f"{abs(p['v_m_s']) * 1e3:.3g}" for p in sorted(points, key=lambda p: abs(p["v_m_s"])))
    return f"at {speeds} mm/s" if speeds else "at no speed"


def fit_direction(points: list[dict[str, Any]], sign: float, *, strict: bool = True) -> dict[str, Any]:
    """The slip law fitted to one direction's steady points (their ``friction_n``), with 95% intervals.

    ``strict=False`` (a start for the loop fit, not a result) takes every point where too few are steady and
    lets a loose fit through.
    """
    from scipy.optimize import curve_fit  # imported here: only identification needs it

    side = "+" if sign > 0 else "-"
    mine = [p for p in points if np.sign(p["v_m_s"]) == sign]
    pts = [p for p in mine if p["steady"]]
    if not strict and len(pts) < MIN_POINTS:
        pts = mine
    if len(pts) < MIN_POINTS:
        unsteady = [p for p in mine if not p["steady"]]
        raise InputError(
            f"{len(pts)} steady plateaus in the {side} direction, {_speeds(pts)}"
            + (f" ({len(unsteady)} more not sliding steadily, {_speeds(unsteady)})" if unsteady else "")
            + f"; the fit needs {MIN_POINTS}, from below the Stribeck velocity to several times it: "
            "log more constant-velocity plateaus (a staircase from about 1 mm/s to 0.3 m/s)"
        )
    v = np.array([abs(p["v_m_s"]) for p in pts])
    f = np.array([sign * p["friction_n"] for p in pts])
    if np.median(f) <= 0:  # friction opposes motion, so the force that holds a plateau pushes along it
        raise InputError(
            f"the {side} direction's plateaus have a median force of {sign * np.median(f):.3g} N, "
            "against their motion: the force column's sign is the opposite of the position's (negate "
            "one of them), or the two columns are not of one axis"
        )
    se = np.array([math.hypot(p["friction_se_n"], FORCE_FLOOR * abs(p["friction_n"])) + 1e-12 for p in pts])
    p0 = [float(f[np.argmin(v)]), max(float(f.max() - f.min()), 1e-3), float(np.median(v)), 0.0]
    try:
        popt, pcov = curve_fit(
            slip,
            v,
            f,
            p0=p0,
            sigma=se,
            absolute_sigma=True,
            bounds=([0, 0, 1e-5, 0], [np.inf, np.inf, 10.0, np.inf]),
            maxfev=20000,
        )
    except (ValueError, RuntimeError) as exc:  # scipy's: a start outside the bounds, no convergence
        raise InputError(
            f"the {side} direction's plateaus cannot be fitted ({exc}): the "
            "forces or speeds of the log do not fit a slip law"
        ) from None
    resid = slip(v, *popt) - f
    chi2_dof = float(np.sum((resid / se) ** 2)) / max(len(v) - len(popt), 1)
    err = 1.96 * np.sqrt(np.maximum(np.diag(pcov) * max(chi2_dof, 1.0), 0.0))
    loose = [f"{n} {x:.3g} +- {e:.2g}" for n, x, e in zip(NAMES[:3], popt, err, strict=False) if not e <= 0.5 * x]
    if loose and strict:  # never a plausible-looking law the data do not determine
        raise InputError(
            f"the {side} direction's plateaus do not determine the slip law ({'; '.join(loose)}, 95%) "
            f"from {len(pts)} plateaus {_speeds(pts)}: the axis did not slide steadily, or "
            "the plateaus do not span the Stribeck velocity"
        )
    return {
        **{n: float(x) for n, x in zip(NAMES, popt, strict=True)},
        "ci95": {n: float(e) for n, e in zip(NAMES, err, strict=True)},
        "residual_rms_n": float(np.sqrt(np.mean(resid**2))),
        "plateaus": len(pts),
        "speed_range_m_s": [float(v.min()), float(v.max())],
    }


def identify_pieces(pieces: list[Piece], mass_kg: float | None = None) -> dict[str, Any]:
    """Both directions of one axis from the pieces of its log(s): the fits, the mass, and every point.

    What ``xytable identify`` runs per axis: :func:`identify_axis` of a log in several gap-free pieces, whose
    plateaus are pooled (a plateau's ramp is read within its own piece).

    Parameters
    ----------
    pieces : list of tuple of numpy.ndarray
        Each piece ``(t, x, force)``: time (s), measured position (m) and applied force (N), each of shape (n,).
    mass_kg : float, optional
        The moving mass (kg); default bounded from the impulses of the ramps into the plateaus.

    Returns
    -------
    dict
        As :func:`identify_axis` returns; each point's ``piece`` is the index of the piece it is in.

    Raises
    ------
    InputError
        As :func:`identify_axis`: too few steady plateaus in a direction, a fit the points do not determine, or
        no ramp to bound the mass by.

    Examples
    --------
    A log of one ramp has no plateau to fit:

    >>> import numpy as np
    >>> from xytable.analysis.identify import identify_pieces
    >>> t = np.arange(4000) * 250e-6                               # s
    >>> ramp = (t, 0.05 * t**2, np.full(4000, 2.0))                # m, N
    >>> identify_pieces([ramp], mass_kg=20.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    xytable.core.validate.InputError: 0 steady plateaus in the + direction, at no speed; the fit needs 5, ...
    """
    points, unsettled = find_plateaus(pieces)
    if mass_kg is not None:
        mass, how = (mass_kg, mass_kg), "given"
    else:
        bounds = mass_from_impulses(points, pieces)
        if bounds is None:
            raise InputError(
                "the log has no ramp into a plateau (from rest, or from another plateau) to bound the "
                "moving mass by: give --mass-kg"
            )
        mass, how = bounds, "impulses of the ramps into the plateaus"
    correct_inertia(points, mass)
    out = {d: fit_direction(points, s) for d, s in (("positive", 1.0), ("negative", -1.0))}
    m = {"mass_kg": (mass[0] + mass[1]) / 2, "range_kg": list(mass), "from": how}
    for d in ("positive", "negative"):
        out[d]["mass_kg"] = m["mass_kg"]
    return {**out, "mass": m, "points": points, "unsettled": unsettled, "notes": plausibility(points, mass)}


class Plausible(TypedDict):
    """The ranges of a machine tool's axis: beyond them, a unit is likely wrong."""

    mass_kg: tuple[float, float]
    speed_m_s: float
    force_n: float


PLAUSIBLE: Plausible = {"mass_kg": (0.05, 5000.0), "speed_m_s": 20.0, "force_n": 2e4}  # beyond: a unit is likely wrong


def plausibility(points: list[dict[str, Any]], mass: tuple[float, float]) -> list[str]:
    """What in the fit no machine tool's axis would show: a sign that a column's unit is wrong."""
    notes = []
    lo, hi = PLAUSIBLE["mass_kg"]
    if mass[0] > hi or mass[1] < lo:
        notes.append(
            f"a moving mass of {mass[0]:.3g} to {mass[1]:.3g} kg: are the position's and the force's units "
            "right (--units)?"
        )
    fastest = max((abs(p["v_m_s"]) for p in points), default=0.0)
    if fastest > PLAUSIBLE["speed_m_s"]:
        notes.append(f"a plateau at {fastest:.3g} m/s: is the position's unit right (--units x=...)?")
    largest = max((abs(p["force_n"]) for p in points), default=0.0)
    if largest > PLAUSIBLE["force_n"]:
        notes.append(f"a plateau force of {largest:.3g} N: is the force's unit right (--units force=...)?")
    return notes


def identify_axis(t: np.ndarray, x: np.ndarray, force: np.ndarray, mass_kg: float | None = None) -> dict[str, Any]:
    """The slip law of both directions of one axis, fitted to one log's constant-velocity plateaus, with 95% CIs.

    The plateaus are found by their level, each gives one steady point (v, F) less the inertia's share, and the
    law of Eqs. 4-6 is fitted per direction by ``scipy.optimize.curve_fit`` (see the module docstring).  The
    arrays are not checked here: :func:`check_log` refuses a log the fit cannot use.  A log in several pieces
    (gaps, or several files) is :func:`identify_pieces`'.

    Parameters
    ----------
    t : numpy.ndarray
        Time (s), shape (n,), increasing.
    x : numpy.ndarray
        The axis' measured position (m), shape (n,).
    force : numpy.ndarray
        The force applied to the axis (N), shape (n,), of the position's sign.
    mass_kg : float, optional
        The moving mass (kg); default bounded from the impulses of the ramps into the plateaus.

    Returns
    -------
    dict
        ``positive`` and ``negative``: the fit (``static_n``, ``drop_n`` in N, ``stribeck_m_s`` in m/s,
        ``viscous_n_s_per_m`` in N s/m), their ``ci95`` half-widths, ``residual_rms_n`` (N), the number of
        ``plateaus``, ``speed_range_m_s`` and ``mass_kg``; ``mass`` (``mass_kg``, ``range_kg``, ``from``);
        every plateau under ``points``; the runs that never settled under ``unsettled``; and ``notes`` on
        implausible figures (a unit likely wrong).  :func:`karnopp_params` turns it into FrictionParams fields.

    Raises
    ------
    InputError
        Fewer than 5 steady plateaus in a direction, forces against the motion (a sign convention), a fit that
        fails or whose intervals exceed half of Fs, dF or x_cr, or with no ``mass_kg`` no ramp to bound it by.

    Examples
    --------
    A noiseless staircase of plateaus from 1 mm/s to 0.2 m/s each way, on a 20 kg axis whose friction is
    Fs = 3 N, dF = 1.5 N, x_cr = 20 mm/s, B = 2 N s/m:

    >>> import numpy as np
    >>> from xytable.analysis.identify import identify_axis, karnopp_params
    >>> dt, mass = 250e-6, 20.0                                       # s, kg
    >>> speeds = [0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2]    # m/s
    >>> pieces, before = [np.zeros(2000)], 0.0
    >>> for v_m_s in [*speeds, 0.0, *(-s for s in speeds), 0.0]:    # a ramp, then 0.4 s at the speed
    ...     pieces += [np.linspace(before, v_m_s, 200), np.full(1600, v_m_s)]
    ...     before = v_m_s
    >>> v = np.concatenate(pieces)                                     # m/s
    >>> t, x = np.arange(len(v)) * dt, np.cumsum(v) * dt              # s, m
    >>> slip = np.sign(v) * (3.0 - 1.5 * (1 - np.exp(-abs(v) / 0.02)) + 2.0 * abs(v))  # N
    >>> fit = identify_axis(t, x, mass * np.gradient(v, dt) + slip, mass_kg=mass)
    >>> fit["positive"]["plateaus"], round(fit["positive"]["static_n"], 2), round(fit["negative"]["stribeck_m_s"], 3)
    (8, 3.0, 0.02)
    """
    return identify_pieces([(t, x, force)], mass_kg)


def karnopp_params(axis: dict[str, Any]) -> dict[str, float]:
    """The fit as :class:`~xytable.physics.params.FrictionParams` fields (the stick band left at its default).

    Each direction's drop is limited to its static level, so the slip law's force never changes sign.

    Parameters
    ----------
    axis : dict
        An axis' fit as :func:`identify_axis` returns it: ``positive`` and ``negative``, each with
        ``static_n``, ``drop_n`` (N), ``stribeck_m_s`` (m/s) and ``viscous_n_s_per_m`` (N s/m).

    Returns
    -------
    dict
        ``static_pos_n``, ``static_neg_n``, ``drop_pos_n``, ``drop_neg_n`` (N), ``stribeck_pos_m_s``,
        ``stribeck_neg_m_s`` (m/s), ``viscous_pos_n_s_per_m`` and ``viscous_neg_n_s_per_m`` (N s/m).

    Raises
    ------
    KeyError
        A direction or a figure missing from ``axis``.

    Examples
    --------
    >>> from xytable import FrictionParams
    >>> from xytable.analysis.identify import karnopp_params
    >>> fit = {"positive": {"static_n": 3.8, "drop_n": 2.1, "stribeck_m_s": 0.2, "viscous_n_s_per_m": 0.4},
    ...        "negative": {"static_n": 3.2, "drop_n": 3.5, "stribeck_m_s": 0.1, "viscous_n_s_per_m": 0.7}}
    >>> p = FrictionParams(**karnopp_params(fit))
    >>> p.static_neg_n, p.drop_neg_n, p.alpha_m_s           # N, N (limited to Fs), m/s (the default band)
    (3.2, 3.2, 0.001)
    """
    pos, neg = axis["positive"], axis["negative"]
    return {
        "static_pos_n": pos["static_n"],
        "static_neg_n": neg["static_n"],
        "drop_pos_n": min(pos["drop_n"], pos["static_n"]),
        "drop_neg_n": min(neg["drop_n"], neg["static_n"]),
        "stribeck_pos_m_s": pos["stribeck_m_s"],
        "stribeck_neg_m_s": neg["stribeck_m_s"],
        "viscous_pos_n_s_per_m": pos["viscous_n_s_per_m"],
        "viscous_neg_n_s_per_m": neg["viscous_n_s_per_m"],
    }


def check_log(t: np.ndarray, columns: dict[str, np.ndarray], source: str) -> None:
    """Refuse a log the fit cannot use, naming what is wrong."""
    if len(t) < 100 or not np.all(np.diff(t) > 0):
        raise InputError(f"{source}: time must increase over at least 100 samples")
    for name, col in columns.items():
        if not np.all(np.isfinite(col)):
            raise InputError(
                f"{source}: column {name!r} has a non-finite value at sample {int(np.argmin(np.isfinite(col)))}"
            )
    if math.isclose(float(np.ptp(next(iter(columns.values())))), 0.0):
        raise InputError(f"{source}: the position never changes")


def load_identified(path: str, axis: str) -> dict[str, float]:
    """The Karnopp parameters of ``axis`` ("x" or "y") from an ``identified.json`` (of a LuGre fit: its steady
    curve's); refused naming the file.

    Parameters
    ----------
    path : str
        An ``identified.json`` written by ``xytable identify`` (law ``karnopp`` or ``lugre``); its size is
        bounded.
    axis : {"x", "y"}
        The axis whose parameters to read.

    Returns
    -------
    dict
        The axis' ``karnopp`` table: FrictionParams fields (levels in N, speeds in m/s, viscous in N s/m),
        ``FrictionParams(**...)`` ready.

    Raises
    ------
    InputError
        A file that cannot be read, is too large, is not JSON or not an identified.json, lacks the axis or its
        karnopp parameters, or names a parameter FrictionParams has not.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> from xytable import FrictionParams
    >>> from xytable.analysis.identify import load_identified
    >>> doc = {"law": "karnopp", "axes": {"x": {"karnopp": {"static_pos_n": 3.1, "static_neg_n": 2.9}}}}
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     file = pathlib.Path(tmp, "identified.json")
    ...     _ = file.write_text(json.dumps(doc))
    ...     fields = load_identified(str(file), "x")
    ...     load_identified(str(file), "y")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    xytable.core.validate.InputError: .../identified.json: holds axes x, not 'y'
    >>> FrictionParams(**fields).static_pos_n                  # N
    3.1
    """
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

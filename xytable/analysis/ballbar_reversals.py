"""The ballbar diagnosis near the reversals (:mod:`xytable.analysis.ballbar`): each end's backlash as the jump of
the radial error at the reversal, with its noise from placebo fits where nothing reverses, and friction's
reversal spikes, whose decay lengths are searched per axis.  The method is in the diagnosis' docstring."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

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
ENDS = {"backlash_x_pos": 0.0, "backlash_y_pos": 90.0, "backlash_x_neg": 180.0, "backlash_y_neg": 270.0}
STEP_MIN_DEG = 1.0  # the narrowest half-window of a step's fit (or STEP_MIN_SAMPLES samples, if wider)
STEP_MIN_SAMPLES = 12
STEP_MAX_DEG = 16.0  # the widest: a cubic on each side still follows the smooth terms over it
STEP_GAP_DEG = 0.05  # left out about the reversal (or 2.5 samples): where the axis turns is off it by errors / R
STEP_AGREE = 2.0  # a wider window is taken while its jump is within this many standard errors of each narrower one
PLACEBO_DEG = tuple(float(d) for d in range(5, 90, 5))  # where, off each reversal, the placebo fits are
Piece = tuple[np.ndarray, np.ndarray, np.ndarray]  # one direction near a reversal: phi_deg, dr, the step's column
DECAY_DEG = (0.25, 15.0)  # the spikes' decay lengths searched, per axis: their peaks 0.5 to 30 degrees on
FIT_ROWS = 4000  # samples per pass the decay search uses (every k-th); the final fit uses all
BOTH_DIRECTIONS = ("servo", "lateral_x", "lateral_y")  # terms one direction cannot tell from others
NOISE_SE = 3.0  # a backlash's noise, in standard errors: within it, the data show no backlash


def columns(th: np.ndarray, s: np.ndarray, radius_m: float, feed_m_s: float, pitch_m: float) -> np.ndarray:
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


def near_reversal(theta_deg: np.ndarray, half_deg: float) -> np.ndarray:
    d = np.abs((theta_deg[:, None] - np.array([a for a, _ in REVERSALS]) + 180.0) % 360.0 - 180.0)
    return np.any(d < half_deg, axis=1)


def spike_columns(th_deg: np.ndarray, s: np.ndarray, decay_deg: tuple[float, float], ways: list[float]) -> np.ndarray:
    """The friction terms at angles ``th_deg`` in directions ``s``: per reversal (:data:`REVERSALS`) and
    direction in ``ways``, the spike after it and then, in the same order, the approach before it, each
    ``(phi / 2L)^2 exp(2 - phi / L)`` with phi the arc from the reversal (in degrees, since it for the spike, to it
    for the approach) and L the axis' decay length: 0 with its slope at the reversal, 1 at phi = 2L."""
    cols = []
    for sense in (1.0, -1.0):  # after the reversal, then before it
        for angle, axis in REVERSALS:
            u = ((sense * s * (th_deg - angle)) % 360.0) / decay_deg[0 if axis == "x" else 1]
            shape = (u / 2.0) ** 2 * np.exp(2.0 - u)
            cols += [np.where(s == way, shape, 0.0) for way in ways]
    return np.column_stack(cols)


def _bartlett(u: np.ndarray) -> float:
    """The variance of ``sum(u)`` for correlated ``u`` (in order): Bartlett weights over half its length."""
    n = len(u)
    lags = max(1, n // 2)
    spectrum = np.fft.rfft(u, 2 * n)
    acf = np.fft.irfft(spectrum * np.conj(spectrum))[:lags]
    weights = 1.0 - np.arange(lags) / lags
    return max(float(acf[0] + 2.0 * np.sum(weights[1:] * acf[1:])), 0.0)


def _step_fit(pieces: list[Piece], half_deg: float, gap_deg: float) -> tuple[float, float] | None:
    """The jump (m) and its standard error over +-``half_deg`` of the reversal: the step's column beside, per
    direction, a cubic on each side sharing value and slope at the reversal.  ``pieces`` holds, per direction,
    (phi_deg: the signed arc from the reversal, + after it; dr; the step's column)."""
    used = []
    for phi, dr, col in pieces:
        m = (np.abs(phi) <= half_deg) & (np.abs(phi) >= gap_deg)
        after = phi[m] > 0
        if np.count_nonzero(after) >= 4 and np.count_nonzero(~after) >= 4:
            order = np.argsort(phi[m], kind="stable")  # in angle, for the correlation of the residual
            used.append((phi[m][order] / half_deg, dr[m][order], col[m][order]))
    if not used:
        return None
    blocks = []
    for i, (x, _, col) in enumerate(used):
        after = x > 0
        block = np.zeros((len(x), 6 * len(used) + 1))
        block[:, 6 * i : 6 * i + 6] = np.column_stack(
            [
                np.ones_like(x),
                x,
                np.where(after, x**2, 0.0),
                np.where(after, 0.0, x**2),
                np.where(after, x**3, 0.0),
                np.where(after, 0.0, x**3),
            ]
        )
        block[:, -1] = col
        blocks.append(block)
    a, y = np.vstack(blocks), np.concatenate([dr for _, dr, _ in used])
    pinv = np.linalg.pinv(a)
    coef = pinv @ y
    u = pinv[-1] * (y - a @ coef)  # each sample's part of the jump's error
    bounds = np.cumsum([0] + [len(x) for x, _, _ in used])
    var = sum(_bartlett(u[lo:hi]) for lo, hi in itertools.pairwise(bounds))
    return float(coef[-1]), math.sqrt(var)


def _placebo(th_deg: np.ndarray, dr: np.ndarray, s: np.ndarray, ways: list[float], half: float, gap: float) -> float:
    """The spread of the jumps the same fit reads where no axis reverses (:data:`PLACEBO_DEG` off the reversals,
    clear of each reversal's window): the trace's own noise at that window, quantization and limit cycles
    included.  The spread is 1.4826 times the median absolute jump (the standard deviation, for normal noise),
    so that the few placebos that fall on a spike's peak do not make it."""
    jumps = []
    for quadrant in range(4):
        for offset in PLACEBO_DEG:
            if min(offset, 90.0 - offset) < half + gap:
                continue
            angle = 90.0 * quadrant + offset
            pieces = []
            for way in ways:
                phi = (way * (th_deg[s == way] - angle) + 180.0) % 360.0 - 180.0
                pieces.append((phi, dr[s == way], np.where(phi > 0, 0.5, -0.5)))
            fit = _step_fit(pieces, half, gap)
            if fit is not None:
                jumps.append(fit[0])
    return 1.4826 * float(np.median(np.abs(jumps))) if jumps else 0.0


def step_fits(th_deg: np.ndarray, dr: np.ndarray, s: np.ndarray, a: np.ndarray, ways: list[float]) -> dict[str, Any]:
    """Each end's jump (:data:`ENDS`) from both directions' samples near its reversal, by Lepski's rule
    (:data:`STEP_AGREE`): ``m`` (the jump), ``se_m`` (its standard error: the fit's own, with the placebo's
    spread in quadrature), ``window_deg`` (the half-width) and ``chain``, each window's (jump, standard error)
    up to the one taken; None for an end where no window holds enough samples on both sides."""
    spacing = math.degrees(
        max(
            float(np.median(np.abs(np.diff(np.unwrap(np.radians(th_deg[s == way]))))))
            for way in ways
            if np.sum(s == way) > 1
        )
    )
    first = max(STEP_MIN_DEG, STEP_MIN_SAMPLES * spacing)
    gap = max(STEP_GAP_DEG, 2.5 * spacing)
    halves = [first * 2.0**k for k in range(8) if first * 2.0**k <= max(STEP_MAX_DEG, first) * (1 + 1e-9)]
    placebo: dict[float, float] = {}
    out: dict[str, Any] = {}
    for end, angle in ENDS.items():
        col = a[:, TERMS.index(end)]
        pieces = [
            ((way * (th_deg[s == way] - angle) + 180.0) % 360.0 - 180.0, dr[s == way], col[s == way]) for way in ways
        ]
        chain: list[tuple[float, float, float]] = []
        for half in halves:
            fit = _step_fit(pieces, half, gap)
            if fit is None:
                continue
            if half not in placebo:
                placebo[half] = _placebo(th_deg, dr, s, ways, half, gap)
            jump, se = fit[0], math.hypot(fit[1], placebo[half])
            if chain and not agrees(jump, chain):
                break
            chain.append((half, jump, se))
        out[end] = (
            {"m": chain[-1][1], "se_m": chain[-1][2], "window_deg": chain[-1][0], "chain": chain} if chain else None
        )
    return out


def agrees(value: float, chain: list[tuple[float, float, float]]) -> bool:
    """Whether ``value`` is within :data:`STEP_AGREE` standard errors of every (half, jump, se) in ``chain``."""
    return all(abs(value - jump) <= STEP_AGREE * max(se, 1e-10) for _, jump, se in chain)


def decays(rest: np.ndarray, th_deg: np.ndarray, s: np.ndarray, ways: list[float]) -> tuple[float, float]:
    """The friction terms' decay lengths (deg, X and Y) that leave the least residual of ``rest``: a grid over
    :data:`DECAY_DEG`, one axis at a time, then a golden-section search about each axis' best, on every k-th
    sample."""
    rows = slice(None, None, max(1, len(rest) // (FIT_ROWS * len(ways))))
    y, th, ss = rest[rows], th_deg[rows], s[rows]

    def cost(decay: list[float], i: int, value: float) -> float:
        a = spike_columns(th, ss, (value, decay[1]) if i == 0 else (decay[0], value), ways)
        coef, *_ = np.linalg.lstsq(a, y, rcond=None)
        return float(np.sum((y - a @ coef) ** 2))

    grid = np.geomspace(*DECAY_DEG, 25)
    ratio = float(grid[1] / grid[0])
    decay = [float(grid[12]), float(grid[12])]
    for _ in range(2):
        for i in (0, 1):
            decay[i] = float(grid[int(np.argmin([cost(decay, i, float(g)) for g in grid]))])
    golden = (math.sqrt(5) - 1) / 2
    for i in (0, 1):  # on the log of the length, within a grid step either side
        lo = math.log(max(decay[i] / ratio, DECAY_DEG[0]))
        hi = math.log(min(decay[i] * ratio, DECAY_DEG[1]))
        c, d = hi - golden * (hi - lo), lo + golden * (hi - lo)
        fc, fd = cost(decay, i, math.exp(c)), cost(decay, i, math.exp(d))
        for _ in range(12):
            if fc < fd:
                hi, d, fd = d, c, fc
                c = hi - golden * (hi - lo)
                fc = cost(decay, i, math.exp(c))
            else:
                lo, c, fc = c, d, fd
                d = lo + golden * (hi - lo)
                fd = cost(decay, i, math.exp(d))
        decay[i] = math.exp((lo + hi) / 2)
    return decay[0], decay[1]

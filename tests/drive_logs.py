"""Logs that xytable did not make: a short, independent simulation of a velocity-mode drive on an axis with
asymmetric Stribeck friction, written from the equations alone (no xytable import).

The drive's PI velocity loop follows a staircase of constant velocities (and, where asked, out-and-back
plateaus) on a mass with a smoothed Karnopp-free slip law: F = sgn(v) (Fs - dF (1 - exp(-|v|/x_cr)) + B|v|),
the sign smoothed over 0.1 mm/s.  Semi-implicit Euler at the drive's own sample.
"""

from __future__ import annotations

import numpy as np

MASS_KG = 15.0
TRUTH = {  # per direction: Fs, dF, x_cr (m/s), B (N s/m); nothing like Table 1's
    "positive": (3.4, 1.1, 0.03, 6.0),
    "negative": (2.9, 0.8, 0.05, 4.5),
}
LEVELS_M_S = np.geomspace(0.002, 0.4, 14)


def friction_n(v: float) -> float:
    fs, df, xcr, b = TRUTH["positive" if v >= 0 else "negative"]
    s = abs(v)
    return float(np.tanh(v / 1e-4) * (fs - df * (1 - np.exp(-s / xcr)) + b * s))


def profile(levels: np.ndarray, sign: float, hold_s, dwell_s: float = 0.5) -> list[tuple[float, float]]:
    """(velocity, duration) pieces: up the staircase in one direction without stopping, then a dwell."""
    return [(sign * v, hold_s(v)) for v in levels] + [(0.0, dwell_s)]


def out_and_back(levels: np.ndarray, hold_s, dwell_s: float = 0.4) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for v in levels:
        out += [(v, hold_s(v)), (0.0, dwell_s), (-v, hold_s(v)), (0.0, dwell_s)]
    return out


def simulate(
    pieces: list[tuple[float, float]], *, sample_s: float = 250e-6, accel_m_s2: float = 2.0, code_m: float | None = None
):
    """t, x, v, force of the drive following ``pieces``, its reference slew-limited to ``accel_m_s2``; with
    ``code_m`` the drive reads its velocity as the quantized position's difference over 2 ms, and hunts."""
    lag = max(1, round(2e-3 / sample_s))
    codes = [0.0] * lag
    n = round(sum(d for _, d in pieces) / sample_s)
    target = np.concatenate([np.full(round(d / sample_s), v) for v, d in pieces])[:n]
    kp, ki = MASS_KG * 150.0, MASS_KG * 150.0 * 40.0  # 150 rad/s velocity loop, integrator at 40 rad/s
    t = np.arange(len(target)) * sample_s
    x, v, force = np.zeros(len(t)), np.zeros(len(t)), np.zeros(len(t))
    pos = vel = ref = integ = 0.0
    for i, goal in enumerate(target):
        ref += float(np.clip(goal - ref, -accel_m_s2 * sample_s, accel_m_s2 * sample_s))
        if code_m is None:
            seen = vel
        else:
            codes.append(round(pos / code_m) * code_m)
            seen = (codes[-1] - codes[-1 - lag]) / (lag * sample_s)
            del codes[0]
        err = ref - seen
        integ += ki * err * sample_s
        f = kp * err + integ
        vel += (f - friction_n(vel)) / MASS_KG * sample_s
        pos += vel * sample_s
        x[i], v[i], force[i] = pos, vel, f
    return t, x, v, force


def staircase(
    *,
    sample_s: float = 250e-6,
    mixed: bool = False,
    code_m: float | None = None,
    levels: np.ndarray = LEVELS_M_S,
    hold_s: float = 1.5,
    travel_m: float = 0.01,
):
    """Up the staircase in +, (with ``mixed``, out-and-back plateaus at four speeds), then up it in -; each
    level held ``hold_s`` plus long enough to travel ``travel_m``."""
    hold = lambda v: hold_s + travel_m / v  # noqa: E731
    pieces = [(0.0, 0.3), *profile(levels, 1.0, hold)]
    if mixed:
        pieces += out_and_back(np.array([0.004, 0.02, 0.08, 0.3]), hold)
    pieces += profile(levels, -1.0, hold)
    return simulate(pieces, sample_s=sample_s, code_m=code_m)


EXPORT_LEVELS_M_S = np.geomspace(0.004, 0.3, 8)  # the example exports': short, so that the files are small


def export_run():
    """The drive run the example exports in tests/data hold: simulated at 250 us, traced every 1 ms."""
    t, x, v, f = staircase(levels=EXPORT_LEVELS_M_S, hold_s=0.8, travel_m=0.004)
    return t[::4], x[::4], v[::4], f[::4]


def quantized(x: np.ndarray, code_m: float = 0.25e-3) -> np.ndarray:
    return np.round(x / code_m) * code_m

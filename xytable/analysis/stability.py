"""Is the sampled cascade stable?  The closed loop's state matrix, exactly as the engine samples it, in numpy.

One axis without friction, quantization or the amplifier limit, reference at
zero; the state before sample k is s_k = [x_k, v_k, I_(k-1), u_(k-1), vm_(k-1)]:

    vm_k = (1 - a) vm_(k-1) + a v_k           the encoder velocity's filter (a = 1: none)
    e_k  = -Kp x_k - vm_k                     the velocity loop's error
    I_k  = I_(k-1) + T e_k,  u_k = M Kv (e_k + I_k / Ti)
    v_(k+1) = v_k + (T/M) u_(k-1)             the command of the previous sample acts over this step
    x_(k+1) = x_k + T v_(k+1)                 MuJoCo's semi-implicit Euler

The loop is stable when every eigenvalue of that map lies inside the unit
circle.  :mod:`xytable.analysis.loop` (python-control) gives the same poles
and the margins; this module is the check every run makes, cheaply.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np

from xytable.core.validate import InputError
from xytable.physics.params import GAIN_SAMPLE_LIMIT, ControllerParams, Params, TableParams

SCREW_LEAD_M = TableParams().screw_lead_m  # the encoder's code, for a Kalman filter's noise (the table's lead)

STABLE_RADIUS = 1.0 - 1e-9  # a pole on the unit circle is not stable


class UnstableLoopError(InputError):
    """The servo gains make the cascade unstable: refused before the run; ``axis`` is 0 (X) or 1 (Y), and
    ``element`` the loop element that makes it so when the gains alone do not (``velocity_filter_s``)."""

    def __init__(self, axis: int, message: str, element: str | None = None) -> None:
        super().__init__(message)
        self.axis, self.element = axis, element


def _step(
    s: np.ndarray,
    kp: float,
    gain: float,
    ti: float,
    t: float,
    m: float,
    a: float,
    x_ref: float = 0.0,
    f_dist: float = 0.0,
) -> np.ndarray:
    """One sample of the loop; ``x_ref`` the reference, ``f_dist`` a force on the axis over the step (N, along
    +x: the friction F enters as -F)."""
    x, v, integral, held, vm_prev = s
    vm = (1.0 - a) * vm_prev + a * v
    e = kp * (x_ref - x) - vm
    integral_k = integral + t * e
    u = gain * (e + integral_k / ti)
    v_next = v + (t / m) * (held + f_dist)
    return np.array([x + t * v_next, v_next, integral_k, u, vm])


def _step_estimated(
    s: np.ndarray,
    kp: float,
    gain: float,
    ti: float,
    t: float,
    m: float,
    a: float,
    g: np.ndarray,
    inputs: tuple[float, ...] | None = None,
) -> np.ndarray:
    """The same sample with the velocity estimator (:func:`xytable.control.estimator.estimate`, its gains
    ``g`` = t/M, then L_x and L_v for x, v, d) between the converters and the PI law; the state gains the
    estimate (x, v, d) and the force it predicts with.  ``inputs`` (x_ref, and what the controller reads as
    the position and as the velocity in place of the loop's own, each NaN for the loop's own) opens the loop
    where :mod:`xytable.analysis.loop` breaks it; a fourth, a force on the axis over the step (as in :func:`_step`)."""
    x, v, integral, held, vm_prev, xe, ve, de, f_prev = s
    x_ref, x_read, v_read, *force = inputs if inputs is not None else (0.0, math.nan, math.nan)
    f_dist = force[0] if force else 0.0
    xm = x if math.isnan(x_read) else x_read
    vm = (1.0 - a) * vm_prev + a * v
    h, lxx, lxv, lxd, lvx, lvv, lvd = g
    vp = ve + h * (f_prev - de)
    xp = xe + t * vp
    ex, ev = xm - xp, vm - vp
    xe, v_est, de = xp + lxx * ex + lvx * ev, vp + lxv * ex + lvv * ev, de + lxd * ex + lvd * ev
    e = kp * (x_ref - xm) - (v_est if math.isnan(v_read) else v_read)
    integral_k = integral + t * e
    u = gain * (e + integral_k / ti)
    v_next = v + (t / m) * (held + f_dist)
    return np.array([x + t * v_next, v_next, integral_k, u, vm, xe, v_est, de, held])


def _estimate_at(s: np.ndarray, t: float, a: float, g: np.ndarray) -> float:
    """The velocity estimate at a sample, from the state before it (as :func:`_step_estimated` computes it)."""
    x, v, _, _, vm_prev, xe, ve, de, f_prev = s
    h, _, lxv, _, _, lvv, _ = g
    vp = ve + h * (f_prev - de)
    return float(vp + lxv * (x - (xe + t * vp)) + lvv * ((1.0 - a) * vm_prev + a * v - vp))


def estimated_system(c: ControllerParams, mass_kg: float, broken: str) -> tuple[np.ndarray, ...]:
    """(A, B, C) of the sampled loop with its estimator, from the input to the output of ``broken``: "closed"
    (x_ref to x), "position" (the position the controller reads to x, the loop open there) or "velocity" (the
    velocity the PI law reads to the estimate, the position loop open: kp = 0)."""
    t = c.sample_s
    a = c.velocity_filter_alpha
    kp = 0.0 if broken == "velocity" else c.kp_per_s
    args = (kp, mass_kg * c.kv_rad_s, c.ti_s, t, mass_kg, a, estimator_gains(c, mass_kg))
    nan = math.nan
    zero = {"closed": (0.0, nan, nan), "position": (0.0, 0.0, nan), "velocity": (0.0, nan, 0.0)}[broken]
    unit = {"closed": (1.0, nan, nan), "position": (0.0, 1.0, nan), "velocity": (0.0, nan, 1.0)}[broken]
    big_a = np.column_stack([_step_estimated(e, *args, zero) for e in np.eye(9)])
    big_b = _step_estimated(np.zeros(9), *args, unit)[:, None]
    if broken == "velocity":  # the estimate the PI law would read at the sample: a function of the state then
        big_c = np.array([[_estimate_at(e, t, a, args[-1]) for e in np.eye(9)]])
    else:
        big_c = np.eye(9)[0][None, :]
    keep = list(range(9)) if c.estimator_disturbance else [0, 1, 2, 3, 4, 5, 6, 8]
    return big_a[np.ix_(keep, keep)], big_b[keep], big_c[:, keep]


def closed_map(c: ControllerParams, mass_kg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of one axis' closed loop over a sample, inputs (x_ref, f_dist), outputs (x, v, u): the state
    before sample k maps to the one before k + 1, the outputs read from it (u: the command of the sample
    before, the one acting over the step to come)."""
    t = c.sample_s
    a = c.velocity_filter_alpha
    args = (c.kp_per_s, mass_kg * c.kv_rad_s, c.ti_s, t, mass_kg, a)
    if not c.estimator.models:  # the converter's velocity
        n = 5

        def step(s: np.ndarray, x_ref: float, f: float) -> np.ndarray:
            return _step(s, *args, x_ref, f)
    else:
        n, g = 9, estimator_gains(c, mass_kg)

        def step(s: np.ndarray, x_ref: float, f: float) -> np.ndarray:
            return _step_estimated(s, *args, g, (x_ref, math.nan, math.nan, f))

    big_a = np.column_stack([step(e, 0.0, 0.0) for e in np.eye(n)])
    big_b = np.column_stack([step(np.zeros(n), 1.0, 0.0), step(np.zeros(n), 0.0, 1.0)])
    big_c = np.eye(n)[[0, 1, 3]]
    keep = [0, 1, 2, 3, 4, 5, 6, 8] if n == 9 and not c.estimator_disturbance else list(range(n))
    return big_a[np.ix_(keep, keep)], big_b[keep], big_c[:, keep]


def loop_matrix(c: ControllerParams, mass_kg: float) -> np.ndarray:
    """One axis' closed-loop map over a sample (5 states, or 9 with a velocity estimator)."""
    t = c.sample_s
    a = c.velocity_filter_alpha
    args = (c.kp_per_s, mass_kg * c.kv_rad_s, c.ti_s, t, mass_kg, a)
    if not c.estimator.models:  # the converter's velocity
        return np.column_stack([_step(e, *args) for e in np.eye(5)])  # linear: the images of the unit vectors
    g = estimator_gains(c, mass_kg)
    matrix = np.column_stack([_step_estimated(e, *args, g) for e in np.eye(9)])
    if not c.estimator_disturbance:  # no disturbance state: its word stays 0, a mode at z = 1 of nothing
        keep = [0, 1, 2, 3, 4, 5, 6, 8]
        matrix = matrix[np.ix_(keep, keep)]
    return matrix


def estimator_gains(c: ControllerParams, mass_kg: float) -> np.ndarray:
    """(T/M, L_x of x, v, d, L_v of x, v, d) of the run's estimator, from the words the engine gets."""
    from xytable.control.estimator import ESTIMATOR_WORDS, controller_estimator_words

    w = controller_estimator_words(c, mass_kg=mass_kg, screw_lead_m=SCREW_LEAD_M)
    i = ESTIMATOR_WORDS.index
    names = ("est_t_per_kg", "est_lx_x", "est_lx_v", "est_lx_d", "est_lv_x", "est_lv_v", "est_lv_d")  # one step
    return np.array([w[i[n]] for n in names])


@functools.lru_cache(maxsize=256)
def pole_radius(c: ControllerParams, mass_kg: float) -> float:
    """The largest |eigenvalue| of one axis' closed-loop map (< 1: stable)."""
    return float(np.max(np.abs(np.linalg.eigvals(loop_matrix(c, mass_kg)))))


def _stable(c: ControllerParams, mass_kg: float) -> bool:
    return pole_radius(c, mass_kg) < STABLE_RADIUS


def _longest_filter_s(c: ControllerParams, mass_kg: float) -> float:
    """The longest velocity filter that keeps the loop stable (bisection; the loop is stable at 0)."""
    lo, hi = 0.0, c.velocity_filter_s
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _stable(replace(c, velocity_filter_s=mid), mass_kg) else (lo, mid)
    return lo


def _advice(c: ControllerParams, mass_kg: float, radius: float) -> str:
    """Which way the gains should go: up where they are too small to hold the axis (a pole left on the unit
    circle, or stable with larger gains), else down."""

    def scaled(k: float) -> ControllerParams:
        return replace(c, kp_per_s=c.kp_per_s * k, kv_rad_s=c.kv_rad_s * k)

    up = min(100.0, 0.99 * GAIN_SAMPLE_LIMIT / c.sample_s / max(c.kp_per_s, c.kv_rad_s))  # within the gains' range
    larger_holds = up > 1.0 and _stable(scaled(up), mass_kg)
    if not _stable(scaled(0.5), mass_kg) and (abs(radius - 1.0) < 1e-6 or larger_holds):
        return "raise kp or kv: gains this small leave the loop without a hold on the axis"
    return "lower kv or kp, or raise ti"


def check_stable(params: Params) -> None:
    """Refuse gains whose cascade is unstable on either axis, naming the axis, the gains and the pole."""
    for axis, (c, m) in enumerate(zip(params.axis_controllers, params.axis_mass_kg, strict=True)):
        radius = pole_radius(c, m)
        if not radius < STABLE_RADIUS and c.estimator.models and _stable(c.without_estimator(), m):
            bw = c.estimator.at(c.observer_bandwidth_hz)
            raise UnstableLoopError(
                axis,
                f"the servo loop of {'XY'[axis]} is unstable with its {c.velocity_estimator} velocity "
                f"estimator{bw} (a closed-loop pole at |z| = {radius:.6g}), and stable with the measured "
                "velocity: the estimator's dynamics do it; "
                + (
                    "raise or lower its bandwidth (xytable loop shows the margins)"
                    if bw
                    else "give --velocity-estimator observer, or measured"
                ),
                element="velocity_estimator",
            )
        if not radius < STABLE_RADIUS and c.velocity_filter_s > 0 and _stable(replace(c, velocity_filter_s=0.0), m):
            raise UnstableLoopError(
                axis,
                f"the servo loop of {'XY'[axis]} is unstable with its {c.velocity_filter_s:g} s velocity filter (a "
                f"closed-loop pole at |z| = {radius:.6g}), and stable without it: the filter's lag does it; the "
                f"longest filter these gains take is about {_longest_filter_s(c, m):.3g} s",
                element="velocity_filter_s",
            )
        if not radius < STABLE_RADIUS:
            raise UnstableLoopError(
                axis,
                f"the servo loop of {'XY'[axis]} is unstable with kp {c.kp_per_s:g}/s, kv {c.kv_rad_s:g} rad/s, "
                f"ti {c.ti_s:g} s: a closed-loop pole at |z| = {radius:.6g} (>= 1); {_advice(c, m, radius)} "
                "(xytable loop shows the margins)",
            )
    check_codes(params)


def force_per_code_n(c: ControllerParams, mass_kg: float, screw_lead_m: float) -> float:
    """How far one code of the sensors moves the velocity loop's command at once (N): M Kv times the step that
    the code makes in the velocity the loop uses (the converter's or one count over a sample, through the
    velocity filter's first sample; or an estimator's gains on the position and velocity codes)."""
    if not c.estimator.models:  # the converter's velocity
        step = c.velocity_filter_alpha * c.velocity_code_m_s(screw_lead_m)
    else:
        g = estimator_gains(c, mass_kg)  # (T/M, L_x of x, v, d, L_v of x, v, d)
        step = abs(g[2]) * c.position_code_m(screw_lead_m) + abs(g[5]) * c.velocity_code_m_s(screw_lead_m)
    return mass_kg * c.kv_rad_s * step


def check_codes(params: Params) -> None:
    """Refuse a servo in which one code of its sensors swings the command across the amplifier's whole range
    (-limit to +limit): the loop can then only chatter between the limits, whatever the gains' margins."""
    limit = params.force_limit_n
    for axis, (c, m) in enumerate(zip(params.axis_controllers, params.axis_mass_kg, strict=True)):
        force = force_per_code_n(c, m, params.table.screw_lead_m)
        if not force < 2.0 * limit:
            bw = f" at {c.estimator_bandwidth_hz:g} Hz" if c.estimator_bandwidth_hz else ""
            via = f"its {c.velocity_estimator} velocity{bw}"
            raise UnstableLoopError(
                axis,
                f"on {'XY'[axis]}, one code of the {c.sensors} sensors (through {via}) moves the velocity loop's "
                f"command by {force:.4g} N at once, more than the amplifier's whole range of 2 x {limit:.4g} N, so "
                "the loop can only chatter between its limits: lower kv, or "
                + (
                    "use finer sensors (more encoder counts) or a velocity filter"
                    if not c.estimator.models
                    else "the estimator's bandwidth"
                ),
                element="velocity_estimator" if c.estimator.models else "",
            )

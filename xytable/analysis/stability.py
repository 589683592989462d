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
from xytable.physics.params import ControllerParams, Params

STABLE_RADIUS = 1.0 - 1e-9  # a pole on the unit circle is not stable


class UnstableLoopError(InputError):
    """The servo gains make the cascade unstable: refused before the run; ``axis`` is 0 (X) or 1 (Y), and
    ``element`` the loop element that makes it so when the gains alone do not (``velocity_filter_s``)."""

    def __init__(self, axis: int, message: str, element: str | None = None) -> None:
        super().__init__(message)
        self.axis, self.element = axis, element


def _step(s: np.ndarray, kp: float, gain: float, ti: float, t: float, m: float, a: float) -> np.ndarray:
    x, v, integral, held, vm_prev = s
    vm = (1.0 - a) * vm_prev + a * v
    e = -kp * x - vm
    integral_k = integral + t * e
    u = gain * (e + integral_k / ti)
    v_next = v + (t / m) * held
    return np.array([x + t * v_next, v_next, integral_k, u, vm])


@functools.lru_cache(maxsize=256)
def pole_radius(c: ControllerParams, mass_kg: float) -> float:
    """The largest |eigenvalue| of one axis' closed-loop map (< 1: stable)."""
    t = c.sample_s
    a = 1.0 - math.exp(-t / c.velocity_filter_s) if c.velocity_filter_s > 0 else 1.0
    args = (c.kp_per_s, mass_kg * c.kv_rad_s, c.ti_s, t, mass_kg, a)
    matrix = np.column_stack([_step(e, *args) for e in np.eye(5)])  # linear: the images of the unit vectors
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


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

    if not _stable(scaled(0.5), mass_kg) and (abs(radius - 1.0) < 1e-6 or _stable(scaled(100.0), mass_kg)):
        return "raise kp or kv: gains this small leave the loop without a hold on the axis"
    return "lower kv or kp, or raise ti"


def check_stable(params: Params) -> None:
    """Refuse gains whose cascade is unstable on either axis, naming the axis, the gains and the pole."""
    for axis, (c, m) in enumerate(zip(params.axis_controllers, params.axis_mass_kg, strict=True)):
        radius = pole_radius(c, m)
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

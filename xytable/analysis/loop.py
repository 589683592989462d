"""The cascade of Eqs. 10-12 as discrete transfer functions, exactly as the engine samples it (python-control).

Per axis, at the sample time T (250 us), with z the shift of one sample:

    P_v(z) = (T/M) / (z - 1)             MuJoCo's Euler step: v_(k+1) = v_k + T f_k / M
    D(z)   = 1 / z                       the command computed at sample k acts over step k+1
    P_x(z) = T z / (z - 1)               x_(k+1) = x_k + T v_(k+1): semi-implicit Euler
    H(z)   = a z / (z - (1 - a))         the encoder velocity's first-order filter (1: none)
    C(z)   = M Kv (1 + (T/Ti) z/(z - 1)) the PI law, whose integral includes this sample's error

The velocity loop broken at its measurement is L_v = C D P_v H; the position
loop broken at x, with the velocity loop closed, is L_x = Kp P_x C D P_v / (1 + L_v).
The converters' quantization and the amplifier limit are left out: this is
the linear loop the gains were chosen for.  Encoder velocity is the position
difference over a sample, which for this integrator is v_k exactly, so the
same H serves every sensor model.  python-control computes the margins from
the frequency response on the unit circle, with no Padé approximation: the
delay is an exact sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.physics.params import ControllerParams, Params

SETTLING_BAND = 0.02  # settling time: the last time the step response is outside +-2% of its final value


def _control() -> Any:
    import control  # python-control: imported where the loop is analysed, not by every run

    return control


@dataclass(frozen=True)
class AxisLoop:
    """One axis' cascade as python-control transfer functions (``control.TransferFunction``, dt = T); with a
    velocity estimator, state-space systems (``control.StateSpace``) of the sampled map, as many states as
    the estimator adds make a polynomial form lose digits near z = 1."""

    axis: str
    controller: ControllerParams
    mass_kg: float
    velocity_open: Any  # L_v: velocity error to measured velocity
    position_open: Any  # L_x: position error to position
    position_closed: Any  # x_ref to x

    @property
    def sample_s(self) -> float:
        return self.controller.sample_s


def axis_loop(params: Params, axis: int) -> AxisLoop:
    """The transfer functions of axis ``axis`` (0: X, 1: Y) for these parameters."""
    ct = _control()
    c = params.axis_controllers[axis]
    m = params.axis_mass_kg[axis]
    t = c.sample_s
    if c.velocity_estimator != "measured":
        return _estimated_loop(c, m, axis)
    a = 1.0 - math.exp(-t / c.velocity_filter_s) if c.velocity_filter_s > 0 else 1.0
    plant_v = ct.tf([t / m], [1.0, -1.0], t)
    delay = ct.tf([1.0], [1.0, 0.0], t)
    integrator_x = ct.tf([t, 0.0], [1.0, -1.0], t)
    velocity_filter = ct.tf([a, 0.0], [1.0, a - 1.0], t)
    pi = ct.tf([m * c.kv_rad_s * (1.0 + t / c.ti_s), -m * c.kv_rad_s], [1.0, -1.0], t)
    forward_v = pi * delay * plant_v
    velocity_open = forward_v * velocity_filter
    velocity_closed = ct.feedback(forward_v, velocity_filter)
    position_open = c.kp_per_s * velocity_closed * integrator_x  # no minreal: it would cancel a slow pole
    position_closed = ct.feedback(position_open, 1)
    return AxisLoop("xy"[axis], c, m, velocity_open, position_open, position_closed)


def _estimated_loop(c: ControllerParams, m: float, axis: int) -> AxisLoop:
    """The loops with a velocity estimator, from the sampled state map (:func:`~xytable.analysis.stability
    .estimated_system`): the velocity loop broken where the PI law reads the estimate (the position loop
    open), the position loop broken where the controller reads the position, and the closed loop.  Each
    open loop is negated: python-control's margins take negative feedback, and the map's sign is inside it."""
    from xytable.analysis.stability import estimated_system

    ct = _control()
    t = c.sample_s

    def tf(broken: str, sign: float) -> Any:  # state space: a 9-state polynomial loses digits near z = 1
        a, b, cc = estimated_system(c, m, broken)
        return ct.ss(a, sign * b, cc, np.zeros((1, 1)), t)

    return AxisLoop("xy"[axis], c, m, tf("velocity", -1.0), tf("position", -1.0), tf("closed", 1.0))


def _margins(loop: Any) -> dict[str, float | None]:
    """Gain margin (dB), phase margin (deg) and their frequencies (rad/s); None where a curve never crosses."""
    # "frd": from the frequency response.  The polynomial method loses the position loop's crossover to
    # rounding (5.72 rad/s against the true 6.23), with poles this close to z = 1.  An estimator's state-space
    # loop is read on a grid from 0.1 rad/s to Nyquist: nearer DC its double integrator's phase sits on -180
    # degrees, and rounding makes crossings of nothing there.
    ct = _control()
    if not hasattr(loop, "num"):
        loop = ct.frd(loop, np.geomspace(0.1, math.pi / loop.dt, 4000))
    gm, pm, _sm, w_pc, w_gc, _wms = ct.stability_margins(loop, method="frd" if hasattr(loop, "num") else "best")

    def finite(x: float) -> float | None:
        return float(x) if x is not None and math.isfinite(x) else None

    gm_db = 20.0 * math.log10(gm) if gm is not None and math.isfinite(gm) and gm > 0 else None
    return {
        "gain_margin_db": gm_db,
        "phase_crossover_rad_s": finite(w_pc),
        "phase_margin_deg": finite(pm),
        "crossover_rad_s": finite(w_gc),
    }


def step_info(loop: AxisLoop, duration_s: float = 2.0) -> dict[str, float]:
    """Overshoot (%) and settling time (s, 2% band) of the closed position loop's unit step, by python-control."""
    n = round(duration_s / loop.sample_s)
    t = np.arange(n) * loop.sample_s
    info = _control().step_info(loop.position_closed, T=t, SettlingTimeThreshold=SETTLING_BAND)
    return {"overshoot_pct": float(info["Overshoot"]), "settling_time_s": float(info["SettlingTime"])}


def step_response(loop: AxisLoop, duration_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(t in s, x / x_ref) of the closed position loop's unit step."""
    n = round(duration_s / loop.sample_s)
    response = _control().step_response(loop.position_closed, T=np.arange(n) * loop.sample_s)
    return np.asarray(response.time), np.asarray(response.outputs).reshape(-1)


def closed_loop_poles(loop: AxisLoop) -> np.ndarray:
    return np.asarray(_control().poles(loop.position_closed))


def analyse(params: Params) -> dict[str, Any]:
    """Margins, crossovers, closed-loop poles and step figures of both axes."""
    out: dict[str, Any] = {"sample_s": params.controller.sample_s, "axes": {}}
    for axis in (0, 1):
        loop = axis_loop(params, axis)
        poles = closed_loop_poles(loop)
        radius = float(np.max(np.abs(poles)))
        out["axes"][loop.axis] = {
            "kp_per_s": loop.controller.kp_per_s,
            "kv_rad_s": loop.controller.kv_rad_s,
            "ti_s": loop.controller.ti_s,
            "mass_kg": loop.mass_kg,
            "velocity_loop": _margins(loop.velocity_open),
            "position_loop": _margins(loop.position_open),
            "stable": radius < 1.0,
            "largest_pole_radius": radius,
            "step": step_info(loop) if radius < 1.0 else None,
            "position_closed": _coefficients(loop.position_closed),
        }
    return out


def _coefficients(system: Any) -> dict[str, list[float]]:
    """A discrete system's numerator and denominator (a state-space one converted)."""
    tf = system if hasattr(system, "num") else _control().ss2tf(system)
    return {"num": np.asarray(tf.num[0][0]).tolist(), "den": np.asarray(tf.den[0][0]).tolist()}


def cascade_margins(params: Params, axis: int = 0) -> dict[str, float | None]:
    """The velocity loop's crossover and phase margin, and the position loop's, of one axis (see :func:`analyse`)."""
    loop = axis_loop(params, axis)
    v, x = _margins(loop.velocity_open), _margins(loop.position_open)
    return {
        "crossover_rad_s": v["crossover_rad_s"],
        "phase_margin_deg": v["phase_margin_deg"],
        "gain_margin_db": v["gain_margin_db"],
        "position_crossover_rad_s": x["crossover_rad_s"],
        "position_phase_margin_deg": x["phase_margin_deg"],
    }


def frequency_response(tf: Any, omega_rad_s: np.ndarray) -> np.ndarray:
    """The complex response of a discrete transfer function at these frequencies (below Nyquist)."""
    return np.asarray(tf(np.exp(1j * omega_rad_s * tf.dt)), dtype=complex).reshape(-1)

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

from xytable.core.validate import InputError
from xytable.physics.params import ControllerParams, Params

SETTLING_BAND = 0.02  # settling time: the last time the step response is outside +-2% of its final value


def _control() -> Any:
    import control  # python-control: imported where the loop is analysed, not by every run

    return control


@dataclass(frozen=True)
class AxisLoop:
    """One axis' cascade as python-control systems with named signals, dt = T.

    The open loops are transfer functions (``control.TransferFunction``); with a velocity estimator,
    state-space systems (``control.StateSpace``) of the sampled map, as many states as the estimator adds
    make a polynomial form lose digits near z = 1.  ``closed`` is the whole closed loop, inputs ``x_ref``
    (m) and ``f_dist`` (a force on the axis, N, along +x: friction F enters as -F), outputs ``x`` (m),
    ``v`` (m/s) and ``u`` (the drive's force over the coming step, N); ``closed["x", "f_dist"]`` is the
    compliance a friction study is about.
    """

    axis: str
    controller: ControllerParams
    mass_kg: float
    velocity_open: Any  # L_v: velocity error (v_err) to the velocity read (v_read)
    position_open: Any  # L_x: position error (x_err) to position (x)
    position_closed: Any  # x_ref to x
    closed: Any  # (x_ref, f_dist) to (x, v, u)

    @property
    def sample_s(self) -> float:
        return self.controller.sample_s

    @property
    def disturbance(self) -> Any:
        """f_dist to x (m/N): how far a force on the axis, a friction step say, moves it."""
        return self.closed["x", "f_dist"]

    @property
    def sensitivity(self) -> Any:
        """S = 1 / (1 + L_x), the position loop's sensitivity (x_ref to x_ref - x)."""
        return _named(_control().feedback(1, self.position_open), "x_ref", "x_err", f"S_{self.axis}")

    @property
    def complementary(self) -> Any:
        """T = L_x / (1 + L_x), the position loop's complementary sensitivity (x_ref to x)."""
        return _named(_control().feedback(self.position_open, 1), "x_ref", "x", f"T_{self.axis}")


def _named(system: Any, inputs: str, outputs: str, name: str) -> Any:
    """A SISO system with its signals named (python-control keeps the numbers and replaces the labels)."""
    ct = _control()
    if hasattr(system, "num"):
        return ct.tf(system.num, system.den, system.dt, inputs=inputs, outputs=outputs, name=name)
    return ct.ss(system.A, system.B, system.C, system.D, system.dt, inputs=inputs, outputs=outputs, name=name)


def _axis_index(axis: int | str) -> int:
    if axis in ("x", "y"):
        return "xy".index(str(axis))
    if isinstance(axis, int) and not isinstance(axis, bool) and axis in (0, 1):
        return axis
    raise InputError(f"axis must be 'x' or 'y' (or 0, 1), got {axis!r}")


def axis_loop(params: Params, axis: int | str) -> AxisLoop:
    """The loops of axis ``axis`` ("x" or "y"; 0 and 1 are taken too) for these parameters."""
    ct = _control()
    axis = _axis_index(axis)
    c = params.axis_controllers[axis]
    m = params.axis_mass_kg[axis]
    t = c.sample_s
    if c.estimator.models:
        return _estimated_loop(c, m, axis)
    a = c.velocity_filter_alpha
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
    name = "xy"[axis]
    return AxisLoop(
        name,
        c,
        m,
        _named(velocity_open, "v_err", "v_read", f"L_v_{name}"),
        _named(position_open, "x_err", "x", f"L_x_{name}"),
        _named(position_closed, "x_ref", "x", f"closed_{name}"),
        _closed(c, m, name),
    )


def _closed(c: ControllerParams, m: float, name: str) -> Any:
    """The closed loop with its disturbance input, from the sampled state map (the stability check's own)."""
    from xytable.analysis.stability import closed_map

    a, b, cc = closed_map(c, m)
    return _control().ss(
        a, b, cc, np.zeros((3, 2)), c.sample_s, inputs=["x_ref", "f_dist"], outputs=["x", "v", "u"], name=f"axis_{name}"
    )


def _estimated_loop(c: ControllerParams, m: float, axis: int) -> AxisLoop:
    """The loops with a velocity estimator, from the sampled state map (:func:`~xytable.analysis.stability
    .estimated_system`): the velocity loop broken where the PI law reads the estimate (the position loop
    open), the position loop broken where the controller reads the position, and the closed loop.  Each
    open loop is negated: python-control's margins take negative feedback, and the map's sign is inside it."""
    from xytable.analysis.stability import estimated_system

    ct = _control()
    t = c.sample_s

    name = "xy"[axis]
    signals = {
        "velocity": ("v_err", "v_read", "L_v"),
        "position": ("x_err", "x", "L_x"),
        "closed": ("x_ref", "x", "closed"),
    }

    def tf(broken: str, sign: float) -> Any:  # state space: a 9-state polynomial loses digits near z = 1
        a, b, cc = estimated_system(c, m, broken)
        i, o, label = signals[broken]
        return ct.ss(a, sign * b, cc, np.zeros((1, 1)), t, inputs=i, outputs=o, name=f"{label}_{name}")

    return AxisLoop(name, c, m, tf("velocity", -1.0), tf("position", -1.0), tf("closed", 1.0), _closed(c, m, name))


def _margins(loop: Any) -> dict[str, float | None]:
    """Gain margin (dB), phase margin (deg) and their frequencies (rad/s); None where a curve never crosses."""
    # "frd": from the frequency response.  The polynomial method loses the position loop's crossover to
    # rounding (5.72 rad/s against the true 6.23), with poles this close to z = 1.  An estimator's state-space
    # loop is read on a grid from 0.1 rad/s to Nyquist: nearer DC its double integrator's phase sits on -180
    # degrees, and rounding makes crossings of nothing there.
    ct = _control()
    given = hasattr(loop, "frdata")  # a frequency response already (the compliant table's loops)
    if not hasattr(loop, "num") and not given:
        loop = ct.frd(loop, np.geomspace(0.1, math.pi / loop.dt, 4000))
    method = "frd" if hasattr(loop, "num") or given else "best"
    gm, pm, _sm, w_pc, w_gc, _wms = ct.stability_margins(loop, method=method)

    def finite(x: float) -> float | None:
        return float(x) if x is not None and math.isfinite(x) else None

    gm_db = 20.0 * math.log10(gm) if gm is not None and math.isfinite(gm) and gm > 0 else None
    return {
        "gain_margin_db": gm_db,
        "phase_crossover_rad_s": finite(w_pc),
        "phase_margin_deg": finite(pm),
        "crossover_rad_s": finite(w_gc),
    }


def step_info(loop: AxisLoop, duration_s: float = 2.0) -> dict[str, float | None]:
    """python-control's ``step_info`` of the closed position loop's unit step (2% settling band), every figure
    it gives in its own names, with overshoot (%) and settling time (s) also under this package's; None where a
    figure is not finite (JSON has no NaN)."""
    n = round(duration_s / loop.sample_s)
    t = np.arange(n) * loop.sample_s
    info = _control().step_info(loop.position_closed, T=t, SettlingTimeThreshold=SETTLING_BAND)
    figures = {k: float(v) if math.isfinite(v) else None for k, v in info.items()}  # JSON has no NaN
    return {"overshoot_pct": figures["Overshoot"], "settling_time_s": figures["SettlingTime"], **figures}


def _grid(loop: AxisLoop) -> np.ndarray:
    return np.geomspace(0.01, math.pi / loop.sample_s, 4000)  # rad/s, to Nyquist


def sensitivity_margins(loop: AxisLoop) -> dict[str, float | None]:
    """The position loop's robustness on a grid to Nyquist: Ms = max |S|, Mt = max |T| and their frequencies,
    the balanced disk margin (python-control's ``disk_margins``: alpha, and the gain (dB) and phase (deg) it
    guarantees at once), and the closed loop's -3 dB bandwidth (rad/s; None if it never drops there)."""
    w = _grid(loop)
    s = np.abs(frequency_response(loop.sensitivity, w))
    tt = np.abs(frequency_response(loop.complementary, w))
    dm, dgm, dpm = _control().disk_margins(loop.position_open, w)
    below = np.flatnonzero(tt < 1.0 / math.sqrt(2.0))
    return {
        "ms": float(s.max()),
        "ms_rad_s": float(w[s.argmax()]),
        "mt": float(tt.max()),
        "mt_rad_s": float(w[tt.argmax()]) if 0 < tt.argmax() < len(w) - 1 else None,  # None: no peak
        "disk_margin": float(dm),
        "disk_gain_margin_db": float(dgm) if math.isfinite(dgm) else None,
        "disk_phase_margin_deg": float(dpm) if math.isfinite(dpm) else None,
        "bandwidth_rad_s": float(w[below[0]]) if len(below) else None,
    }


def compliance(loop: AxisLoop) -> dict[str, float]:
    """The disturbance to position response's peak (m/N, at rad/s) and the largest excursion of a 1 N step."""
    w = _grid(loop)
    mag = np.abs(frequency_response(loop.disturbance, w))
    t, x = disturbance_step(loop, 2.0)
    return {
        "peak_m_per_n": float(mag.max()),
        "peak_rad_s": float(w[mag.argmax()]),
        "step_peak_m_per_n": float(np.max(np.abs(x))),
        "step_peak_s": float(t[np.argmax(np.abs(x))]),
    }


def disturbance_step(loop: AxisLoop, duration_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(t in s, x in m) after a 1 N step of ``f_dist`` at t = 0, the reference held at zero."""
    n = round(duration_s / loop.sample_s)
    response = _control().step_response(loop.disturbance, T=np.arange(n) * loop.sample_s)
    return np.asarray(response.time), np.asarray(response.outputs).reshape(-1)


def step_response(loop: AxisLoop, duration_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(t in s, x / x_ref) of the closed position loop's unit step."""
    n = round(duration_s / loop.sample_s)
    response = _control().step_response(loop.position_closed, T=np.arange(n) * loop.sample_s)
    return np.asarray(response.time), np.asarray(response.outputs).reshape(-1)


def closed_loop_poles(loop: AxisLoop) -> np.ndarray:
    return np.asarray(_control().poles(loop.position_closed))


def analyse(params: Params) -> dict[str, Any]:
    """Margins, crossovers, the largest closed-loop pole and step figures of both axes (``xytable loop``'s).

    Each axis' cascade is the sampled loop of the module docstring (its exact one-sample delay; quantization
    and the amplifier limit left out), from python-control.  An axis whose closed loop has a pole on or outside
    the unit circle is reported ``stable: False``, its step, sensitivity and disturbance figures None; nothing
    is refused.

    Parameters
    ----------
    params : Params
        The servo (``kp_per_s`` in 1/s, ``kv_rad_s`` in rad/s, ``ti_s`` in s, the 250 us sample, the sensors'
        velocity filter or estimator) and the axes' masses (kg); ``controller_y`` where the Y axis has its own.

    Returns
    -------
    dict
        ``sample_s`` (s) and ``axes``: for ``x`` and ``y``, the gains and ``mass_kg``; ``velocity_loop`` and
        ``position_loop`` margins (``gain_margin_db``, ``phase_margin_deg``, ``crossover_rad_s``,
        ``phase_crossover_rad_s``; None where a curve never crosses); ``stable`` and ``largest_pole_radius``;
        ``step`` (``overshoot_pct``, ``settling_time_s`` to 2%, and python-control's ``step_info``);
        ``sensitivity`` (Ms, Mt, disk margin, bandwidth in rad/s); ``disturbance`` (compliance peak in m/N);
        and the loops' coefficients (``position_closed``, ``velocity_open``, ``position_open``,
        ``disturbance_to_position``), as lists.

    Examples
    --------
    >>> from xytable import Params
    >>> from xytable.analysis.loop import analyse
    >>> x = analyse(Params())["axes"]["x"]
    >>> x["stable"], round(x["velocity_loop"]["phase_margin_deg"]), round(x["position_loop"]["crossover_rad_s"], 1)
    (True, 60, 6.2)
    >>> 0 < x["step"]["settling_time_s"] < 1.0            # s
    True
    """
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
            "sensitivity": sensitivity_margins(loop) if radius < 1.0 else None,
            "disturbance": compliance(loop) if radius < 1.0 else None,
            "position_closed": _coefficients(loop.position_closed),
            "velocity_open": _coefficients(loop.velocity_open),
            "position_open": _coefficients(loop.position_open),
            "disturbance_to_position": _coefficients(loop.disturbance),
        }
    return out


def _coefficients(system: Any) -> dict[str, list[Any]]:
    """A discrete system's numerator and denominator; a state-space one's A, B, C, D (converted to a polynomial
    its poles near z = 1 would lose their digits: 1e5 times too large a compliance at 1 mm/s, measured)."""
    if hasattr(system, "num"):
        return {"num": np.asarray(system.num[0][0]).tolist(), "den": np.asarray(system.den[0][0]).tolist()}
    return {name: np.asarray(getattr(system, name)).tolist() for name in ("A", "B", "C", "D")}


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

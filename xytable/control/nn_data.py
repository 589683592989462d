"""Velocity histories for training and judging the friction network (numpy only).

The network sees what the controller sees: five consecutive velocity samples
at 250 us, quantized at 1 cm/s, newest first.  The target is the slip law
(Eqs. 4-6) at the true velocity of the newest sample.  The histories cover
what the servo meets: sinusoidal motion at every speed up to 0.5 m/s,
reversals at every acceleration, stops with dwell at zero, and the velocity
ripple that quantized feedback leaves on the axis.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from xytable.control.nn_weights import NNWeights
from xytable.core.law import FrictionLaw
from xytable.core.validate import InputError
from xytable.physics.karnopp import KARNOPP, slip_force_array
from xytable.physics.params import ControllerParams, FrictionParams, TableParams

Friction = FrictionParams | FrictionLaw  # the paper's parameters, or any law with a steady-state curve

N_INPUTS = 5  # the paper's window: v(t), ..., v(t-4)
SCREW_LEAD_M = TableParams().screw_lead_m  # the encoder's code

V_MAX_M_S = 0.5  # above the 0.31 m/s of the default circle
FIT_SPEED_M_S = 0.02  # the fit is judged at |v| >= 2 cm/s; below, direction is hidden by quantization


def velocity_profiles(rng: np.random.Generator, *, n_profiles: int, samples: int, sample_s: float) -> np.ndarray:
    """Random true-velocity histories (n_profiles, samples) in m/s."""
    t = np.arange(samples) * sample_s
    amp = np.exp(rng.uniform(math.log(0.01), math.log(V_MAX_M_S), (n_profiles, 1)))
    freq = np.exp(rng.uniform(math.log(0.2), math.log(4.0), (n_profiles, 1)))
    phase = rng.uniform(0, 2 * math.pi, (n_profiles, 1))
    s = np.sin(2 * math.pi * freq * t + phase)
    dwell = rng.uniform(0.0, 0.6, (n_profiles, 1)) * (rng.random((n_profiles, 1)) < 0.5)  # stops at zero
    shape = np.sign(s) * np.maximum(np.abs(s) - dwell, 0.0) / (1.0 - dwell)
    # ripple of a few mm/s at tens of Hz, as the quantized velocity loop leaves it
    ripple_amp = rng.uniform(0.0, 0.004, (n_profiles, 1))
    ripple_f = rng.uniform(10.0, 60.0, (n_profiles, 1))
    moving = np.abs(shape) > 0
    return amp * shape + ripple_amp * np.sin(2 * math.pi * ripple_f * t) * moving


def quantize(v: np.ndarray, c: ControllerParams) -> np.ndarray:
    """The velocity converter of the controller, vectorised (the levels of :func:`~xytable.control.servo.measure`)."""
    (lo, hi), (_, code) = c.sensor.code_range(c), c.sensor.converter_codes(c)
    return np.clip(np.floor(v / code + 0.5), lo, hi) * code


def estimated(v_true: np.ndarray, c: ControllerParams, law: FrictionLaw, mass_kg: float) -> np.ndarray:
    """What the controller's velocity estimator reads for these histories (profiles, samples), vectorised over
    the profiles: the axis' positions and force (M dv/dt plus the law's steady friction, the force that moves a
    mass so on the engine's Euler step) through the converters, then :func:`~xytable.control.estimator.estimate`'s
    equations, with its gains for this controller."""
    from xytable.control.estimator import ESTIMATOR_WORDS, controller_estimator_words

    t = c.sample_s
    w = controller_estimator_words(c, mass_kg=mass_kg, screw_lead_m=SCREW_LEAD_M)
    g = {n: w[i] for n, i in ESTIMATOR_WORDS.index.items()}
    x = np.cumsum(v_true, axis=-1) * t
    force = np.empty_like(v_true)
    steady = steady_state_of(law)
    force[..., :-1] = mass_kg * np.diff(v_true, axis=-1) / t + steady(v_true[..., :-1], law.params)
    force[..., -1] = force[..., -2]
    pos_code = c.position_code_m(SCREW_LEAD_M)
    xm = np.round(x / pos_code) * pos_code if pos_code > 0 else x
    vm = quantize(v_true, c) if c.sensor.converters else v_true
    out = np.zeros_like(v_true)
    xe, ve, de, fe = xm[..., 0], np.zeros(v_true.shape[:-1]), np.zeros(v_true.shape[:-1]), force[..., 0]
    model = FrictionParams() if c.estimator_friction else None
    for k in range(1, v_true.shape[-1]):
        f = fe - de
        if model is not None:
            f = f - _karnopp_step(ve, f, model, mass_kg, t)
        vp = ve + g["est_t_per_kg"] * f
        xp = xe + t * vp
        ex, ev = xm[..., k] - xp, vm[..., k] - vp
        xe = xp + g["est_lx_x"] * ex + g["est_lv_x"] * ev
        ve = vp + g["est_lx_v"] * ex + g["est_lv_v"] * ev
        de = de + g["est_lx_d"] * ex + g["est_lv_d"] * ev
        fe = force[..., k]
        out[..., k] = ve
    return out


def _karnopp_step(v: np.ndarray, f: np.ndarray, p: FrictionParams, mass_kg: float, dt_s: float) -> np.ndarray:
    """:func:`~xytable.physics.karnopp.karnopp_force`, vectorised: the slip law outside the band, inside it the
    force that stops the axis within the step, clipped to the static levels."""
    stick = np.clip(f + mass_kg * v / dt_s, -p.static_neg_n, p.static_pos_n)
    return np.where(np.abs(v) > p.alpha_m_s, slip_force_array(v, p), stick)


def windows(
    v_true: np.ndarray,
    c: ControllerParams,
    n_inputs: int = N_INPUTS,
    *,
    law: FrictionLaw | None = None,
    mass_kg: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Network inputs (n, n_inputs), newest first, as the controller reads the velocity (the converter's code,
    or with an estimator and its ``law`` and ``mass_kg``, the estimate); and the newest true velocity (n,)."""
    if c.estimator.models:
        if law is None or not mass_kg > 0:
            raise InputError("a velocity estimator's training data need the friction law and the axis' mass")
        vq = estimated(v_true, c, law, mass_kg)
    else:
        vq = quantize(v_true, c)
    n = v_true.shape[-1] - (n_inputs - 1)
    x = np.stack([vq[..., n_inputs - 1 - i : n_inputs - 1 - i + n] for i in range(n_inputs)], axis=-1)
    return x.reshape(-1, n_inputs), v_true[..., n_inputs - 1 :].reshape(-1)


def dataset(
    *,
    seed: int,
    n_profiles: int,
    samples: int,
    friction: Friction,
    controller: ControllerParams,
    n_inputs: int = N_INPUTS,
    mass_kg: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inputs (n, n_inputs) in m/s, targets F_slip (n,) in N, and true velocities (n,); ``mass_kg`` (the axis')
    where the controller estimates its velocity."""
    rng = np.random.default_rng(seed)
    v = velocity_profiles(rng, n_profiles=n_profiles, samples=samples, sample_s=controller.sample_s)
    law = as_law(friction)
    x, v_now = windows(v, controller, n_inputs, law=law, mass_kg=mass_kg)
    return x, steady_state_of(law)(v_now, law.params), v_now


def as_law(friction: Friction) -> FrictionLaw:
    """A law whose steady-state sliding curve is the network's target."""
    law = KARNOPP.with_params(friction) if isinstance(friction, FrictionParams) else friction
    if not isinstance(law, FrictionLaw) or law.steady_state is None:
        raise InputError(f"the network's target needs a friction law with a steady-state curve, got {friction!r}")
    return law


def steady_state_of(law: FrictionLaw) -> Callable[[Any, Any], Any]:
    """The law's ``steady_state(v_m_s, params)`` curve; refused by name where the law has none."""
    if law.steady_state is None:
        raise InputError(
            f"the friction law {law.name!r} has no steady-state curve (steady_state=), which the "
            "network's training data need"
        )
    return law.steady_state


def static_level_n(friction: Friction) -> float:
    """The curve's value just above zero velocity: the level the fit error is judged against."""
    law = as_law(friction)
    return float(steady_state_of(law)(np.array([1e-12]), law.params)[0])


def describe_data(*, seed: int, n_profiles: int, samples: int, controller: ControllerParams) -> dict[str, Any]:
    return {
        "kind": "random velocity histories: sinusoids 0.01-0.5 m/s at 0.2-4 Hz, half with dwell at zero, "
        "plus 0-4 mm/s ripple at 10-60 Hz",
        "seed": seed,
        "profiles": n_profiles,
        "samples_per_profile": samples,
        "sample_s": controller.sample_s,
        "velocity_resolution_m_s": controller.sensor.converter_codes(controller)[1],
        "velocity_estimator": controller.velocity_estimator,
        "estimator_disturbance": controller.estimator_disturbance,
        "estimator_friction": controller.estimator_friction,
        "estimator_force_noise_n": controller.estimator_force_noise_n,
        "target": "the friction law's steady sliding force at v_true(t) (Karnopp: F_slip, Eqs. 4-6)",
        "inputs": (
            "quantized" if not controller.estimator.models else f"the {controller.velocity_estimator}'s estimate of"
        )
        + " v(t), v(t-1), ..., v(t-4) in m/s, newest first",
    }


def fit_report(
    weights: NNWeights,
    *,
    friction: Friction | None = None,
    controller: ControllerParams | None = None,
    seed: int = 12345,
    mass_kg: float = 0.0,
) -> dict[str, float]:
    """RMS error of the network against the true slip friction on a fixed velocity set (not the training one)."""
    friction = friction or FrictionParams()
    controller = controller or ControllerParams()
    x, target, v = dataset(
        seed=seed,
        n_profiles=64,
        samples=4000,
        friction=friction,
        controller=controller,
        n_inputs=weights.sizes[0],
        mass_kg=mass_kg,
    )
    err = weights.forward(x) - target
    fast = np.abs(v) >= FIT_SPEED_M_S
    slow = ~fast & (np.abs(v) > 0)
    rms_fast = float(np.sqrt(np.mean(err[fast] ** 2)))
    static = static_level_n(friction)
    return {
        "rms_slip_error_n": rms_fast,
        "rms_slip_error_fraction_of_fs": rms_fast / static,
        "static_force_n": static,
        "fit_speed_threshold_m_s": FIT_SPEED_M_S,
        "rms_slip_error_near_zero_n": float(np.sqrt(np.mean(err[slow] ** 2))),
        "samples_fast": int(np.count_nonzero(fast)),
        "samples_near_zero": int(np.count_nonzero(slow)),
        "evaluation_seed": seed,
    }

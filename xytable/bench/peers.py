"""What a user would write instead of xytable, for the benchmark to measure against.

Both peers simulate the same closed-loop circle with the NN compensator
(Table 1 plant, quantized P/PI cascade with the one-sample hold) from
scratch, as a script would: numpy vectors over the two axes, no xytable
kernels.  They double as independent implementations: the benchmark reports
how far their paths are from xytable's.
"""

from __future__ import annotations

import numpy as np

from xytable.control.nn_weights import NNWeights
from xytable.paths import Circle
from xytable.physics.params import Params


def _setup(params: Params, duration_s: float) -> dict:
    c, f = params.controller, params.friction
    n = max(1, round(duration_s / c.sample_s))
    ref, _, _ = Circle().sample(np.arange(n) * c.sample_s)
    return {
        "n": n,
        "dt": c.sample_s,
        "ref": ref,
        "mass": np.array(params.axis_mass_kg),
        "fs": np.array([f.static_pos_n, f.static_neg_n]),
        "fc": np.array([f.static_pos_n - f.drop_pos_n, f.static_neg_n - f.drop_neg_n]),
        "vs": np.array([f.stribeck_pos_m_s, f.stribeck_neg_m_s]),
        "b": np.array([f.viscous_pos_n_s_per_m, f.viscous_neg_n_s_per_m]),
        "alpha": f.alpha_m_s,
        "limit": params.force_limit_n,
    }


def _slip(v: np.ndarray, s: dict) -> np.ndarray:
    i = np.where(v >= 0, 0, 1)
    mag = s["fc"][i] + (s["fs"][i] - s["fc"][i]) * np.exp(-np.abs(v) / s["vs"][i]) + s["b"][i] * np.abs(v)
    return np.sign(v) * mag


class _Servo:
    """The cascade with numpy state, one call per sample."""

    def __init__(self, params: Params, weights: NNWeights, s: dict) -> None:
        c = params.controller
        self.c, self.s, self.w = c, s, weights
        self.integral = np.zeros(2)
        self.hist = np.zeros((2, weights.sizes[0]))

    def __call__(self, k: int, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        c, s, w = self.c, self.s, self.w
        xm = np.clip(np.floor(x / c.position_resolution_m + 0.5), -2048, 2047) * c.position_resolution_m
        vm = np.clip(np.floor(v / c.velocity_resolution_m_s + 0.5), -2048, 2047) * c.velocity_resolution_m_s
        self.hist = np.roll(self.hist, 1, axis=1)
        self.hist[:, 0] = vm
        h = self.hist / w.input_scale_m_s
        for i, (weight, bias) in enumerate(w.layers):
            h = h @ weight.T + bias
            h = np.tanh(h) if i < len(w.layers) - 1 else h
        u_c = w.output_scale_n * h[:, 0]
        ev = c.kp_per_s * (s["ref"][k] - xm) - vm
        u_r = s["mass"] * c.kv_rad_s * (ev + (self.integral + ev * c.sample_s) / c.ti_s)
        u = np.clip(u_r + u_c, -s["limit"], s["limit"])
        self.integral += np.where((u == u_r + u_c) | ((u > 0) != (ev > 0)), ev * c.sample_s, 0.0)
        return u


def numpy_euler(params: Params, weights: NNWeights, duration_s: float) -> np.ndarray:
    """The loop in numpy, semi-implicit Euler at 250 us; returns positions (n, 2) in m."""
    s = _setup(params, duration_s)
    servo = _Servo(params, weights, s)
    x, v, u = np.array(Circle().start_m), np.zeros(2), np.zeros(2)
    out = np.empty((s["n"], 2))
    for k in range(s["n"]):
        out[k] = x
        stick = np.abs(v) <= s["alpha"]
        f_stick = np.clip(u + s["mass"] * v / s["dt"], -s["fs"][1], s["fs"][0])
        friction = np.where(stick, f_stick, _slip(v, s))
        u_next = servo(k, x, v)
        v = v + s["dt"] * (u - friction) / s["mass"]
        x = x + s["dt"] * v
        u = u_next
    return out


def solve_ivp_per_sample(params: Params, weights: NNWeights, duration_s: float) -> np.ndarray:
    """scipy's RK45 over each 250 us sample with Karnopp's own Eq. 3 (no momentum term); positions (n, 2)."""
    from scipy.integrate import solve_ivp

    s = _setup(params, duration_s)
    servo = _Servo(params, weights, s)
    y, u = np.array([*Circle().start_m, 0.0, 0.0]), np.zeros(2)
    out = np.empty((s["n"], 2))

    def rhs(_t: float, state: np.ndarray, force: np.ndarray) -> np.ndarray:
        v = state[2:]
        stick = np.abs(v) <= s["alpha"]
        friction = np.where(stick, np.clip(force, -s["fs"][1], s["fs"][0]), _slip(v, s))
        return np.concatenate([v, (force - friction) / s["mass"]])

    for k in range(s["n"]):
        out[k] = y[:2]
        u_next = servo(k, y[:2], y[2:])
        y = solve_ivp(rhs, (0.0, s["dt"]), y, args=(u,), rtol=1e-8, atol=1e-12).y[:, -1]
        u = u_next
    return out

"""Independent implementations and closed forms that the simulated loop must agree with.

* A loop written from scratch in numpy (plant, converters, cascade with its hold, network; no xytable
  kernel) follows the same path as both engines, to rounding.
* The position loop's following error on a circle is the linear cascade's, R |E(jw)|.
"""

import math

import numpy as np
import pytest

import xytable
from xytable.bench.peers import numpy_euler
from xytable.control.nn_weights import load_weights
from xytable.physics.params import Params

FRICTIONLESS = {k: 1e-9 for k in ("static_pos_n", "static_neg_n", "drop_pos_n", "drop_neg_n", "alpha_m_s")}


@pytest.mark.parametrize("engine", ["fast", "python"])
def test_an_independent_numpy_loop_follows_the_same_path(engine):
    params, weights = Params(), load_weights()
    ours = xytable.run("circle", compensator="nn", duration_s=2.0, engine=engine, metrics=False).trace.pos
    theirs = numpy_euler(params, weights, 2.0)
    assert np.max(np.abs(ours - theirs)) < 1e-9  # rounding: the same arithmetic in another order


def cascade_error_gain(w: float, p: Params) -> float:
    """|E/X_ref| at w for the linear cascade: P position loop around the PI velocity loop with 1.5 samples of delay."""
    c, s = p.controller, 1j * w
    loop = (c.kv_rad_s / s) * (1 + 1 / (s * c.ti_s)) * np.exp(-1.5 * c.sample_s * s)
    inner = loop / (1 + loop)
    return abs(s / (s + c.kp_per_s * inner))


@pytest.mark.parametrize(("radius_m", "frequency_hz"), [(0.02, 1.0), (0.1, 0.5)])
def test_following_error_on_a_circle_matches_the_linear_cascade(radius_m, frequency_hz):
    """With ideal sensors and no friction the error x_ref - x is E(jw) x_ref: a circle of radius R |E(jw)|.

    The first-order reading Rw / sqrt(w^2 + Kp^2), which treats the velocity loop as ideal, is 1.4% high
    at 1 Hz (14.46 against 14.27 mm on R = 20 mm) and 0.7% at 0.5 Hz: the PI loop's own dynamics are
    not negligible there, so it is checked to 2% and the full cascade to 0.2%.
    """
    p = Params().with_changes(controller={"sensors": "ideal"}, friction=FRICTIONLESS)
    r = xytable.run("circle", params=p, radius_m=radius_m, frequency_hz=frequency_hz)
    w, kp = 2 * math.pi * frequency_hz, p.controller.kp_per_s
    steady = r.trace.t >= 1.0 / frequency_hz
    rms = float(np.sqrt(np.mean(np.sum((r.trace.ref[steady] - r.trace.pos[steady]) ** 2, axis=1))))
    assert rms == pytest.approx(radius_m * cascade_error_gain(w, p), rel=0.002)
    assert rms == pytest.approx(radius_m * w / math.hypot(w, kp), rel=0.02)

"""What a learner learned is an output: by name at the end (metrics.json), and once per period (trace.npz)."""

import dataclasses
import json

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import xytable
from xytable.control import repetitive
from xytable.control.feedforward import FEEDFORWARD_ADAPTIVE, THETA
from xytable.engine.trace import Trace
from xytable.physics.params import Params

ENCODER = Params().with_changes(controller={"sensors": "encoder"})
CIRCLE = {"radius_m": 0.05, "frequency_hz": 1.0}  # a 1 s period: 5 s hold a settled one after the run-in


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
def test_a_run_sampled_period_by_period_is_the_whole_run_bit_for_bit(plant):
    """The same law with and without its reports: one runs whole, the other one period at a time."""
    silent = dataclasses.replace(FEEDFORWARD_ADAPTIVE, reports=None)
    a, b = (
        xytable.run("circle", compensator=law, plant=plant, duration_s=2.5, metrics=False, **CIRCLE)
        for law in (FEEDFORWARD_ADAPTIVE, silent)
    )
    for name, array in a.trace.as_dict().items():
        assert_array_equal(array, b.trace.as_dict()[name], err_msg=name)
    assert_array_equal(a.compensator_states[0], b.compensator_states[0])
    assert b.learned_per_period is None and b.learned == {}
    assert a.learned_per_period["t_s"].tolist() == [1.0, 2.0]  # each whole period; not the 0.5 s after


def test_theta_is_reported_by_name_at_the_end_and_at_each_period():
    r = xytable.run("circle", compensator="feedforward-adaptive", plant="analytic", duration_s=5.0, **CIRCLE)
    theta = r.metrics["learned"]["theta"]
    assert theta == {"x": r.compensator_states[0][THETA], "y": r.compensator_states[1][THETA]}
    samples = r.learned_per_period
    assert samples["t_s"].tolist() == [1.0, 2.0, 3.0, 4.0, 5.0] and samples["theta"].shape == (5, 2)
    assert samples["theta"][-1].tolist() == [theta["x"], theta["y"]]  # the last boundary is the run's end
    assert 0.9 < theta["x"] < 1.1 and 0.9 < theta["y"] < 1.1  # Table 1's friction on the nominal curve


def test_the_repetitive_buffer_rms_is_the_rms_of_its_output_over_the_last_period():
    """Each slot is written once per period, just before it is output: the last period's u_c is the buffer."""
    r = xytable.run("circle", compensator="repetitive", plant="analytic", duration_s=5.0, params=ENCODER, **CIRCLE)
    n = round(1.0 / r.params.controller.sample_s)
    u = r.trace.u_c_n[-n:]
    rms = np.sqrt(np.mean(u * u, axis=0))
    got = r.metrics["learned"]["buffer_rms_n"]
    assert [got["x"], got["y"]] == pytest.approx(rms.tolist(), rel=1e-12)
    assert rms.min() > 0.5  # it has learned the friction, N
    assert r.learned_per_period["buffer_rms_n"].shape == (5, 2)


@pytest.mark.parametrize(
    ("compensator", "name"), [("nn-online", "weight_change_rel"), ("reversal-pulse-learn", "pulse_height_n")]
)
def test_what_a_learner_learns_moves_with_an_encoder_and_not_where_it_is_held(compensator, name):
    """With the paper's sensors these two learn nothing (too coarse a code); with an encoder they move."""
    runs = {
        sensors: xytable.run(
            "circle",
            compensator=compensator,
            plant="analytic",
            duration_s=5.0,
            params=Params().with_changes(controller={"sensors": sensors}),
            **CIRCLE,
        )
        for sensors in ("paper", "encoder")
    }
    held, moved = (runs[s].metrics["learned"][name] for s in ("paper", "encoder"))
    law = runs["paper"].compensator_laws[0]
    start = law.params.amplitude_n if name == "pulse_height_n" else 0.0
    assert held == {"x": start, "y": start}
    assert abs(moved["x"] - start) > 1e-3 and abs(moved["y"] - start) > 1e-3


def test_a_sum_reports_each_part_and_a_plain_law_reports_nothing(tmp_path):
    r = xytable.run("circle", compensator="feedforward-adaptive+repetitive", plant="analytic", duration_s=5.0, **CIRCLE)
    assert set(r.metrics["learned"]) == {"theta", "buffer_rms_n"}
    assert r.metrics["learned"]["theta"]["x"] == r.compensator_states[0][THETA]
    xytable.save_run(r, tmp_path / "sum", figures=False)
    with np.load(tmp_path / "sum" / "trace.npz") as npz:
        assert npz["learned_t_s"].tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]
        assert_array_equal(npz["learned_theta"], r.learned_per_period["theta"])
    Trace.load(tmp_path / "sum" / "trace.npz")  # the trace reads as before
    assert json.loads((tmp_path / "sum" / "metrics.json").read_text())["learned"] == r.metrics["learned"]
    plain = xytable.run("circle", compensator="feedforward", plant="analytic", duration_s=5.0, **CIRCLE)
    assert "learned" not in plain.metrics and plain.learned_per_period is None
    assert repetitive.REPETITIVE.learned(np.zeros(repetitive.BUFFER + 4)) == {"buffer_rms_n": 0.0}

"""The compliant table's loop: its plant's mode against the closed form, its closed-loop poles against
python-control's own interconnection, and the stability check that blames the mode."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest

import xytable
from xytable.analysis import loop
from xytable.analysis.loop_drive import analyse_drive, closed_matrix, drive_loop, zoh
from xytable.cli import main
from xytable.physics.drive import AxisDrive, axis_drives, drive
from xytable.sim.scenario_checks import ScenarioError


def plant(mech: AxisDrive, sample_s: float) -> Any:  # python-control's system of the plant, for the checks below
    """Force ``u`` (N, screw units) to the motor's velocity ``v``, the motor's position ``xm`` and the
    carriage's ``xc``: the two masses on the spring and damper, sampled by a zero-order hold."""
    ad, bd = zoh(mech, sample_s)
    cc = np.array([[0.0, 1, 0, 0], [1.0, 0, 0, 0], [0.0, 0, 1, 0]])
    return loop._control().ss(ad, bd, cc, np.zeros((3, 1)), sample_s, inputs="u", outputs=["v", "xm", "xc"])


ENCODER = xytable.Params().with_changes(controller={"sensors": "encoder"})


@pytest.mark.parametrize("axis", [0, 1])
def test_the_sampled_plant_rings_and_holds_where_the_closed_forms_say(axis: int) -> None:
    """The sampled plant's complex poles are exp(s T) of the continuous mode's: |ln z| / T is
    sqrt(k (1/m1 + 1/m2)) to 1e-9.  |v1 / F| dips near sqrt(k / m2), the carriage on the screw with the motor
    held (within 2%: the hold's zeros are not the continuous ones mapped), and peaks near the mode."""
    mech = axis_drives(xytable.Params(), drive("preloaded"))[axis]
    ct = loop._control()
    sys = plant(mech, 250e-6)
    poles = np.linalg.eigvals(sys.A)
    ringing = poles[np.abs(poles.imag) > 1e-6]
    assert np.abs(np.log(ringing)) / 250e-6 == pytest.approx(2 * math.pi * mech.mode_hz, rel=1e-9)
    p_v = ct.ss2tf(sys["v", "u"])
    res, anti = mech.mode_hz, math.sqrt(mech.stiffness_n_per_m / mech.carriage_mass_kg) / (2 * math.pi)
    hz = np.linspace(0.8 * anti, min(1.2 * res, 1990.0), 20001)
    mag = np.abs(loop.frequency_response(p_v, 2 * math.pi * hz))
    assert hz[np.argmin(mag)] == pytest.approx(anti, rel=0.02)
    assert hz[np.argmax(mag)] == pytest.approx(res, rel=0.02)


@pytest.mark.parametrize("feedback", ["semi-closed", "closed"])
@pytest.mark.parametrize("kv", [40.0, 900.0, 1500.0, 2500.0])
def test_the_closed_loop_matrix_is_python_controls_interconnection(feedback: str, kv: float) -> None:
    """The scenario check's hand-built 7-state matrix against python-control's interconnect of the same
    blocks: the same poles (the largest to 1e-9)."""
    ct = loop._control()
    params = ENCODER.with_changes(controller={"kv_rad_s": kv})
    c, m = params.controller, params.axis_mass_kg[0]
    mech = axis_drives(params, drive("preloaded"))[0]
    t, a = c.sample_s, c.velocity_filter_alpha
    read = "xm" if feedback == "semi-closed" else "xc"
    blocks = [
        plant(mech, t),
        ct.tf2ss(ct.tf([1.0], [1.0, 0.0], t), inputs="w", outputs="u", name="delay"),
        ct.tf2ss(ct.tf([a, 0.0], [1.0, a - 1.0], t), inputs="v", outputs="vf", name="filter"),
        ct.tf2ss(ct.tf([m * kv * (1 + t / c.ti_s), -m * kv], [1.0, -1.0], t), inputs="e", outputs="w", name="pi"),
        ct.summing_junction(["vr", "-vf"], "e", name="v_err", dt=t),
        ct.summing_junction(["x_ref", f"-{read}"], "x_err", name="x_err", dt=t),
        ct.tf2ss(ct.tf([c.kp_per_s], [1.0], t), inputs="x_err", outputs="vr", name="kp"),
    ]
    sys = ct.interconnect(blocks, inplist="x_ref", outlist=read, dt=t, check_unused=False)
    theirs = np.max(np.abs(np.linalg.eigvals(sys.A)))
    mine = np.max(np.abs(np.linalg.eigvals(closed_matrix(params, 0, mech, feedback))))
    assert mine == pytest.approx(theirs, abs=1e-9)


def test_a_gain_that_excites_the_mode_is_refused_by_name() -> None:
    """Kv 2000 rad/s with the encoder: stable on the rigid table (largest pole 0.9985), not on the compliant
    one's X axis (1.024): the refusal names the mode and the key."""
    keys = {"controller.kv_rad_s": 2000.0, "controller.sensors": "encoder"}
    xytable.Scenario.from_names("circle", plant="analytic", **keys)  # accepted
    with pytest.raises(ScenarioError, match="excites the screw's axial mode at 951 Hz on X") as info:
        xytable.Scenario.from_names("circle", plant="compliant", **keys)
    assert info.value.key == "controller.kv_rad_s"
    report = analyse_drive(ENCODER.with_changes(controller={"kv_rad_s": 2000.0}))["axes"]
    assert not report["x"]["stable"] and report["y"]["stable"]


def test_at_table_1s_gains_the_mode_costs_the_velocity_loop_gain_margin() -> None:
    """Default gains: stable, with the X velocity loop 13 dB nearer 0 dB at the mode than the rigid loop."""
    report = analyse_drive(xytable.Params())["axes"]
    x = report["x"]
    assert x["stable"] and x["velocity_loop_gain_at_resonance_db"] > x["rigid_velocity_loop_gain_at_resonance_db"] + 10
    assert (
        x["velocity_loop"]["gain_margin_db"]
        < loop.analyse(xytable.Params())["axes"]["x"]["velocity_loop"]["gain_margin_db"]
    )
    assert drive_loop(xytable.Params(), 1).antiresonance_hz == pytest.approx(1494.12, abs=0.01)


@pytest.mark.parametrize("feedback", ["semi-closed", "closed"])
def test_far_below_the_mode_the_loops_are_the_rigid_ones(feedback: str) -> None:
    """The position loop crosses over at 6.2 rad/s, three decades below the mode: its crossover and phase
    margin are the rigid table's (1%, 1 degree), and so are the velocity loop's."""
    params = xytable.Params()
    rigid = loop.analyse(params)["axes"]
    for name, a in analyse_drive(params, "preloaded", feedback)["axes"].items():
        for which in ("position_loop", "velocity_loop"):
            mine, theirs = a[which], rigid[name][which]
            assert mine["crossover_rad_s"] == pytest.approx(theirs["crossover_rad_s"], rel=0.01), (name, which)
            assert mine["phase_margin_deg"] == pytest.approx(theirs["phase_margin_deg"], abs=1.0), (name, which)


def test_the_loop_command_shows_the_mode(tmp_path) -> None:
    out = tmp_path / "loop"
    assert main(["loop", "--plant", "compliant", "--feedback", "closed", "--out", str(out)]) == 0
    doc = json.loads((out / "loop.json").read_text())
    assert doc["compliant"]["feedback"] == "closed"
    assert doc["compliant"]["axes"]["x"]["resonance_hz"] == pytest.approx(951.08, abs=0.01)
    assert main(["loop", "--drive", "backlash-5um", "--out", str(tmp_path / "rigid")]) == 2
    assert not (tmp_path / "rigid").exists()

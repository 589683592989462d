"""The compliant table in the closed loop: MuJoCo against its twin, the engines against each other, the keys."""

from __future__ import annotations

import json

import numpy as np
import pytest

import xytable
from xytable.cli import main
from xytable.engine.compliant_plants import MOTOR_SHARE, CompliantTwin, split
from xytable.physics.karnopp import KARNOPP
from xytable.sim.scenario_checks import ScenarioError

# Held-out scenarios: paths, sizes, sensors, friction laws, drives and feedbacks no other test combines.
HELD_OUT = [
    dict(path="circle", radius_m=0.037, frequency_hz=0.8, drive="backlash-5um", feedback="semi-closed"),
    dict(path="square", compensator="nn", drive="backlash-10um", feedback="closed", sensors="encoder"),
    dict(path="eight", friction="lugre", drive="preloaded", feedback="closed", compensator="feedforward"),
    dict(path="steps", drive="backlash-3um", feedback="semi-closed", sensors="ideal", motor_share=0.6),
    dict(path="diamond", drive="backlash-7um", feedback="closed", friction_motor="lugre", compensator="dob"),
]


def _run(plant: str, case: dict, **kw: object) -> xytable.RunResult:
    case = dict(case)
    path = case.pop("path")
    sensors = case.pop("sensors", "paper")
    return xytable.run(
        path, plant=plant, duration_s=0.6, metrics=False, **{"controller.sensors": sensors}, **case, **kw
    )


@pytest.mark.parametrize("case", HELD_OUT, ids=[c["path"] for c in HELD_OUT])
def test_the_twin_follows_mujoco_in_the_closed_loop(case: dict) -> None:
    """Carriage and rotor, every sample, within 1e-12 m (in practice to the bit): the twin repeats MuJoCo's
    tendon and integrator, and both run the one step."""
    mj = _run("compliant", case)
    twin = _run("compliant-analytic", case)
    assert mj.drive is not None and twin.drive is not None
    assert np.all(np.isfinite(mj.trace.pos_m))
    assert np.abs(mj.trace.pos_m - twin.trace.pos_m).max() <= 1e-12
    assert np.abs(mj.drive.motor_pos_m - twin.drive.motor_pos_m).max() <= 1e-12
    assert np.abs(mj.trace.u_r_n - twin.trace.u_r_n).max() <= 1e-9
    # the screw is loaded: the rotor and the carriage are not one body
    assert np.abs(mj.drive.motor_pos_m - mj.trace.pos_m).max() > 1e-9


def test_the_engines_agree_on_the_compliant_table() -> None:
    case = HELD_OUT[0]
    fast = _run("compliant", case, engine="fast")
    slow = _run("compliant", case, engine="python")
    assert (fast.engine, slow.engine) == ("fast", "python")
    assert np.array_equal(fast.trace.pos_m, slow.trace.pos_m)
    assert np.array_equal(fast.drive.screw_force_n, slow.drive.screw_force_n)


def test_semi_closed_reads_the_motor_and_closed_reads_the_carriage() -> None:
    """The position the loop read is the motor's (semi-closed) or the carriage's (closed), within half the
    encoder's 19 nm count; the other body is off it by the play and the screw's stretch, never more."""
    common = dict(drive="backlash-20um", duration_s=1.0, metrics=False, **{"controller.sensors": "encoder"})
    code = xytable.Params().with_changes(controller={"sensors": "encoder"}).controller.position_code_m(0.020)
    for feedback, read in (("semi-closed", "motor"), ("closed", "carriage")):
        r = xytable.run("circle", plant="compliant-analytic", feedback=feedback, **common)
        pos = {"motor": r.drive.motor_pos_m, "carriage": r.trace.pos_m}
        assert np.abs(r.trace.pos_meas_m - pos[read]).max() <= code / 2 * (1 + 1e-9), feedback
        other = pos["carriage" if read == "motor" else "motor"]
        assert np.abs(r.trace.pos_meas_m - other).max() > 100 * code, feedback
        gap = np.abs(pos["motor"] - pos["carriage"])
        stretch = np.abs(r.drive.screw_force_n) / r.drive_options["stiffness_n_per_m"][0]
        # half the play and the stretch (the recorded force has the damper's part too: 0.1 um of room)
        assert np.all(gap <= 10e-6 + stretch + 1e-7) and gap.max() > 9e-6


def test_the_split_keeps_the_rigid_tables_levels() -> None:
    guide, motor = split(KARNOPP, MOTOR_SHARE)
    for name in KARNOPP.levels:
        total = getattr(guide.params, name) + getattr(motor.params, name)
        assert total == pytest.approx(getattr(KARNOPP.params, name))


def test_the_drive_is_in_the_metrics_and_the_trace(tmp_path) -> None:
    out = tmp_path / "run"
    argv = ["run", "circle", "--plant", "compliant-analytic", "--drive", "backlash-4um", "--feedback", "closed"]
    assert main([*argv, "--duration", "5.2", "--out", str(out)]) == 0
    drive = json.loads((out / "metrics.json").read_text())["drive"]
    assert (drive["drive"], drive["feedback"], drive["backlash_m"]) == ("backlash-4um", "closed", 4e-6)
    assert drive["mode_hz"] == pytest.approx([951.08, 1546.87], abs=0.01)
    with np.load(out / "trace.npz") as trace:
        assert trace["motor_pos_m"].shape == trace["pos_m"].shape == (20800, 2)
    assert 'drive = "backlash-4um"' in (out / "scenario.toml").read_text()


@pytest.mark.parametrize(
    ("names", "key", "message"),
    [
        (dict(plant="compliant", drive="loose"), "plant.drive", "unknown drive 'loose'"),
        (dict(plant="compliant", drive="backlash--3um"), "plant.drive", "backlash-<n>um"),
        (dict(plant="compliant", feedback="open"), "plant.feedback", "semi-closed, closed"),
        (dict(plant="compliant", motor_share=1.5), "plant.motor_share", "0..1"),
        (dict(plant="mujoco", drive="backlash-5um"), "plant.drive", "applies to the compliant plants"),
        (dict(plant="analytic", feedback="closed"), "plant.feedback", "applies to the compliant plants"),
        (dict(plant="compliant", friction_motor="stiction"), "plant.friction_motor", "unknown friction law 'stiction'"),
        (dict(plant="mujoco", friction_motor="lugre"), "plant.friction_motor", "applies to the compliant plants"),
        (dict(plant="compliant", friction="mujoco-lugre"), "plant.friction", "computed by MuJoCo"),
        (dict(plant="compliant", friction_motor="frictionloss"), "plant.friction_motor", "computed by MuJoCo"),
    ],
)
def test_bad_drive_keys_are_named_before_anything_runs(names: dict, key: str, message: str) -> None:
    with pytest.raises(ScenarioError, match=message) as info:
        xytable.Scenario.from_names("circle", **names)
    assert info.value.key == key


def test_the_cli_refuses_a_bad_drive_with_status_2(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    assert main(["run", "circle", "--plant", "compliant", "--drive", "loose", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--drive loose: unknown drive 'loose'" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_a_plant_object_brings_its_drive_and_refuses_another() -> None:
    plant = CompliantTwin(xytable.Params(), drive_name="backlash-4um", feedback="closed")
    s = xytable.Scenario.from_names("circle", plant=plant)
    assert (s.drive, s.feedback, s.motor_share, s.friction_motor) == ("backlash-4um", "closed", 0.3, "")
    with pytest.raises(ScenarioError, match=r"plant\.drive: is 'preloaded', but the plant object was made with"):
        xytable.Scenario.from_names("circle", plant=plant, drive="preloaded")


def test_the_motor_side_runs_its_own_law() -> None:
    """A frictionless motor side gives no motor friction at all; LuGre there gives friction the split Karnopp
    does not; the guideways keep the plant's law (Karnopp: no state in the trace)."""
    runs = {
        law: xytable.run("circle", plant="compliant-analytic", friction_motor=law, duration_s=0.5, metrics=False)
        for law in ("frictionless", "lugre", "")
    }
    assert runs["lugre"].drive_options["friction_motor"] == "lugre"
    assert runs[""].drive_options["friction_motor"] is None
    assert np.all(runs["frictionless"].drive.motor_friction_n == 0.0)
    assert np.abs(runs["lugre"].drive.motor_friction_n - runs[""].drive.motor_friction_n).max() > 0.1
    for r in runs.values():
        assert np.all(np.isnan(r.trace.friction_state))  # the trace's friction state is the guideway's


def test_the_circular_test_runs_on_the_compliant_table(tmp_path) -> None:
    out = tmp_path / "ct"
    argv = ["circular-test", "--plant", "compliant", "--drive", "backlash-3um", "--feedback", "closed"]
    assert main([*argv, "--radius", "0.02", "--feed", "0.1", "--out", str(out), "--quiet"]) == 0
    conditions = json.loads((out / "report.json").read_text())["conditions"]
    assert conditions["plant"] == "compliant"
    assert (conditions["drive"]["drive"], conditions["drive"]["feedback"]) == ("backlash-3um", "closed")
    assert main(["circular-test", "--drive", "backlash-3um", "--out", str(tmp_path / "rigid")]) == 2


@pytest.mark.parametrize("fmt", ["npz", "csv", "parquet"])
def test_every_trace_format_keeps_the_motor_side(tmp_path, fmt: str) -> None:
    out = tmp_path / fmt
    argv = ["run", "circle", "--plant", "compliant-analytic", "--drive", "backlash-6um", "--duration", "5.2"]
    assert main([*argv, "--format", fmt, "--out", str(out)]) == 0
    saved = xytable.load_run(out)
    assert saved.drive is not None and saved.trace is not None
    assert saved.drive.motor_pos_m.shape == saved.trace.pos_m.shape == (20800, 2)
    play = saved.drive.motor_pos_m - saved.trace.pos_m
    assert 2.9e-6 < np.abs(play).max() < 3.5e-6  # half the 6 um play, and the screw's stretch
    rigid = tmp_path / f"rigid-{fmt}"
    assert (
        main(["run", "circle", "--plant", "analytic", "--duration", "5.2", "--format", fmt, "--out", str(rigid)]) == 0
    )
    assert xytable.load_run(rigid).drive is None

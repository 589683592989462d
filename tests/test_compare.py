"""The compensators against the sensors' floor: the issue's targets on a small grid, and the command.

Grid: the four circles of the issue (0.10 m at 0.5 Hz, 0.15 m at 0.2 Hz,
0.05 m at 0.1 Hz, 0.02 m at 1 Hz), both sensor models, the Karnopp, LuGre
and drift plants.  The best compensator that is not an oracle is picked per
circle, as the target says.
"""

import json

import pytest

from xytable.cli import main
from xytable.report.compare import Setting, compare, target_lines
from xytable.report.robustness import CASES

CIRCLES = [(0.10, 0.5), (0.15, 0.2), (0.05, 0.1), (0.02, 1.0)]
CANDIDATES = {
    "paper": ["feedforward", "feedforward-adaptive"],
    "encoder": ["feedforward", "feedforward+dob"],
}
PLANTS = {c.name: c for c in CASES if c.name in ("karnopp", "lugre", "drift")}


@pytest.mark.parametrize("plant", list(PLANTS))
@pytest.mark.parametrize("sensors", ["paper", "encoder"])
@pytest.mark.parametrize(("radius_m", "frequency_hz"), CIRCLES)
def test_the_best_compensator_reaches_the_floor(plant, sensors, radius_m, frequency_hz):
    case = PLANTS[plant]
    setting = Setting(path="circle", path_params={"radius_m": radius_m, "frequency_hz": frequency_hz},
                      sensors=sensors, friction=case.friction, variation=case.variation)  # fmt: skip
    doc = compare(["none", "nn", *CANDIDATES[sensors]], setting)
    assert set(doc["targets"]) == {"G", "spike"}
    failed = [line for line in target_lines(doc) if "does NOT hold" in line]
    assert failed == []


@pytest.mark.parametrize("plant", list(PLANTS))
def test_nn_online_from_scratch_reaches_the_offline_network_with_an_encoder(plant):
    """20 revolutions of the default circle, encoder: within 1.2x of the offline network's G by revolution 20 (and
    still there at the end) on the paper's plant; better than it at the end on LuGre and drift (measured: 15.5
    against 16.3 um from revolution 3; 88 against 118; 14 against 51)."""
    case = PLANTS[plant]
    setting = Setting(sensors="encoder", friction=case.friction, variation=case.variation, duration_s=40.0)
    doc = compare(["none", "nn", "nn-online"], setting)
    target = doc["targets"]["nn-online"]
    assert target["holds"], target_lines(doc)
    if plant == "karnopp":
        assert target["reached_revolution"] <= 20 and target["final_m"] <= 1.2 * target["offline_m"]
    else:
        assert target["final_m"] < target["offline_m"]


@pytest.mark.parametrize(("radius_m", "frequency_hz"), [(0.02, 1.0), (0.12, 0.9)])
def test_nn_online_reaches_the_offline_network_on_circles_nobody_tuned_for(radius_m, frequency_hz):
    """Beyond the default circle: over 20 revolutions, encoder, it ends within 1.2x of the offline network's G
    (measured: 23.8 against 35.2 um, and 26.7 against 39.4 um)."""
    setting = Setting(path_params={"radius_m": radius_m, "frequency_hz": frequency_hz}, sensors="encoder",
                      duration_s=20 / frequency_hz)  # fmt: skip
    doc = compare(["none", "nn", "nn-online"], setting)
    by = {r["compensator"]: r for r in doc["rows"]}
    assert by["nn-online"]["G_per_revolution_m"][-1] <= 1.2 * by["nn"]["G_m"]


def test_steps_settle_at_least_half_better_on_paper_sensors_and_at_the_floor_on_an_encoder():
    """Paper sensors: the network cuts the settling error 54%.  Encoder: friction is not what is left.

    The steps' settling error is the loop's own slow approach (Kp = 6/s): on
    the frictionless plant it is 168.8 um against 179.2 um with friction, so
    no friction compensator can cut it by more than 6%; the best one reaches
    that floor.  The 50% target is one physics forbids here.
    """
    paper = compare(["none", "nn", "feedforward"], Setting(path="steps", sensors="paper"))
    assert paper["targets"]["settle"]["holds"], target_lines(paper)
    enc = compare(["none", "nn", "feedforward", "feedforward+dob"], Setting(path="steps", sensors="encoder"))
    by = {r["compensator"]: r["settle_m"] for r in enc["rows"]}
    assert by["floor"] > 0.9 * by["none"]  # what friction adds is under 10% of the error
    assert by["feedforward+dob"] <= 1.001 * by["floor"]  # and the best compensator removes it
    assert not enc["targets"]["settle"]["holds"]


def test_the_floor_is_the_frictionless_plant_and_closures_are_measured_against_it():
    doc = compare(["none", "feedforward"], Setting())
    by = {r["compensator"]: r for r in doc["rows"]}
    assert by["floor"]["closure_G_m"] == pytest.approx(1.0) and by["none"]["closure_G_m"] == 0.0
    g = by["feedforward"]
    assert g["closure_G_m"] == pytest.approx((by["none"]["G_m"] - g["G_m"]) / (by["none"]["G_m"] - by["floor"]["G_m"]))


def test_compare_writes_its_table_figures_and_verdicts(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "--compensator", "none,feedforward,feedforward-adaptive", "--duration", "8",
            "--feed-sweep", "0.1,0.3", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    names = {p.name for p in out.iterdir()}
    assert {"compare.json", "compare.md", "bars.png", "polar.png", "learning.png", "feed_sweep.png"} <= names
    doc = json.loads((out / "compare.json").read_text())
    assert [r["compensator"] for r in doc["rows"]] == ["none", "feedforward", "feedforward-adaptive", "floor"]
    assert len(doc["rows"][2]["G_per_revolution_m"]) == 4
    printed = capsys.readouterr().out
    assert "target G" in printed and "target spike" in printed


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["compare", "--compensator", "none,teflon"], "choose one of none, model, nn"),
        (["compare", "--compensator", "feedforward+teflon"], "teflon"),
        (["compare", "--sensors", "laser"], "paper, encoder, ideal"),
        (["run", "circle", "--compensator", "teflon"], "teflon"),
        (["compare", "--path", "steps", "--feed-sweep", "0.1"], "circle"),
        (["compare", "--feed-sweep", "-1"], "feed-sweep"),
        (["compare", "--feed-sweep", "0.1,1e6"], "--feed-sweep 1e+06 m/s"),
    ],
)
def test_unknown_names_are_refused_with_the_valid_ones(tmp_path, capsys, argv, named):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main([*argv, "--out", str(out)]))
    assert exc.value.code == 2 and named in capsys.readouterr().err
    assert not out.exists()

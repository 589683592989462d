"""The compensators on a grid of circles and plants, measured by ``compare`` and judged here.

The thresholds are this file's.  Grid: circles of 0.02-0.14 m at feeds of 0.1-0.74 m/s (v^2/R <= 4 m/s^2,
the 0.09 m at 0.25 Hz and 0.02 m at 1 Hz cases among them) on the Karnopp, LuGre and drift plants, the paper's
gains without velocity feedforward, on the analytic twin.  With the paper's sensors each row is an ensemble of
8 seeded repeats (the default), with an encoder one run (the loop is not chaotic).

Recommended: ``feedforward-adaptive`` with the paper's sensors, ``feedforward+dob`` with an encoder.
"""

import json
import math

import pytest

from xytable.cli import main
from xytable.report.compare import REFERENCE, compare, markdown, scenario
from xytable.report.robustness import CASES

PLANTS = {c.name: c for c in CASES if c.name in ("karnopp", "lugre", "drift")}
# (radius m, feed m/s): 0.02 m at 1 Hz is 0.126 m/s, 0.09 m at 0.25 Hz is 0.141 m/s
CIRCLES = [(0.02, 0.126), (0.09, 0.141), (0.02, 0.28), (0.1, 0.314), (0.09, 0.6), (0.14, 0.74)]
PAPER, ENCODER = "feedforward-adaptive", "feedforward+dob"


def setting(radius_m, feed_m_s, plant, sensors, **kw):
    case = PLANTS[plant]
    hz = feed_m_s / (2 * math.pi * radius_m)
    return scenario(sensors=sensors, plant="analytic", radius_m=radius_m, frequency_hz=hz, **kw).replace(**case.changes)


def rows(doc):
    return {r["compensator"]: r for r in doc["rows"]}


@pytest.mark.parametrize("plant", list(PLANTS))
@pytest.mark.parametrize(("radius_m", "feed_m_s"), CIRCLES)
def test_with_an_encoder_the_recommended_set_cuts_g_and_the_spike_by_80_percent(radius_m, feed_m_s, plant):
    """Measured: cuts of 89-100% on every circle of a 10-circle grid and every plant; LuGre is the hardest."""
    doc = compare(["none", ENCODER], setting(radius_m, feed_m_s, plant, "encoder"))
    r = rows(doc)[ENCODER]
    assert doc["setting"]["repeats"] == 1
    assert r["G_ratio"] <= 0.2 and r["spike_ratio"] <= 0.2, markdown(doc)


@pytest.mark.parametrize("plant", list(PLANTS))
@pytest.mark.parametrize(("radius_m", "feed_m_s"), CIRCLES)
def test_with_the_paper_sensors_the_recommended_set_does_no_more_harm_than_removing_friction(radius_m, feed_m_s, plant):
    """Never worse than none by more than 5% (upper 95% bound), except where the frictionless loop itself
    is worse than none: with 12-bit sensors friction damps the quantized loop's hunting, and a compensator
    that removes friction brings the hunting back.  There it stays within 10% of the frictionless reference's
    own ratio (measured on 0.09 m at 0.141 m/s, upper bounds: 1.39-1.49 against the reference's 1.38-1.47)."""
    doc = compare(["none", PAPER], setting(radius_m, feed_m_s, plant, "paper"))
    r, ref = rows(doc)[PAPER], rows(doc)[REFERENCE]
    assert doc["setting"]["repeats"] == 8
    for short in ("G", "spike"):
        allowed = max(1.05, 1.1 * ref[f"{short}_ratio_hi"])
        assert r[f"{short}_ratio_hi"] <= allowed, markdown(doc)


# A finding: on the small slow circle with drift, the gap (56 um) is a third of the reference, and the 7 um the
# learnt level leaves with the 1 cm/s code is 13% of it (closure 86-87% at 5, 10 and 20 s: not learning time).
GAP_FINDINGS = {(0.02, 0.126, "drift"): 0.8}


@pytest.mark.parametrize("plant", ["karnopp", "drift"])
@pytest.mark.parametrize(("radius_m", "feed_m_s"), CIRCLES)
def test_with_the_paper_sensors_the_recommended_set_closes_the_gap_on_karnopp_and_drift(radius_m, feed_m_s, plant):
    """Where friction adds to what the loop does without it, feedforward-adaptive closes >= 90% of the G gap
    and >= 80% of the spike gap (measured 0.95-1.02 on Karnopp), but for the finding above."""
    doc = compare(["none", PAPER], setting(radius_m, feed_m_s, plant, "paper"))
    r = rows(doc)[PAPER]
    if doc["gaps"]["G"]["exists"]:
        assert r["closure_G"] >= GAP_FINDINGS.get((radius_m, feed_m_s, plant), 0.9), markdown(doc)
    if doc["gaps"]["spike"]["exists"]:
        assert r["closure_spike"] >= 0.8, markdown(doc)


def test_no_closure_where_friction_helps_the_quantized_loop():
    """0.09 m at 0.25 Hz with the paper's sensors: none (G 245-272 um) is below the frictionless reference
    (352 um), so there is no gap; no closure is computed or printed, and every friction compensator shows its
    ratio to none, above 1 (the old floor's closure was 90% and 189% here)."""
    for plant in ("karnopp", "lugre"):
        doc = compare(["none", "feedforward", PAPER, "nn", "dob"], setting(0.09, 0.141, plant, "paper"))
        assert not doc["gaps"]["G"]["exists"] and not doc["gaps"]["spike"]["exists"]
        assert all(r["closure_G"] is None and r["closure_spike"] is None for r in doc["rows"])
        table = markdown(doc)
        assert "%" not in table.split("\n\n")[0]  # no closure in the table
        for name in ("feedforward", PAPER, "nn", "dob"):
            assert rows(doc)[name]["G_ratio_lo"] > 1.0, table


@pytest.mark.parametrize(("radius_m", "feed_m_s"), [(0.09, 0.6), (0.14, 0.74)])
def test_finding_on_lugre_fast_circles_a_static_curve_leaves_the_bristles_lag(radius_m, feed_m_s):
    """A finding, not a target met: on LuGre at high feed the paper-sensor loop's gap closes only 70-85% with
    the recommended set, since the slip law has no presliding; with an encoder the disturbance observer takes
    the rest (feedforward+dob closes 92%), but with the 1 cm/s code the observer hunts."""
    doc = compare(["none", PAPER, ENCODER], setting(radius_m, feed_m_s, "lugre", "paper"))
    r = rows(doc)
    assert 0.6 <= r[PAPER]["closure_G"] < 0.9
    assert r[ENCODER]["closure_G"] < 0.9


LEARNERS = ["feedforward-adaptive", "nn-online", "reversal-pulse-learn", "repetitive"]
SLOW = [(0.05, 0.094), (0.1, 0.126), (0.02, 0.031), (0.12, 0.113)]  # where nn-online hit a limit cycle


@pytest.mark.parametrize(("radius_m", "feed_m_s"), SLOW)
def test_no_learner_drives_the_paper_sensor_loop_into_a_limit_cycle(radius_m, feed_m_s):
    """Every learner bounded by twice the nominal static friction: the runs finish (a limit cycle of
    saturation would raise), and nn-online, blind below the 1 cm/s code, adds nothing."""
    doc = compare(["none", *LEARNERS], setting(radius_m, feed_m_s, "karnopp", "paper", repeats=2))
    r = rows(doc)
    assert r["nn-online"]["G_m"] == r["none"]["G_m"]
    assert max(abs(float(x)) for res in doc["_ensembles"]["repetitive"] for x in res.trace.u_c.ravel()) <= 7.6


def test_compare_cli_writes_ensembles_references_and_gates_on_require(tmp_path, capsys):
    out = tmp_path / "c"
    argv = [
        "compare",
        "--compensator",
        "none,feedforward",
        "--plant",
        "analytic",
        "--repeats",
        "3",
        "--out",
        str(out),
        "--require",
        "G_ratio_hi<=0.9",
        "--require",
        "feedforward:closure_G>=0.5",
    ]
    assert main(argv) == 0
    doc = json.loads((out / "compare.json").read_text())
    assert doc["schema_version"] == 1 and len(doc["provenance"]["scenario_digest"]) == 24  # the rows' base
    by = rows(doc)
    assert set(by) == {"none", "feedforward", REFERENCE}
    assert by["feedforward"]["repeats"] == 3 and by["feedforward"]["G_ratio_hi"] < 0.9
    assert [r["failures"] for r in doc["required"]] == [[], []]
    text = capsys.readouterr().out
    assert "frictionless (reference)" in text and "require G_ratio_hi<=0.9: met" in text
    fail = [
        "compare",
        "--compensator",
        "none,feedforward",
        "--plant",
        "analytic",
        "--repeats",
        "2",
        "--out",
        str(tmp_path / "d"),
        "--require",
        "G_ratio<=0.01",
    ]
    assert main(fail) == 1
    assert "feedforward has G_ratio" in capsys.readouterr().err
    assert (tmp_path / "d" / "compare.json").exists()  # the measurements are written either way


def test_steps_settle_better_on_paper_sensors_and_friction_is_not_what_is_left_with_an_encoder():
    """Paper sensors: the network cuts the settling error by 42% (95%: 35-50%, over 8 grid offsets; one run
    without an offset read 54%).  Encoder: the steps' settling error is the loop's own slow approach
    (Kp = 6/s); on the frictionless plant it is within 10% of none's, so no friction compensator can cut it by
    50%: a target physics forbids here.  The best one reaches the reference (measured 168.8 against 179.2 um)."""
    paper = compare(["none", "nn"], scenario("steps", sensors="paper", plant="analytic"))
    assert "grid offset" in paper["setting"]["varied"] and "start phase" not in paper["setting"]["varied"]
    assert rows(paper)["nn"]["settle_ratio_hi"] <= 0.7
    enc = compare(["none", "feedforward+dob"], scenario("steps", sensors="encoder", plant="analytic"))
    by = rows(enc)
    assert by[REFERENCE]["settle_m"] > 0.9 * by["none"]["settle_m"]
    assert by["feedforward+dob"]["settle_m"] <= 1.001 * by[REFERENCE]["settle_m"]


@pytest.mark.parametrize("plant", list(PLANTS))
def test_nn_online_from_scratch_reaches_the_offline_network_with_an_encoder(plant):
    """20 revolutions of the default circle (18 whole ones after the 3.1 s run-in), encoder: within 1.2x of the
    offline network's G by then (and still there at the end) on the paper's plant; better than it at the end on
    LuGre and drift."""
    case = PLANTS[plant]
    doc = compare(
        ["none", "nn", "nn-online"],
        scenario(sensors="encoder", duration_s=40.0, plant="analytic").replace(**case.changes),
    )
    by = rows(doc)
    curve, offline = by["nn-online"]["G_per_revolution_m"], by["nn"]["G_m"]
    assert len(curve) == 18
    if plant == "karnopp":
        assert any(g <= 1.2 * offline for g in curve) and curve[-1] <= 1.2 * offline
    else:
        assert curve[-1] < offline


@pytest.mark.parametrize(("radius_m", "frequency_hz"), [(0.02, 1.0), (0.12, 0.9)])
def test_nn_online_reaches_the_offline_network_on_circles_nobody_tuned_for(radius_m, frequency_hz):
    """Beyond the default circle: over 20 revolutions, encoder, it ends within 1.2x of the offline network's G."""
    s = scenario(
        sensors="encoder", duration_s=20 / frequency_hz, plant="analytic", radius_m=radius_m, frequency_hz=frequency_hz
    )
    by = rows(compare(["none", "nn", "nn-online"], s))
    assert by["nn-online"]["G_per_revolution_m"][-1] <= 1.2 * by["nn"]["G_m"]


@pytest.mark.parametrize("plant", ["karnopp", "lugre"])
@pytest.mark.parametrize(("radius_m", "feed_m_s"), CIRCLES)
def test_with_the_paper_sensors_no_learner_does_more_harm_than_removing_friction(radius_m, feed_m_s, plant):
    """Each learner alone: G within 1.10 of none's (upper 95% bound), or within 10% of the frictionless
    reference's own ratio where that is above 1 (where friction damps the quantized loop, removing it is what
    harms; measured there: repetitive 1.17-1.34 against the reference's 1.29-1.44)."""
    doc = compare(["none", *LEARNERS], setting(radius_m, feed_m_s, plant, "paper"))
    by = rows(doc)
    allowed = max(1.10, 1.1 * by[REFERENCE]["G_ratio_hi"])
    for name in LEARNERS:
        assert by[name]["G_ratio_hi"] <= allowed, markdown(doc)

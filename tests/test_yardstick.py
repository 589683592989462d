"""The yardstick: metrics after the loop's run-in, ensembles with intervals, references instead of floors.

Thresholds are this file's own; the product reports measurements.  Runs use the analytic twin (equal to MuJoCo,
tests/test_plant.py) and the grid's circles (radius 0.02-0.15 m, feed 0.03-1 m/s, v^2/R <= 4 m/s^2).
"""

import math

import numpy as np
import pytest
from scipy import stats

import xytable
from xytable.analysis.spread import gap, ratio, summary
from xytable.batch import run_ensemble, variants
from xytable.paths import make_path
from xytable.physics.params import Params
from xytable.sim.run import run
from xytable.sim.run_in import run_in, shortest_duration_s
from xytable.sim.scenario import Scenario

ENCODER = Params().with_changes(controller={"sensors": "encoder"})


def circle(radius_m, feed_m_s):
    return {"radius_m": radius_m, "frequency_hz": feed_m_s / (2 * math.pi * radius_m)}


# fast and big, fast and small, slow; the first two were counted with their start-up before
FRICTIONLESS_GRID = [(0.15, 0.77), (0.02, 0.28), (0.02, 0.126), (0.09, 0.141), (0.05, 0.03)]


@pytest.mark.parametrize(("radius_m", "feed_m_s"), FRICTIONLESS_GRID)
def test_frictionless_encoder_circle_is_under_a_micrometre_and_does_not_depend_on_the_duration(radius_m, feed_m_s):
    """With the run-in derived from the loop, G on a frictionless table is the loop's steady state alone
    (measured 0.002-0.06 um); it was 9 um on 0.15 m at 0.8 Hz with one period of run-in."""
    kw = circle(radius_m, feed_m_s)
    shortest = shortest_duration_s(make_path("circle", **kw), ENCODER)
    g = [
        xytable.run(
            "circle", friction="frictionless", params=ENCODER, plant="analytic", duration_s=k * shortest, **kw
        ).metrics["circular_deviation_m"]
        for k in (2, 4)
    ]
    assert max(g) < 1e-6
    assert abs(g[1] - g[0]) <= max(0.02 * g[0], 0.05e-6)


def test_the_run_in_is_the_loop_s_settling_and_at_least_a_period():
    p = Params()
    slow, fast = make_path("circle", frequency_hz=0.1), make_path("circle", radius_m=0.02, frequency_hz=2.0)
    assert run_in(slow, p).s == pytest.approx(10.0)  # one period rules
    r = run_in(fast, p)
    assert r.s == pytest.approx(r.loop_settle_s, abs=250e-6) and r.s > 2 * fast.period_s  # the loop rules
    assert round(r.s / 250e-6) * 250e-6 == r.s  # on the sample grid
    # |z|^k from the start's following error down to 1 nm, checked against the sampled loop's own poles
    worst = max(
        np.max(np.abs(np.linalg.eigvals(_loop_matrix(c, m))))
        for c, m in zip(p.axis_controllers, p.axis_mass_kg, strict=True)
    )
    lag = 2 * math.pi * 0.02 * 2.0 / 6.0
    assert r.loop_settle_s == pytest.approx(math.log(1e-9 / lag) / math.log(worst) * 250e-6, rel=1e-9)
    assert run_in(make_path("steps"), p).s == 0.0  # per-step metrics have no run-in


def _loop_matrix(c, m):
    """The sampled cascade's state matrix, written again from the servo's equations (an independent copy)."""
    t, kp, kv, ti = c.sample_s, c.kp_per_s, c.kv_rad_s, c.ti_s
    # state [x, v, I, u_prev/M]: e = -kp x - v, I' = I + t e, u/M = kv (e + I'/ti), v' = v + t u_prev/M
    a = np.zeros((4, 4))
    e = np.array([-kp, -1.0, 0.0, 0.0])
    i_next = np.array([0.0, 0.0, 1.0, 0.0]) + t * e
    a[3] = kv * (e + i_next / ti)
    a[2] = i_next
    a[1] = [0.0, 1.0, 0.0, t]
    a[0] = a[1] * t + np.array([1.0, 0.0, 0.0, 0.0])
    return a


def test_a_run_too_short_for_one_settled_period_is_refused_naming_the_shortest():
    with pytest.raises(ValueError, match=r"duration 4 s is too short.*shortest duration that works is 5\.092 s"):
        xytable.run("circle", duration_s=4.0, plant="analytic")
    xytable.run("circle", duration_s=4.0, plant="analytic", metrics=False)  # no metrics, nothing to settle


def test_metrics_record_their_run_in_and_why():
    m = xytable.run("circle", plant="analytic").metrics
    assert m["run_in"]["s"] == pytest.approx(3.0915, abs=1e-4)
    assert "slowest closed-loop pole" in m["run_in"]["why"]
    assert m["evaluated_from_s"] >= m["run_in"]["s"] and m["contour_evaluated_from_s"] >= m["run_in"]["s"]
    assert m["steady"]["max_tracking_error_m"] <= m["max_tracking_error_m"]


# --- ensembles ---------------------------------------------------------------------------------------------


def test_one_repeat_is_the_run_itself_and_more_are_seeded_draws():
    assert variants(1) == [None]
    a, b = variants(8, seed=3), variants(8, seed=3)
    assert a == b and a != variants(8, seed=4)
    assert all(0 <= v[0] < 1 and all(0 <= o < 1 for o in v[1]) for v in a)
    spec = Scenario.from_names("circle", plant="analytic")
    e = run_ensemble(spec, 1)
    assert e.results[0].trace.pos.tobytes() == run(spec).trace.pos.tobytes()


def test_an_ensemble_varies_the_start_and_the_grid_and_reports_the_spread():
    e = run_ensemble(Scenario.from_names("circle", plant="analytic"), 4, seed=1)
    g = [r.metrics["circular_deviation_m"] for r in e.results]
    assert len(set(g)) == 4  # a chaotic loop: every start gives its own G
    s = e.summary()["circular_deviation_m"]
    lo, hi = stats.t.interval(0.95, 3, loc=np.mean(g), scale=stats.sem(g))
    assert (s["lo"], s["hi"]) == pytest.approx((lo, hi), rel=1e-12)
    starts = [r.trace.ref[0] for r in e.results]
    assert all(np.hypot(*p) == pytest.approx(0.1) for p in starts) and len({tuple(p) for p in starts}) == 4
    # the measured position sits on a grid offset by the draw: (x_meas / q + offset) is a whole number
    r, v = e.results[1], e.variants[1]
    codes = r.trace.pos_meas[:, 0] / 0.25e-3 + v[1][0]
    assert np.allclose(codes, np.round(codes), atol=1e-6)


def test_a_ratio_of_paired_ensembles_has_the_delta_method_interval():
    rng = np.random.default_rng(0)
    den = rng.normal(10.0, 1.0, 8)
    num = 0.5 * den + rng.normal(0.0, 0.2, 8)
    r = ratio(num, den)
    # independent check: the interval of mean(num) - R mean(den) = 0 (Fieller, first order)
    d = num - r["value"] * den
    half = stats.t.ppf(0.975, 7) * stats.sem(d) / np.mean(den)
    assert (r["lo"], r["hi"]) == pytest.approx((r["value"] - half, r["value"] + half), rel=1e-9)
    assert ratio([1.0], [2.0]) == {"value": 0.5, "lo": None, "hi": None}
    assert ratio([1.0, 2.0], [0.0, 0.0])["value"] is None  # no division by nothing


def test_a_gap_must_exceed_ten_percent_and_the_95_percent_half_interval():
    ref = summary([100.0, 102.0, 98.0, 100.0])
    assert gap(summary([150.0, 151.0, 149.0, 150.0]), ref)["exists"]
    assert not gap(summary([105.0, 106.0, 104.0, 105.0]), ref)["exists"]  # under 10%
    assert not gap(summary([80.0, 81.0, 79.0, 80.0]), ref)["exists"]  # negative
    assert not gap(summary([100.0, 160.0, 90.0, 150.0]), ref)["exists"]  # within noise


# --- feedforward-adaptive learns the level, not the loop's lag ---------------------------------------------


@pytest.mark.parametrize("sensors", ["ideal", "encoder", "paper"])
@pytest.mark.parametrize(("radius_m", "frequency_hz"), [(0.1, 0.5), (0.02, 1.0)])
def test_the_adaptive_level_converges_to_the_plant_s_on_every_sensor_model(sensors, radius_m, frequency_hz):
    """theta -> 0 on a frictionless plant, 1 on the nominal one, the plant's level at +-20% (measured within
    0.04; with the first-order predictor and u_r untouched, 0.35-0.54 on the frictionless plant)."""
    p = Params().with_changes(controller={"sensors": sensors})
    plants = {
        0.0: ("frictionless", None),
        1.0: ("karnopp", None),
        0.8: ("karnopp", xytable.Variation(scale=0.8)),
        1.2: ("karnopp", xytable.Variation(scale=1.2)),
    }
    for level, (friction, variation) in plants.items():
        r = xytable.run(
            "circle",
            compensator="feedforward-adaptive",
            friction=friction,
            variation=variation,
            params=p,
            duration_s=20.0,
            plant="analytic",
            radius_m=radius_m,
            frequency_hz=frequency_hz,
            metrics=False,
        )
        theta = [state[6] for state in r.compensator_states]
        assert theta == pytest.approx([level, level], abs=0.05 if level == 0.0 else 0.05 * level), (level, theta)


@pytest.mark.parametrize(
    ("radius_m", "feed_m_s"), [(0.06, 0.4 * 2 * math.pi * 0.06), (0.15, 0.77)], ids=["0.06m-0.4Hz", "0.15m-0.77m/s"]
)
def test_on_a_frictionless_encoder_table_the_adaptive_level_adds_nothing_from_the_first_measured_revolution(
    radius_m, feed_m_s
):
    """G within 0.1 um of none's (measured 0.009 and 0.007 um more).  The gradient-learnt level still held 1.6% of
    its start theta = 1 when the metrics began: 4.6 um on 0.06 m at 0.4 Hz, 21 um on 0.15 m at 0.77 m/s."""
    g = {
        c: xytable.run(
            "circle",
            compensator=c,
            friction="frictionless",
            params=ENCODER,
            plant="analytic",
            **circle(radius_m, feed_m_s),
        ).metrics["circular_deviation_m"]
        for c in ("none", "feedforward-adaptive")
    }
    assert abs(g["feedforward-adaptive"] - g["none"]) <= 0.1e-6, g


# --- bad input: refused before any run, the value named, nothing written ------------------------------------

BAD = [
    (["compare", "--repeats", "0"], "--repeats 0"),
    (["compare", "--repeats", "-1"], "--repeats -1"),
    (["compare", "--repeats", "1.5"], "'1.5'"),
    (["compare", "--repeats", "1001"], "--repeats 1001"),
    (["run", "circle", "--repeats", "0"], "--repeats 0"),
    (["run", "circle", "--repeats", "auto"], "'auto'"),
    (["circular-test", "--repeats", "1001"], "--repeats 1001"),
    (["compare", "--require", "Gratio<=1.05"], "unknown metric 'Gratio'"),
    (["compare", "--require", "G_ratio=<1.05"], "'G_ratio=<1.05'"),
    (["compare", "--require", "G_ratio<=abc"], "'abc' is not a number"),
    (["compare", "--require", "magic:G_ratio<=1"], "'magic' is not compared here"),
    (["compare", "--duration", "3"], "duration 3 s is too short"),
    (["run", "circle", "--duration", "3"], "shortest duration that works is 5.092 s"),
    (["run", "circle", "--start-phase", "1.5"], "start_phase must be in [0, 1)"),
]


@pytest.mark.parametrize(("argv", "named"), BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_ensemble_input_exits_2_naming_the_value_and_writes_nothing(tmp_path, monkeypatch, capsys, argv, named):
    from xytable.cli import main

    monkeypatch.chdir(tmp_path)
    try:
        status = main([*argv, "--out", "o"])
    except SystemExit as exc:  # argparse's own refusals
        status = exc.code
    assert status == 2
    assert named in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_scenario_file_s_bad_repeats_is_pinned_on_its_line(tmp_path, capsys):
    from xytable.cli import main

    spec = tmp_path / "s.toml"
    spec.write_text('[path]\nname = "circle"\n[run]\nrepeats = 0\n')
    assert main(["run", "--config", str(spec), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "s.toml" in err and "repeats" in err and not (tmp_path / "o").exists()


# --- found by trying scenarios nobody picked ------------------------------------------------------------------


@pytest.mark.parametrize("radius_m", [0.03, 0.04, 0.1])
def test_default_and_shortest_durations_hold_their_revolutions_whatever_the_rounding(radius_m):
    """The run-in is on the sample grid and whole revolutions count from its first sample: 0.03 and 0.04 m
    used to lose a revolution to half a sample."""
    p = Params()
    path = make_path("circle", radius_m=radius_m)
    assert xytable.run(path, plant="analytic").metrics["evaluated_revolutions"] == 2
    shortest = shortest_duration_s(path, p)
    assert xytable.run(path, plant="analytic", duration_s=shortest).metrics["evaluated_revolutions"] == 1
    with pytest.raises(ValueError, match="too short"):
        xytable.run(path, plant="analytic", duration_s=shortest - 250e-6)


def test_steps_shorter_than_one_whole_interval_are_refused_and_a_cut_interval_is_left_out():
    """0.5 s of the default steps used to report a settling error from X's half-finished first interval."""
    with pytest.raises(ValueError, match=r"they need one whole interval between steps, 1 s"):
        xytable.run("steps", plant="analytic", duration_s=0.5)
    steps = xytable.run("steps", plant="analytic", duration_s=1.0).metrics["steps"]
    assert [s["axis"] for s in steps] == ["x"]  # Y's interval from 0.5 s is cut at 1 s: left out


def test_a_ratio_to_nothing_is_not_a_number_and_a_few_repeats_widen_the_gap_test():
    assert ratio([3e-7], [2.9e-10], least=1e-9)["value"] is None  # none at the run-in's resolution
    none, ref = summary([168.0, 170.0]), summary([100.0, 205.0])  # two repeats, a noisy reference
    g = gap(none, ref)
    assert not g["exists"] and g["least"] > 100.0  # t = 12.7 for two: the interval, not 2 standard errors
    one = gap(summary([120.0]), summary([100.0]))
    assert one["exists"] and "one run each" in one["why"]


def test_an_ensemble_refuses_a_start_phase_of_its_own_and_takes_numpy_integers():
    with pytest.raises(ValueError, match=r"start_phase 0\.3 is set"):
        run_ensemble(Scenario.from_names("circle", plant="analytic", start_phase=0.3), 2)
    assert len(variants(np.int64(3), seed=np.int64(2))) == 3
    with pytest.raises(TypeError, match="repeats must be a whole number"):
        variants("3")
    steps = run_ensemble(Scenario.from_names("steps", plant="analytic", duration_s=2.0), 2)
    assert steps.varied == "grid offsets" and all(r["start_phase"] == 0.0 for r in steps.describe())


def test_compare_on_a_square_gives_the_contour_ratio(tmp_path):
    from xytable.cli import main

    assert (
        main(
            [
                "compare",
                "--path",
                "square",
                "--plant",
                "analytic",
                "--repeats",
                "2",
                "--compensator",
                "none,feedforward",
                "--out",
                str(tmp_path / "c"),
                "--quiet",
            ]
        )
        == 0
    )
    text = (tmp_path / "c" / "compare.md").read_text()
    assert "contour/none" in text and "gap in contour" in text


def test_a_one_run_interval_gate_says_why_it_fails(tmp_path, capsys):
    from xytable.cli import main

    argv = [
        "compare",
        "--sensors",
        "encoder",
        "--plant",
        "analytic",
        "--compensator",
        "none,feedforward",
        "--require",
        "G_ratio_hi<=1.05",
        "--out",
        str(tmp_path / "c"),
    ]
    assert main(argv) == 1
    assert "one run has no spread (--repeats 2 or more gives one)" in capsys.readouterr().err


def test_a_sweep_file_s_bad_ensemble_is_refused_before_any_run(tmp_path, capsys):
    from xytable.cli import main

    spec = tmp_path / "s.toml"
    spec.write_text(
        '[path]\nname = "circle"\n[plant]\nmodel = "analytic"\n[run]\nseed = -1\n'
        '[sweep]\n"path.radius_m" = [0.04, 0.08]\n'
    )
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o")]) == 2
    assert "s.toml:6: run.seed" in capsys.readouterr().err and not (tmp_path / "o").exists()

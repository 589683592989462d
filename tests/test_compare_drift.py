"""``compare`` shows drift: learners run 10 settled revolutions by default, their rows carry G over the last
revolutions and its trend, and a ``--require`` on a learner still trending fails, saying why."""

import json

import numpy as np
import pytest

from xytable.cli import main
from xytable.report import learners
from xytable.report.compare import scenario
from xytable.report.require import parse
from xytable.sim.run_in import run_in

REPETITIVE_PAPER = ["--plant", "analytic", "--radius", "0.07", "--frequency", "0.3", "--sensors", "paper"]


def _row(curves, name="repetitive", learns=True):
    return {"compensator": name, "learns": learns, "repeats": len(curves), **learners.trend(curves)}


def test_the_trend_is_each_repeats_slope_over_the_last_half_of_the_revolutions():
    rng = np.random.default_rng(1)
    start = np.array([300e-6, 250e-6, 200e-6, 200e-6, 200e-6, 200e-6, 200e-6, 200e-6, 200e-6, 200e-6])
    flat = [start + rng.normal(0.0, 2e-6, 10) for _ in range(6)]  # learns, then holds
    row = _row(flat)
    assert row["trend_revolutions"] == 5
    assert row["G_last_m"] == pytest.approx(200e-6, abs=3e-6)
    assert row["G_trend_m_per_rev_lo"] < 0.0 < row["G_trend_m_per_rev_hi"]
    assert learners.drift(row) is None  # the fall in the first revolutions is learning, not drift
    rising = [c + 4e-6 * np.maximum(np.arange(10) - 4, 0) for c in flat]  # +4 um/rev over the last five
    row = _row(rising)
    assert row["G_trend_m_per_rev"] == pytest.approx(4e-6, abs=1.5e-6)
    why = learners.drift(row)
    assert why is not None and "still trending over its last 5 revolutions" in why and "µm/rev" in why
    assert learners.drift(_row(rising, name="none", learns=False)) is None  # only a learner's row is judged


def test_a_small_trend_is_flat_and_too_few_revolutions_give_no_trend():
    tiny = [np.full(10, 200e-6) + 0.5e-6 * np.arange(10) + 1e-8 * k for k in range(4)]  # 2.5 um over 5 of 200
    row = _row(tiny)
    assert row["G_trend_m_per_rev_lo"] > 0.0 and learners.drift(row) is None  # 1.2% of G: under the 5%
    short = _row([[200e-6, 210e-6]] * 3)
    assert short["trend_revolutions"] == 0 and short["G_trend_m_per_rev"] is None and learners.drift(short) is None
    one = _row([list(200e-6 + 5e-6 * np.arange(10))])  # one run: no interval, the slope's size alone
    assert one["G_trend_m_per_rev_lo"] is None and "one run, no interval" in learners.drift(one)


def test_learners_get_ten_settled_revolutions_unless_a_duration_is_given():
    s = scenario(plant="analytic", radius_m=0.07, frequency_hz=0.3)
    longer = learners.horizon(s)
    r = run_in(s.path, s.params)
    assert longer.duration == pytest.approx(r.s + 10 / 0.3, abs=s.params.controller.sample_s)
    assert longer.duration > s.duration
    assert learners.horizon(s.replace(**{"run.duration_s": 12.0})).duration == 12.0
    steps = scenario("steps", plant="analytic")
    assert learners.horizon(steps) is steps  # a path measured per event has no revolutions to add


def test_compare_gives_repetitive_on_paper_sensors_ten_revolutions_and_its_require_fails_on_the_drift(tmp_path, capsys):
    """Measured with 6 repeats: G/none 1.43 (1.35-1.51) and +5.2 (+2.4 to +8.0) um/rev over the last 5
    revolutions (8 repeats: 1.43 (1.36-1.50), +5.3 (+3.4 to +7.2)); the path's default 10 s, 2 settled revolutions,
    gave 0.97 (0.91-1.02) with 8.  4 repeats leave the slope's interval at -0.2 to +8.9: the gate then holds."""
    out = tmp_path / "c"
    argv = ["compare", "--compensator", "none,repetitive", *REPETITIVE_PAPER, "--repeats", "6", "--out", str(out)]
    assert main([*argv, "--require", "repetitive:G_ratio_hi<=5"]) == 1
    err = capsys.readouterr().err
    assert "repetitive's G is still trending over its last 5 revolutions" in err
    doc = json.loads((out / "compare.json").read_text())
    assert doc["setting"]["duration_s"] > 10 / 0.3
    by = {r["compensator"]: r for r in doc["rows"]}
    rep = by["repetitive"]
    assert rep["learns"] and rep["G_trend_m_per_rev_lo"] > 0.0 and rep["trend_revolutions"] == 5
    assert rep["learned"]["buffer_rms_n"]["x"] > 1.0  # N: more than a slip force's third, learnt from chatter
    assert not by["none"]["learns"] and "learned" not in by["none"]
    assert "repetitive: G over its last 5 revolutions" in (out / "compare.md").read_text()
    given = ["compare", "--compensator", "none,repetitive", *REPETITIVE_PAPER, "--repeats", "2", "--duration", "8"]
    assert main([*given, "--out", str(tmp_path / "d")]) == 0
    assert json.loads((tmp_path / "d" / "compare.json").read_text())["setting"]["duration_s"] == 8.0


def test_the_trend_keys_are_requirable():
    req = parse("repetitive:G_trend_m_per_rev_hi<=1e-6", ["none", "repetitive"])
    rows = [{"compensator": "repetitive", "learns": False, "repeats": 2, "G_trend_m_per_rev_hi": 2e-6}]
    assert req.failures(rows) == ["repetitive:G_trend_m_per_rev_hi<=1e-6: repetitive has G_trend_m_per_rev_hi = 2e-06"]


def test_a_horizon_that_does_not_fit_is_refused_before_any_run(tmp_path, capsys):
    """10 revolutions of a 200 s circle are 8.8e6 samples, over the run's bound: exit 2, nothing written."""
    out = tmp_path / "slow"
    argv = ["compare", "--plant", "analytic", "--frequency", "0.005", "--radius", "0.02", "--out", str(out)]
    assert main([*argv, "--compensator", "none,repetitive"]) == 2
    err = capsys.readouterr().err
    assert "without --duration the learners get 10 settled revolutions" in err and "2200 s" in err
    assert not out.exists()

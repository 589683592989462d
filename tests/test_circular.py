"""The ISO 230-4 circular test on synthetic paths with known answers, and on the CLI."""

import json
import math

import numpy as np
import pytest

from xytable.analysis import circular
from xytable.cli import main

R = 0.1


def path(*, n=3600, centre=(0.0, 0.0), radius=R, clockwise=False, form=None, spikes=(), revs=1.0):
    """A circle of ``revs`` revolutions; ``form(theta_rad)`` and Gaussian spikes (deg, height m, sigma deg) add to r."""
    theta = np.linspace(0, 2 * math.pi * revs, n, endpoint=True)
    r = np.full(n, radius)
    if form is not None:
        r = r + form(theta)
    deg = np.degrees(theta) % 360
    for angle, height, sigma in spikes:
        d = (deg - angle + 180) % 360 - 180
        r = r + height * np.exp(-0.5 * (d / sigma) ** 2)
    s = -1.0 if clockwise else 1.0
    xy = np.column_stack([centre[0] + r * np.cos(theta), centre[1] + s * r * np.sin(theta)])
    return np.linspace(0, 2.0 * revs, n), xy


def test_perfect_circle_has_zero_deviation():
    rep = circular.evaluate_paths([path()], nominal_radius_m=R)
    assert rep["ccw"]["circular_deviation_m"] == pytest.approx(0, abs=1e-12)
    assert rep["mean_radial_deviation_m"] == pytest.approx(0, abs=1e-12)
    assert rep["hysteresis_m"] is None


def test_offset_centre_is_recovered():
    rep = circular.evaluate_paths([path(centre=(0.012, -0.007))], nominal_radius_m=R)
    assert rep["ccw"]["centre_m"] == pytest.approx([0.012, -0.007], abs=1e-12)
    assert rep["ccw"]["circular_deviation_m"] == pytest.approx(0, abs=1e-12)


def test_known_form_error_gives_known_g():
    a = 20e-6  # three-lobed form: r = R + a cos(3 theta), G = 2a
    rep = circular.evaluate_paths([path(form=lambda th: a * np.cos(3 * th))], nominal_radius_m=R)
    assert rep["ccw"]["circular_deviation_m"] == pytest.approx(2 * a, rel=1e-3)
    assert rep["ccw"]["radial_deviation_max_m"] == pytest.approx(a, rel=1e-3)


def test_injected_spikes_are_found_with_height_and_width():
    spikes = [(0, 30e-6, 3.0), (90, -20e-6, 3.0), (180, 40e-6, 3.0), (270, 25e-6, 3.0)]
    rep = circular.evaluate_paths([path(spikes=spikes)], nominal_radius_m=R)
    found = {s["angle_deg"]: s for s in rep["ccw"]["reversal_spikes"]}
    fwhm = 2 * math.sqrt(2 * math.log(2)) * 3.0
    for angle, height, _ in spikes:
        assert found[angle]["height_m"] == pytest.approx(height, rel=0.05)
        assert found[angle]["width_deg"] == pytest.approx(fwhm, rel=0.1)
        assert found[angle]["width_s"] == pytest.approx(fwhm / 360 * 2.0, rel=0.1)
    assert [found[a]["axis"] for a in (0, 90, 180, 270)] == ["x", "y", "x", "y"]


def test_cw_and_ccw_give_hysteresis():
    ccw = path(radius=R + 5e-6)
    cw = path(radius=R - 5e-6, clockwise=True)
    rep = circular.evaluate_paths([ccw, cw], nominal_radius_m=R)
    assert rep["ccw"]["direction"] == "ccw" and rep["cw"]["direction"] == "cw"
    assert rep["hysteresis_m"] == pytest.approx(10e-6, rel=1e-3)
    assert rep["bidirectional_deviation_m"] == pytest.approx(10e-6, rel=1e-3)


def _write(p, t, xy):
    p.write_text(
        "t,x,y\n" + "".join(f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, (b, c) in zip(t, xy, strict=True))
    )


def test_csv_with_both_directions_matches_independent_least_squares(tmp_path):
    least_squares = pytest.importorskip("scipy.optimize").least_squares
    form = lambda th: 15e-6 * np.cos(2 * th + 0.3)  # noqa: E731
    t1, ccw = path(centre=(0.003, 0.001), form=form, spikes=[(90, 30e-6, 4.0)], revs=1.1)
    theta_end = math.atan2(ccw[-1, 1] - 0.001, ccw[-1, 0] - 0.003)
    t2, cw = path(centre=(0.003, 0.001), form=form, clockwise=True, revs=1.1)
    rot = np.array([[math.cos(theta_end), -math.sin(theta_end)], [math.sin(theta_end), math.cos(theta_end)]])
    cw = (cw - (0.003, 0.001)) @ rot.T + (0.003, 0.001)  # start the cw pass where the ccw pass ended
    t = np.concatenate([t1, t1[-1] + 1e-3 + t2[1:]])
    xy = np.concatenate([ccw, cw[1:]])
    csv_path = tmp_path / "measured.csv"
    _write(csv_path, t, xy)
    out = tmp_path / "ct"
    assert main(["circular-test", "--from-csv", str(csv_path), "--radius", str(R), "--out", str(out)]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert {"cw", "ccw", "bidirectional_deviation_m", "hysteresis_m", "mean_radial_deviation_m"} <= set(rep)
    assert rep["schema_version"] == 1 and "numpy" in rep["provenance"]  # no sample: xytable did not measure it
    assert "sample_s" not in rep["provenance"]
    assert (out / "polar.png").stat().st_size > 10000

    ccw_xy = xy[: len(t1)]  # independent: scipy's geometric fit over the first whole revolution
    ang = np.unwrap(np.arctan2(ccw_xy[:, 1] - 0.001, ccw_xy[:, 0] - 0.003))
    one = ccw_xy[ang - ang[0] <= 2 * math.pi]
    fit = least_squares(lambda p: np.hypot(one[:, 0] - p[0], one[:, 1] - p[1]) - p[2], [0, 0, R]).x
    r = np.hypot(one[:, 0] - fit[0], one[:, 1] - fit[1])
    assert rep["ccw"]["circular_deviation_m"] == pytest.approx(r.max() - r.min(), rel=0.05)
    spike = next(s for s in rep["ccw"]["reversal_spikes"] if s["angle_deg"] == 90)
    assert spike["height_m"] == pytest.approx(30e-6, rel=0.25)


@pytest.mark.parametrize(
    ("content", "named"),
    [
        ("t,x\n0,1\n", "missing column 'y'"),
        ("t,x,y\n0,0.1,0\n1,abc,0\n", "line 3, column 'x'"),
        ("t,x,y\n0,0.1,0\n1,0.1,0.01\n", "too few samples"),
        ("", "empty"),
    ],
)
def test_malformed_csv_exits_2_and_writes_nothing(tmp_path, capsys, content, named):
    bad = tmp_path / "bad.csv"
    bad.write_text(content)
    out = tmp_path / "ct"
    assert main(["circular-test", "--from-csv", str(bad), "--radius", "0.1", "--out", str(out)]) == 2
    assert named in capsys.readouterr().err
    assert not out.exists()


def test_radius_that_does_not_fit_is_refused(tmp_path, capsys):
    t, xy = path()
    _write(tmp_path / "p.csv", t, xy)
    code = main(
        ["circular-test", "--from-csv", str(tmp_path / "p.csv"), "--radius", "100", "--out", str(tmp_path / "o")]
    )
    assert code == 2 and "radius 100" in capsys.readouterr().err


def test_simulated_circular_test_reports_both_directions(tmp_path):
    out = tmp_path / "ct"
    assert main(["circular-test", "--compensator", "none,model", "--out", str(out)]) == 0
    rep = json.loads((out / "report.json").read_text())
    for d in ("cw", "ccw"):
        assert len(rep[d]["reversal_spikes"]) == 4
        assert rep[d]["circular_deviation_m"] > 0
    assert rep["conditions"]["compensator"] == "none" and rep["conditions"]["feed_m_s"] > 0
    assert rep["compared"]["model"]["bidirectional_deviation_m"] < rep["bidirectional_deviation_m"]
    assert rep["hysteresis_m"] > 0


def test_the_sheet_carries_the_test_conditions_and_every_overlaid_runs_numbers(tmp_path):
    from xytable.report.polar_plot import sheet_table

    out = tmp_path / "ct"
    argv = [
        "circular-test",
        "--compensator",
        "none,feedforward",
        "--machine",
        "XY #1",
        "--operator",
        "A. Tester",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["conditions"]["test"] == {"machine": "XY #1", "operator": "A. Tester"}
    assert rep["mean_radial_deviation_20c_m"] is None  # a simulation: no thermal growth to correct
    assert rep["conditions"]["sample_rate_hz"] == 4000.0 and rep["conditions"]["run_out_deg"] == 45.0
    assert rep["schema_version"] == 1 and rep["provenance"]["sample_s"] == 250e-6
    ranked = rep["diagnostics"]["contributions"]
    assert ranked[0]["share_percent"] >= ranked[-1]["share_percent"]
    assert {"backlash X+", "lateral play Y", "reversal spikes X"} <= {c["cause"] for c in ranked}
    reports = {"none": rep, "feedforward": rep["compared"]["feedforward"]}
    labels, columns = sheet_table(reports)
    for label in (
        "machine",
        "operator",
        "temperature machine / air",
        "expansion coefficient",
        "sample rate",
        "capture / overshoot arc",
        "bar length (radius)",
        "backlash X+ / X-",
        "backlash noise X+ / X- (3 s.e.)",
        "reversal spike X / Y (friction)",
        "unexplained",
        "lateral play X / Y",
        "straightness X / Y",
    ):
        assert label in labels, label
    g = labels.index("G(b)")
    assert [c[g] for c in columns] == [f"{r['bidirectional_deviation_m'] * 1e6:.1f} µm" for r in reports.values()]
    assert columns[0][labels.index("operator")] == "A. Tester" and columns[0][g] != columns[1][g]
    html, md = (out / "report.html").read_text(), (out / "report.md").read_text()
    assert "A. Tester" in html and "% of variance" in html and "| operator | A. Tester |" in md
    assert "none above its noise" in md and "none above its noise" in html  # Table 1's plant has no backlash


def test_a_measured_test_at_a_temperature_gives_d_at_20_c(tmp_path):
    t, xy = path(revs=1.1)
    _write(tmp_path / "p.csv", t, xy)
    out = tmp_path / "ct"
    argv = [
        "circular-test",
        "--from-csv",
        str(tmp_path / "p.csv"),
        "--radius",
        str(R),
        "--machine-temp",
        "23.5",
        "--air-temp",
        "22",
        "--expansion",
        "11.5",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["conditions"]["test"] == {"machine_temp_c": 23.5, "air_temp_c": 22.0, "expansion_um_per_m_c": 11.5}
    growth = R * 11.5e-6 * 3.5  # R alpha (T - 20 C)
    assert rep["mean_radial_deviation_20c_m"] == pytest.approx(rep["mean_radial_deviation_m"] - growth, rel=1e-12)
    assert "D at 20 °C" in (out / "report.md").read_text()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--machine-temp", "120"], "--machine-temp 120 °C is outside -40..80 °C"),
        (["--air-temp", "nan"], "--air-temp must be a finite number"),
        (["--expansion", "-2"], "--expansion -2 µm/m/°C is outside 0..50"),
        (["--operator", "x" * 81], "operator must be printable text of 1..80 characters"),
        (["--machine", "a\tb"], "machine must be printable text"),
        (["--machine-temp", "25"], "--machine-temp applies to a measured path (--from-csv)"),
    ],
)
def test_bad_test_conditions_exit_2_before_any_run(tmp_path, capsys, extra, message):
    out = tmp_path / "ct"
    with pytest.raises(SystemExit) as exc:  # argparse's own exit for a bad number, main's return otherwise
        raise SystemExit(main(["circular-test", *extra, "--out", str(out)]))
    assert exc.value.code == 2 and message in capsys.readouterr().err and not out.exists()


@pytest.mark.parametrize(
    ("passes", "message"),
    [
        ((1.1, -0.95), "then sweeps 342 degrees, less than a revolution"),
        ((1.05, -1.05, 1.05), "turns back more than once"),
    ],
    ids=["partial-return", "three-passes"],
)
def test_a_path_that_does_not_split_into_whole_passes_is_refused(tmp_path, capsys, passes, message):
    """A return pass short of a revolution, or a third pass, would be evaluated inside another pass."""
    th = np.zeros(1)
    for revs in passes:
        start = th[-1]
        th = np.concatenate([th, start + np.sign(revs) * np.linspace(0, 2 * math.pi * abs(revs), 2000)[1:]])
    xy = R * np.column_stack([np.cos(th), np.sin(th)])
    _write(tmp_path / "p.csv", np.arange(len(th)) * 1e-3, xy)
    out = tmp_path / "o"
    assert main(["circular-test", "--from-csv", str(tmp_path / "p.csv"), "--radius", str(R), "--out", str(out)]) == 2
    assert message in capsys.readouterr().err and not out.exists()


@pytest.mark.parametrize("bad", [{"feed_m_s": 0.0}, {"radius_m": 0.0}, {"feed_m_s": float("nan")}, {"radius_m": True}])
def test_the_apis_circular_test_refuses_a_zero_or_non_number_radius_and_feed(bad):
    from xytable.core.validate import InputError
    from xytable.sim.circular_test import simulate

    kw = {"compensator": "none", "radius_m": 0.1, "feed_m_s": 0.3, **bad}
    with pytest.raises(InputError, match=next(iter(bad))):
        simulate(**kw)

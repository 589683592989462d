"""Ballbar diagnostics, against synthetic paths built from each cause's own geometry (not from the fit's basis).

Each cause is injected alone, and all together with noise and reversal spikes;
each is recovered within 10% of its size, and the others stay near zero.
"""

import json
import math
import re

import numpy as np
import pytest

from xytable.analysis.ballbar import diagnose

R, FEED, PITCH = 0.1, 0.314, 0.02
OMEGA = FEED / R
SIZES = {  # each about 5 um of radial error, as a worn machine shows
    "centre_offset_x_m": 5e-6,
    "centre_offset_y_m": -4e-6,
    "scale_mismatch_um_per_m": 100.0,
    "squareness_um_per_m": -100.0,
    "servo_mismatch_ms": 0.05,
    "backlash_x_m": 6e-6,
    "backlash_y_m": 4e-6,
    "cyclic_x_m": 2e-6,
    "cyclic_y_m": 1.5e-6,
    "lateral_play_x_m": 3e-6,
    "lateral_play_y_m": -2.5e-6,
    "straightness_x_m": 4e-6,
    "straightness_y_m": -3e-6,
}
ENDS = {"backlash_x_pos_m": 7e-6, "backlash_x_neg_m": 2e-6, "backlash_y_pos_m": 1e-6, "backlash_y_neg_m": 5e-6}


def _backlash(causes: dict, axis: str, end: str) -> float:
    """The lost motion at one end of an axis: its own, else the axis' whole."""
    return causes.get(f"backlash_{axis}_{end}_m", causes.get(f"backlash_{axis}_m", 0.0))


def _expected(causes: dict) -> dict:
    """What the diagnosis should report of the injected causes, each end's backlash and their mean included."""
    want = {name: causes.get(name, 0.0) for name in (*SIZES, *ENDS)}
    for axis in "xy":
        ends = [_backlash(causes, axis, end) for end in ("pos", "neg")]
        want[f"backlash_{axis}_pos_m"], want[f"backlash_{axis}_neg_m"] = ends
        want[f"backlash_{axis}_m"] = sum(ends) / 2
    return want


def _pass(s: float, causes: dict, spikes_m: float, noise_m: float, rng) -> tuple[np.ndarray, np.ndarray]:
    """One direction (s = +1 ccw, -1 cw): the table's actual path, by the causes' geometry, as (theta, dr)."""
    t = np.arange(0, 2 * math.pi / OMEGA, 2e-4)
    th = s * OMEGA * t
    lag_x = causes.get("servo_mismatch_ms", 0.0) * 1e-3  # X lags, Y does not
    x = R * np.cos(s * OMEGA * (t - lag_x))
    y = R * np.sin(th)
    k = causes.get("scale_mismatch_um_per_m", 0.0) * 1e-6
    x, y = (1 + k) * x, y
    x = x + causes.get("squareness_um_per_m", 0.0) * 1e-6 * y
    vx, vy = -s * np.sin(th), s * np.cos(th)
    bx = np.where(np.cos(th) > 0, _backlash(causes, "x", "pos"), _backlash(causes, "x", "neg"))
    by = np.where(np.sin(th) > 0, _backlash(causes, "y", "pos"), _backlash(causes, "y", "neg"))
    x = x - bx / 2 * np.sign(vx) - causes.get("lateral_play_y_m", 0.0) / 2 * np.sign(vy)  # Y's carriage shifts in X
    y = y - by / 2 * np.sign(vy) - causes.get("lateral_play_x_m", 0.0) / 2 * np.sign(vx)
    y = y + causes.get("straightness_x_m", 0.0) * (1 - np.cos(th) ** 2)  # X bowed: its middle off in Y
    x = x + causes.get("straightness_y_m", 0.0) * (1 - np.sin(th) ** 2)
    x = x + causes.get("cyclic_x_m", 0.0) * np.sin(2 * math.pi * R * np.cos(th) / PITCH + 0.7)
    y = y + causes.get("cyclic_y_m", 0.0) * np.sin(2 * math.pi * R * np.sin(th) / PITCH - 1.1)
    x, y = x + causes.get("centre_offset_x_m", 0.0), y + causes.get("centre_offset_y_m", 0.0)
    theta = np.degrees(np.arctan2(y, x)) % 360.0
    dr = np.hypot(x, y) - R
    for angle in (0.0, 90.0, 180.0, 270.0):  # stick-slip spikes just after each reversal
        d = (theta - angle + 180.0) % 360.0 - 180.0
        dr = dr + spikes_m * np.exp(-(((s * d) - 2.0) ** 2) / 2.0)
    return theta, dr + rng.normal(0.0, noise_m, len(dr))


def _diagnose(causes, *, spikes_m=0.0, noise_m=0.0, seed=0, directions=("ccw", "cw")):
    rng = np.random.default_rng(seed)
    passes = {d: _pass(1.0 if d == "ccw" else -1.0, causes, spikes_m, noise_m, rng) for d in directions}
    return diagnose(passes, radius_m=R, feed_m_s=FEED, pitch_m=PITCH, centre_m=(0.0, 0.0))


def _check(found, causes):
    for name, want in _expected(causes).items():
        size = {**SIZES, **ENDS}[name]
        if name.startswith("cyclic"):
            want = abs(want)
        tol = 0.1 * abs(want) if want else 0.1 * abs(size)  # within 10% of the term; near zero otherwise
        assert found[name] == pytest.approx(want, abs=tol), (name, found[name], want)


@pytest.mark.parametrize("name", [*SIZES, *ENDS])
def test_each_cause_alone_is_recovered_and_the_others_stay_near_zero(name):
    size = {**SIZES, **ENDS}[name]
    _check(_diagnose({name: size}), {name: size})


def test_each_end_of_each_axis_has_its_own_backlash():
    _check(_diagnose({**SIZES, **ENDS}, noise_m=0.3e-6), {**SIZES, **ENDS})


@pytest.mark.parametrize(
    ("causes", "first"),
    [
        ({"backlash_x_pos_m": 9e-6, "squareness_um_per_m": 20.0}, "backlash X+"),
        ({"straightness_y_m": 8e-6, "scale_mismatch_um_per_m": 30.0}, "straightness Y"),
        ({"lateral_play_x_m": 8e-6, "cyclic_y_m": 0.5e-6}, "lateral play X"),
    ],
)
def test_the_causes_are_ranked_by_their_share_of_the_radial_errors_variance(causes, first):
    found = _diagnose(causes)
    ranked = found["contributions"]
    assert ranked[0]["cause"] == first and ranked[0]["share_percent"] > 70.0
    assert [c["share_percent"] for c in ranked] == sorted((c["share_percent"] for c in ranked), reverse=True)
    assert ranked[-1]["pv_m"] < 0.05 * ranked[0]["pv_m"]  # a cause not injected is near nothing
    assert sum(c["share_percent"] for c in ranked) + found["unexplained_percent"] == pytest.approx(100.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_all_causes_together_with_noise_and_spikes(seed):
    found = _diagnose(SIZES, spikes_m=4e-6, noise_m=0.3e-6, seed=seed)
    _check(found, SIZES)
    spikes = found["reversal_spikes"]
    assert len(spikes) == 8  # four reversals in each direction
    for s in spikes:  # the fitted spike term: a Gaussian of 1 degree at 2 degrees after each reversal
        assert s["height_m"] == pytest.approx(4e-6, rel=0.2), s
        assert 1.0 < s["peak_deg"] < 3.0 and s["decay_deg"] == s["peak_deg"] / 2


def test_signs_follow_the_causes():
    """A lagging X is a positive servo mismatch; a reversed cause gives the opposite sign."""
    assert _diagnose({"servo_mismatch_ms": -0.05})["servo_mismatch_ms"] == pytest.approx(-0.05, rel=0.1)
    assert _diagnose({"squareness_um_per_m": 80.0})["squareness_arcsec"] == pytest.approx(80e-6 * 206264.8, rel=0.1)


def test_one_direction_cannot_tell_squareness_from_servo_mismatch():
    found = _diagnose({"squareness_um_per_m": 100.0}, directions=("ccw",))
    assert found["servo_mismatch_ms"] is None and found["squareness_um_per_m"] is None
    assert found["lateral_play_x_m"] is None and found["lateral_play_y_m"] is None  # a radius in one direction
    assert found["contributions"][0]["cause"] == "squareness or servo mismatch"
    from xytable.report.polar_plot import diagnosis_lines

    assert dict(diagnosis_lines({**found, "centring": "x"}))["squareness or servo (one way)"] == "5.0 µm"
    assert found["squareness_or_servo_m"] == pytest.approx(100e-6 * R / 2, rel=0.1)
    assert found["backlash_x_m"] == pytest.approx(0.0, abs=0.6e-6)


@pytest.mark.parametrize(
    ("friction", "kp_y", "feed", "radius"),
    [
        ("frictionless", 6.3, 0.314, 0.1),
        ("frictionless", 5.5, 0.1, 0.05),
        ("karnopp", 6.3, 0.314, 0.1),
        ("karnopp", 5.5, 0.314, 0.1),
        ("karnopp", 6.3, 0.1, 0.05),
    ],
)
def test_a_kp_mismatch_on_the_simulated_table_is_a_servo_mismatch_of_the_loops_lag(friction, kp_y, feed, radius):
    """The analytic reference is each axis' closed position loop (python-control, exact discrete) at the
    circle's frequency: its lag difference is the servo mismatch, its gain difference a scale mismatch.  With
    a 1/Kp = 167 ms loop the gain difference is large (0.9% at 0.5 Hz): physics, not the fit, puts it there."""
    from xytable import Params
    from xytable.analysis import loop
    from xytable.sim.circular_test import simulate

    p = Params().with_changes(controller_y={"kp_per_s": kp_y})
    w = feed / radius
    h = [loop.frequency_response(loop.axis_loop(p, i).position_closed, np.array([w]))[0] for i in (0, 1)]
    lag_ms = (np.angle(h[1]) - np.angle(h[0])) / w * 1e3  # X less Y
    gain_um_per_m = (abs(h[0]) - abs(h[1])) * 1e6
    d = simulate(compensator="none", radius_m=radius, feed_m_s=feed, params=p, friction=friction)["diagnostics"]
    assert np.sign(d["servo_mismatch_ms"]) == np.sign(lag_ms) == np.sign(kp_y - 6.0)  # the slower axis lags
    assert d["servo_mismatch_ms"] == pytest.approx(lag_ms, rel=0.1)
    assert d["scale_mismatch_um_per_m"] == pytest.approx(gain_um_per_m, rel=0.1)
    assert abs(d["squareness_um_per_m"]) < 1e-3  # the loops are square: nothing leaks into it


def _export(path, causes, unit="deviation_um"):
    """Both passes as one ballbar export: the angle up for ccw, then back down for cw."""
    rng = np.random.default_rng(5)
    rows = []
    for s in (1.0, -1.0):
        theta, dr = _pass(s, causes, 0.0, 0.1e-6, rng)
        a = np.degrees(np.unwrap(np.radians(theta)))[::25]
        a = a - a[0] + (rows[-1][0] if rows else 0.0)
        v = (dr[::25] * 1e6) if unit == "deviation_um" else (R + dr[::25]) * 1e3
        rows += list(zip(a, v, strict=True))[1 if rows else 0 :]
    path.write_text(f"angle_deg,{unit}\n" + "".join(f"{a:.4f},{v:.6f}\n" for a, v in rows))


@pytest.mark.parametrize("unit", ["deviation_um", "radius_mm"])
def test_a_ballbar_export_is_diagnosed_like_a_path(tmp_path, unit):
    from xytable.cli import main

    causes = {"squareness_um_per_m": -100.0, "servo_mismatch_ms": 0.05, "backlash_x_m": 6e-6, "centre_offset_x_m": 5e-6}
    _export(tmp_path / "bb.csv", causes, unit)
    argv = ["circular-test", "--from-csv", str(tmp_path / "bb.csv"), "--radius", str(R), "--quiet"]
    assert main([*argv, "--feed", str(FEED), "--out", str(tmp_path / "timed")]) == 0
    d = json.loads((tmp_path / "timed" / "report.json").read_text())["diagnostics"]
    for name, want in causes.items():
        assert d[name] == pytest.approx(want, rel=0.1), name
    assert {"report.html", "polar.png"} <= {p.name for p in (tmp_path / "timed").iterdir()}
    assert main([*argv, "--out", str(tmp_path / "untimed")]) == 0  # no feed: no time, so no servo mismatch
    d = json.loads((tmp_path / "untimed" / "report.json").read_text())["diagnostics"]
    assert d["servo_mismatch_ms"] is None and d["squareness_um_per_m"] == pytest.approx(-100.0, rel=0.1)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("angle_deg,radius\n1,2\n", r"line 1: an export needs a radius_mm or deviation_um column"),
        (
            "angle_deg,deviation_um\n" + "".join(f"{a},0\n" for a in range(100)) + "101,x\n",
            r"line 102, column 'deviation_um': 'x' is not a number",
        ),
        ("angle_deg,deviation_um\n" + "".join(f"{a},0\n" for a in [*range(100), 99]), r"line 102, column 'angle_deg'"),
        (
            "angle_deg,deviation_um\n" + "".join(f"{a},0\n" for a in [*range(100), *range(98, 50, -1), *range(52, 90)]),
            r"turns back 2 times",
        ),
        ("angle_deg,radius_mm\n" + "".join(f"{a},-1\n" for a in range(100)), r"line 2, column 'radius_mm': the radius"),
        ("t,x,z\n0,0,0\n", r"line 1: missing column 'y'"),
    ],
)
def test_a_malformed_export_is_refused_with_line_and_column(tmp_path, capsys, text, message):
    from xytable.cli import main

    (tmp_path / "bb.csv").write_text(text)
    argv = ["circular-test", "--from-csv", str(tmp_path / "bb.csv"), "--radius", "0.1", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    assert re.search(message, capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bb.csv"]

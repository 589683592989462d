"""The path registry: each path's geometry, the contour error on any path, and runs of the NAS 979 shapes."""

import json
import math

import numpy as np
import pytest

import xytable
from xytable.analysis.contour import contour_metrics, densify, distance_to_polyline
from xytable.cli import main
from xytable.paths import PATHS, Circle, Diamond, Eight, Square, make_path
from xytable.physics.params import Params
from xytable.sim.run_in import default_duration_s, run_in

T = np.arange(0, 8.0, 250e-6)


@pytest.mark.parametrize("path", [Square(), Diamond()])
def test_polygons_run_at_constant_feed_round_a_closed_square(path):
    pos, vel, _ = path.sample(T)
    assert np.allclose(np.hypot(*vel.T), path.feed_m_s)
    step = np.hypot(*np.diff(pos, axis=0).T)
    assert step.max() <= path.feed_m_s * 250e-6 * (1 + 1e-9)  # continuous: no jumps
    assert np.allclose(pos[0], pos[round(path.period_s / 250e-6)], atol=1e-12)  # closed after one period
    side = path.side_m
    if type(path) is Square:  # the diamond is a turned Square
        assert np.allclose(np.abs(pos).max(axis=0), side / 2)
        assert np.all(np.isclose(np.abs(pos[:, 0]), side / 2) | np.isclose(np.abs(pos[:, 1]), side / 2))
    else:  # |x| + |y| = the centre-to-vertex distance on every edge
        assert np.allclose(np.abs(pos).sum(axis=1), side / math.sqrt(2))


def test_square_corners_stop_one_axis_and_start_the_other():
    _, vel, _ = Square(feed_m_s=0.2).sample(T)
    moving = np.abs(vel) > 0
    assert np.all(moving.sum(axis=1) == 1)  # exactly one axis moves at any time
    assert np.count_nonzero(np.diff(moving[:, 0].astype(int)) != 0) >= 4


def test_eight_is_a_one_to_two_lissajous_through_the_origin():
    e = Eight()
    pos, vel, acc = e.sample(T)
    w = 2 * math.pi * e.frequency_hz
    assert np.allclose(pos[:, 1], 0.5 * e.amplitude_m * np.sin(2 * w * T))
    assert np.allclose(np.gradient(pos, T, axis=0)[5:-5], vel[5:-5], atol=1e-5)
    assert np.allclose(np.gradient(vel, T, axis=0)[5:-5], acc[5:-5], atol=1e-4)
    assert e.start_m == (0.0, 0.0)


def test_contour_error_is_the_distance_to_the_path():
    th = np.linspace(0, 2 * np.pi, 4001)
    circle = np.column_stack([np.cos(th), np.sin(th)]) * 0.1
    pts = np.column_stack([np.cos(th[::7] + 0.3), np.sin(th[::7] + 0.3)]) * 0.1003  # 300 um outside
    d = distance_to_polyline(pts, densify(circle))
    assert np.allclose(d, 300e-6, atol=1e-9)
    square = Square().vertices()
    inside = np.array([[0.0, 0.0], [0.049, 0.0], [0.0, -0.0495]])
    assert np.allclose(distance_to_polyline(inside, densify(np.vstack([square, square[:1]]))), [0.05, 1e-3, 5e-4])


def test_contour_metrics_after_the_run_in():
    t = np.arange(8000) * 1e-3  # more than one period, 2 pi s
    ref = np.column_stack([np.cos(t), np.sin(t)])
    pos = 0.99 * ref
    pos[:1000] = 0.0  # the run-in is left out
    m = contour_metrics(t, ref, pos, from_s=1.0, period_s=2 * np.pi)
    # the commanded polyline's chords sag (1e-3 rad)^2 / 8 = 1.25e-7 of the radius inside the circle:
    # points at its vertices are 0.01 off, those between them up to 1.25e-7 less
    assert m["max_contour_error_m"] == pytest.approx(0.01, abs=2e-9)
    assert 0.01 - 1.25e-7 < m["rms_contour_error_m"] < 0.01


@pytest.mark.parametrize("name", ["circle", "steps", "square", "diamond"])
def test_closed_forms_agree_with_the_polyline_search(name):
    """The circle's exact distance and the polygons' corners give what the sampled reference gives."""
    r = xytable.run(name, duration_s=6.0, metrics=False)
    tr, path = r.trace, r.path
    kw = {"from_s": path.run_in_s, "period_s": path.period_s}
    exact = contour_metrics(tr.t, tr.ref, tr.pos, corners=path.corners(), distance=path.distance_m, **kw)
    sampled = contour_metrics(tr.t, tr.ref, tr.pos, **kw)
    assert path.corners() is not None or path.distance_m(tr.pos[:1]) is not None
    for key in ("max_contour_error_m", "rms_contour_error_m"):
        assert exact[key] == pytest.approx(sampled[key], abs=1e-8)  # the sampled circle's chords sag 8 nm


@pytest.mark.parametrize("name", ["square", "diamond", "eight"])
def test_run_writes_contour_metrics_and_figures(tmp_path, name):
    out = tmp_path / name
    assert main(["run", name, "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["scenario"] == name and m["max_contour_error_m"] > m["rms_contour_error_m"] > 0
    assert "circle" in m["skipped"] and "steps" in m["skipped"]  # said, not silently absent
    assert "circular_deviation_m" not in m and "step_settling_error_m" not in m
    assert {p.name for p in out.glob("fig*.png")} >= {"fig06_x_position.png", "fig07_xy_trajectory.png"}


def test_a_path_object_runs_with_its_own_duration_and_metrics():
    r = xytable.run(Eight(frequency_hz=1.0), duration_s=4.5)
    assert r.scenario == "eight" and r.duration_s == 4.5
    assert "step_settling_error_m" not in r.metrics and "max_contour_error_m" in r.metrics
    # the default: the path's own periods, lengthened to hold them after the loop's run-in
    assert xytable.run(Circle(), metrics=False).duration_s == pytest.approx(default_duration_s(Circle(), Params()))
    assert default_duration_s(Circle(), Params()) == pytest.approx(run_in(Circle(), Params()).s + 2 * 2.0)


def test_registry_and_make_path():
    assert PATHS.names() == ("circle", "steps", "square", "diamond", "eight")
    assert make_path("circle", radius_m=0.05).radius_m == 0.05
    with pytest.raises(ValueError, match="does not apply"):
        make_path("steps", radius_m=0.05)
    with pytest.raises(ValueError, match="side_m"):
        Square(side_m=0.0)

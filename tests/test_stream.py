"""Streamed records: a long run's trace goes to disk as it runs, bit for bit the in-memory run's, in bounded memory."""

import json
import subprocess
import sys

import numpy as np
import pytest

import xytable
from xytable.cli import main
from xytable.sim import stream


@pytest.fixture
def small_chunks(monkeypatch):
    """Chunks and releases far shorter than a run, so that every boundary is crossed many times."""
    monkeypatch.setattr(stream, "CHUNK_SAMPLES", 10007)
    monkeypatch.setattr(stream, "RELEASE_SAMPLES", 5003)


@pytest.mark.parametrize("engine", ["fast", "python"])
@pytest.mark.parametrize(("path", "compensator"), [("circle", "nn"), ("steps", "nn"), ("eight", "feedforward")])
def test_a_streamed_trace_is_the_in_memory_trace_bit_for_bit(tmp_path, small_chunks, engine, path, compensator):
    kw = {"duration_s": 12.0, "compensator": compensator, "engine": engine}
    memory = xytable.run(path, **kw)
    streamed = xytable.run(path, **kw, record_to=tmp_path / "trace")
    for name, a in memory.trace.as_dict().items():
        assert np.array_equal(a, getattr(streamed.trace, name), equal_nan=True), name
    record = np.load(tmp_path / "trace" / "record.npy")  # an ordinary .npy, read back by numpy
    names = json.loads((tmp_path / "trace" / "columns.json").read_text())["record.npy"]
    assert np.array_equal(record[:, names.index("x_pos_m")], memory.trace.pos[:, 0])
    ref = np.load(tmp_path / "trace" / "reference.npy", mmap_mode="r")
    assert np.array_equal(ref[:, 1], memory.trace.ref[:, 1])


def test_a_streamed_run_reports_its_window_and_the_whole_run(tmp_path, small_chunks, monkeypatch):
    monkeypatch.setattr(stream, "WINDOW_S", 6.0)  # three revolutions of the default circle
    memory = xytable.run("circle", duration_s=20.0)
    streamed = xytable.run("circle", duration_s=20.0, record_to=tmp_path / "trace")
    m = streamed.metrics
    start = memory.run_in.s + 5 * 2.0  # the last three whole revolutions after the run-in
    assert m["window"]["from_s"] == pytest.approx(start, abs=1e-3) and m["evaluated_revolutions"] == 3
    whole = m["whole_run"]
    assert whole["rms_tracking_error_m"] == pytest.approx(memory.metrics["rms_tracking_error_m"], rel=1e-12)
    assert whole["axes"]["y"]["max_tracking_error_m"] == memory.metrics["axes"]["y"]["max_tracking_error_m"]
    window = xytable.run("circle", duration_s=20.0).trace  # the same revolutions, evaluated in memory
    sel = (window.t >= m["window"]["from_s"]) & (window.t < m["window"]["from_s"] + 3 * 2.0)  # whole revolutions
    r = np.hypot(*(window.pos[sel] - m["fitted_centre_m"]).T)
    assert m["circular_deviation_m"] == pytest.approx(r.max() - r.min(), rel=1e-9)


def test_a_failed_streamed_run_leaves_no_file(tmp_path):
    with pytest.raises(ValueError, match="on the mujoco plant"):
        xytable.run("circle", duration_s=5.5, plant="analytic", record_to=tmp_path / "a")
    with pytest.raises(ValueError, match="which MuJoCo computes"):
        xytable.run("circle", duration_s=5.5, friction="frictionloss", record_to=tmp_path / "b")
    with pytest.raises(ValueError, match="outside the"):
        xytable.run("circle", duration_s=5.5, radius_m=0.2, record_to=tmp_path / "c")
    assert list(tmp_path.iterdir()) == []
    xytable.run("circle", duration_s=0.5, record_to=tmp_path / "d", metrics=False)
    with pytest.raises(ValueError, match=r"already holds reference\.npy"):  # an earlier run is never overwritten
        xytable.run("circle", duration_s=0.5, record_to=tmp_path / "d", metrics=False)


def test_the_cli_streams_long_runs_and_refuses_formats_that_do_not_apply(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "circle", "--duration", "6", "--stream", "--out", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in (out / "trace").iterdir()) == ["columns.json", "record.npy", "reference.npy"]
    assert not (out / "trace.npz").exists()
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["window"]["note"].startswith("a streamed run") and "whole_run" in doc
    assert main(["run", "circle", "--stream", "--format", "csv", "--out", str(tmp_path / "x")]) == 2
    assert "a streamed run writes its trace as trace/record.npy" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


PEAK = """
import sys, xytable
def status(key):
    return next(int(l.split()[1]) * 1024 for l in open("/proc/self/status") if l.startswith(key + ":"))
xytable.run("circle", duration_s=1.0, metrics=False)
open("/proc/self/clear_refs", "w").write("5")  # the peak from here on is the run's own
base = status("VmRSS")
xytable.run("circle", duration_s=float(sys.argv[1]), **({"record_to": sys.argv[2]} if len(sys.argv) > 2 else {}))
print(status("VmHWM") - base)
"""


def _growth(duration_s: float, directory) -> int:
    proc = subprocess.run(
        [sys.executable, "-c", PEAK, str(duration_s), str(directory)],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    return int(proc.stdout)


def test_a_streamed_runs_memory_does_not_grow_with_its_length(tmp_path):
    """2 and 8 minutes streamed: what the run holds is its 60 s window and metrics, whatever its length.  In
    memory the 6 minutes between them would be 1.44 million samples, 288 MB of record and reference."""
    short, long = _growth(120.0, tmp_path / "a"), _growth(480.0, tmp_path / "b")
    in_memory = (480.0 - 120.0) * 4000 * stream.BYTES_PER_SAMPLE
    assert long - short < 0.25 * in_memory, (short, long)  # 30 MB of run-to-run noise either way

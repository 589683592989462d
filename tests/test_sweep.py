"""Sweeps: a grid or random samples of a scenario, one table, cached per run, resumable after SIGKILL, on Ray."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from xytable.cli import main
from xytable.control.nn_weights import load_weights

FEEDS = [0.05, 0.08, 0.12, 0.16, 0.2, 0.25, 0.3, 0.35]
SPEC = """\
[path]
name = "circle"

[sweep]
"path.feed_m_s" = [{feeds}]
"compensator.name" = ["none", "nn"]
"""


def _spec(tmp_path, feeds=FEEDS, extra=""):
    path = tmp_path / "spec.toml"
    path.write_text(SPEC.format(feeds=", ".join(map(str, feeds))) + extra)
    return path


def _sweep(*argv, cwd):
    return subprocess.run(
        [sys.executable, "-m", "xytable.cli", "sweep", *argv], capture_output=True, text=True, cwd=cwd, timeout=600
    )


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    """8 feeds x none, nn x two radii: 32 runs, the two radii given on the command line."""
    tmp = tmp_path_factory.mktemp("sweep")
    spec = _spec(tmp)
    out = tmp / "out"
    assert main(["sweep", str(spec), "--sweep", "path.radius_m=0.02,0.05", "--out", str(out), "--quiet"]) == 0
    return spec, out, pd.read_parquet(out / "results.parquet")


def test_a_feed_by_compensator_by_radius_sweep_writes_its_table_and_figures(grid):
    _, out, table = grid
    assert len(table) == 32 and (table["status"] == "ok").all()
    assert set(table["compensator.name"]) == {"none", "nn"} and sorted(set(table["path.feed_m_s"])) == FEEDS
    assert {"circular_deviation_m", "max_reversal_spike_m", "rms_tracking_error_m"} <= set(table.columns)
    assert table["max_reversal_spike_m"].notna().all()
    csv = pd.read_csv(out / "results.csv", keep_default_na=False, na_values=[""])
    numbers = table.select_dtypes("number").columns
    pd.testing.assert_frame_equal(csv[numbers], table[numbers], check_dtype=False)  # the CSV's floats are exact
    assert csv["compensator.name"].tolist() == table["compensator.name"].tolist()
    assert (out / "max_reversal_spike_m_vs_path_feed_m_s.png").stat().st_size > 20_000
    entries = [json.loads(p.read_text()) for p in (out / "cache").glob("*.json")]  # each records its scenario
    assert all({"path", "plant", "controller", "compensator", "run"} <= set(e["scenario"]) for e in entries)
    digests = {e["scenario"]["compensator"]["name"]: e["scenario"]["compensator"]["weights_digest"] for e in entries}
    assert digests == {"none": "", "nn": load_weights().digest}
    # the network cuts the spike on the fast feeds of the large circle
    fast = table[(table["path.radius_m"] == 0.05) & (table["path.feed_m_s"] == 0.3)].set_index("compensator.name")
    assert fast.loc["nn", "max_reversal_spike_m"] < 0.6 * fast.loc["none", "max_reversal_spike_m"]


def test_a_second_sweep_runs_nothing_again(grid, capsys):
    spec, out, table = grid
    assert main(["sweep", str(spec), "--sweep", "path.radius_m=0.02,0.05", "--out", str(out), "--quiet"]) == 0
    assert "32 runs: 32 from the cache, 0 run now" in capsys.readouterr().out
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet"), table)


def test_a_sweep_killed_by_sigkill_resumes_without_losing_or_repeating_a_run(grid, tmp_path):
    spec, _, table = grid
    out = tmp_path / "killed"
    argv = [
        sys.executable,
        "-m",
        "xytable.cli",
        "sweep",
        str(spec),
        "--sweep",
        "path.radius_m=0.02,0.05",
        "--workers",
        "1",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    cache = out / "cache"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(cache.glob("*.json"))) < 6:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(list(cache.glob("*.json")))
    assert 6 <= done_before < 32, "killed part-way"
    assert list(tmp_path.glob(".killed.xytable-*")), "the killed run's staging is left beside --out"
    resumed = _sweep(str(spec), "--sweep", "path.radius_m=0.02,0.05", "--out", str(out), cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert f"32 runs: {done_before} from the cache, {32 - done_before} run now" in resumed.stdout
    assert len(list(cache.glob("*.json"))) == 32 and not list(cache.glob(".*.tmp"))
    assert not list(tmp_path.glob(".killed.*")), "the resumed run removes the staging it took over"
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet"), table)


def test_ray_gives_the_local_backends_table(grid, tmp_path):
    pytest.importorskip("ray")
    spec = _spec(tmp_path, feeds=[0.1, 0.3])
    local, ray = tmp_path / "local", tmp_path / "ray"
    assert main(["sweep", str(spec), "--out", str(local), "--quiet"]) == 0
    proc = _sweep(str(spec), "--backend", "ray", "--workers", "2", "--out", str(ray), "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    pd.testing.assert_frame_equal(pd.read_parquet(ray / "results.parquet"), pd.read_parquet(local / "results.parquet"))
    assert json.loads((ray / "sweep.json").read_text())["backend"] == "ray"


def test_a_failing_run_is_a_row_with_its_error_and_the_sweep_goes_on(tmp_path, capsys):
    spec = _spec(tmp_path, feeds=[0.1], extra='"path.radius_m" = [0.05, 0.3]\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    table = pd.read_csv(tmp_path / "o" / "results.csv")
    bad = table[table["path.radius_m"] == 0.3]
    assert len(bad) == 2 and (bad["status"] == "error").all()
    assert bad["error"].str.contains("outside the \\+-0.15 m travel").all()
    assert (table[table["path.radius_m"] == 0.05]["status"] == "ok").all()
    assert "4 runs: 0 from the cache, 2 run now, 2 failed" in capsys.readouterr().out  # refused before running


def test_random_samples_are_seeded(tmp_path):
    extra = '[sweep.random]\nn = 3\nseed = 7\n"plant.scale" = [0.8, 1.2]\n'
    spec = _spec(tmp_path, feeds=[0.2], extra=extra)
    for name in ("a", "b"):
        assert main(["sweep", str(spec), "--out", str(tmp_path / name), "--quiet"]) == 0
    a, b = (pd.read_csv(tmp_path / n / "results.csv") for n in "ab")
    assert len(a) == 6 and a["plant.scale"].between(0.8, 1.2).all() and a["plant.scale"].nunique() == 3
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.parametrize(
    ("extra", "argv", "message"),
    [
        ('"path.radius" = [0.05]\n', [], "spec.toml:7: path.radius: unknown key; did you mean path.radius_m?"),
        ('"path.radius_m" = ["big"]\n', [], "path.radius_m must be a finite number, got 'big'"),
        ('"path.radius_m" = []\n', [], "spec.toml:7: sweep.path.radius_m must be a non-empty list"),
        ("", ["--sweep", "controller.kp=4,6"], "controller.kp: unknown key; did you mean controller.kp_per_s?"),
        ("", ["--sweep", "controller.kp_per_s=four"], "--sweep controller.kp_per_s: 'four' is not a float"),
    ],
)
def test_a_bad_sweep_is_refused_with_status_2_and_nothing_written(tmp_path, extra, argv, message):
    spec = _spec(tmp_path, feeds=[0.1], extra=extra)
    proc = _sweep(str(spec), *argv, "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml"]


def test_ray_missing_names_the_extra_and_exits_2(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if not installed: import ray raises ImportError
    out = tmp_path / "out"
    assert main(["sweep", str(_spec(tmp_path)), "--backend", "ray", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--backend ray needs ray, which is not installed: pip install 'xytable[ray]'" in err and not out.exists()


BASE = 'path.name = "steps"\nrun.duration_s = 4.0\nplant.model = "analytic"\n'


@pytest.mark.parametrize(
    ("spec", "extra", "message"),
    [
        ('[sweep]\n"compensator.name" = ["none", "dob", "nosuchlaw"]\n', [], r":5: sweep\.compensator\.name: unknown"),
        ('[sweep]\n"plant.friction" = ["karnopp", "sticky"]\n', [], r"sweep\.plant\.friction: unknown friction law"),
        ('[sweep.random]\nn = 3\nseed = 2.5\n"path.amplitude_m" = [0.005, 0.01]\n', [], r"sweep\.random\.seed: seed"),
        ('[sweep.random]\nn = 3\nseed = -4\n"path.amplitude_m" = [0.005, 0.01]\n', [], r"sweep\.random\.seed: seed"),
        ("", ["--sweep", "path.amplitude_m=0.004,0.006,"], r"item 3 is empty"),
        ("", ["--sweep", "path.amplitude_m=0.004,0.006", "--address", "10.0.0.9:6379"], r"--address .* --backend ray"),
    ],
    ids=["unknown compensator", "unknown friction", "seed 2.5", "seed -4", "empty item", "address without ray"],
)
def test_a_sweep_uses_or_refuses_every_value_before_any_point_runs(tmp_path, capsys, spec, extra, message):
    """Values that no point could use are bad input, named by the file's line, status 2, nothing written: not a
    row of errors among the points that ran, nor an item or option dropped without a word."""
    (tmp_path / "s.toml").write_text(BASE + spec)
    assert main(["sweep", str(tmp_path / "s.toml"), *extra, "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "o").exists()

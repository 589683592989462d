"""Bounded everywhere: each finding of the review that measured xytable off its test suite, as the user typed it.

Each CLI case runs in a clean directory and must exit with its status, name
the value, file or option at fault, print no traceback, and leave the
directory as it found it.  The signals' cases are in ``test_bounded_signals.py``.
"""

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import run_cli

import xytable
from xytable.cli import main
from xytable.control.nn_weights import default_weights_path
from xytable.core.budget import cores
from xytable.engine.plants import MujocoPlant

SEVEN_KEYS = [
    "path.radius_m",
    "path.frequency_hz",
    "plant.scale",
    "run.seed",
    "controller.kp_per_s",
    "controller.kv_rad_s",
    "controller.ti_s",
]


def _inputs(d):
    """The files the cases read, made in the working directory before each case."""
    grid = "\n".join(f'"{k}" = [{", ".join(str(1 + i) for i in range(10))}]' for k in SEVEN_KEYS)
    (d / "grid.toml").write_text(f"[sweep]\n{grid}\n")
    (d / "random.toml").write_text('[sweep.random]\nn = 1000000000\n"plant.scale" = [0.8, 1.2]\n')
    (d / "refused.toml").write_text('[sweep]\n"controller.kv_rad_s" = [5000, 6000]\n')
    os.mkfifo(d / "fifo")
    with open(d / "sparse.csv", "wb") as f:  # 3 GB that costs no disk
        f.write(b"t,x,y\n")
        f.truncate(3 << 30)
    t = np.linspace(0, 2, 400)
    huge = np.column_stack([t, 1e300 * np.cos(np.pi * t), 1e300 * np.sin(np.pi * t)])
    np.savetxt(d / "huge.csv", huge, delimiter=",", header="t,x,y", comments="")
    doc = json.loads(default_weights_path().read_text())
    doc["W2"][0][0] = 1e300
    (d / "w300.json").write_text(json.dumps(doc))


OUT = ["--out", "out"]
CASES = [  # (row of the table, argv, status, message)
    (
        "work",
        ["sweep", "grid.toml", *OUT],
        2,
        r"the sweep \(10 x 10 x 10 x 10 x 10 x 10 x 10 points x 1 repeats in "
        r"all\) is 10,000,000 runs, more than the limit of 10,000; give --max-runs 10000000 if it is meant",
    ),
    ("work", ["sweep", "random.toml", *OUT], 2, r"1,000,000,000 runs, more than the limit of 10,000"),
    (
        "work",
        ["video", "circle", "--workers", "1000", "--out", "v.mp4"],
        2,
        r"--workers 1000 is more than \d+ "
        r"\(4 per core",
    ),
    ("work", ["video", "circle", "--workers", "100000", "--out", "v.mp4"], 2, r"--workers 100000 is more than"),
    ("work", ["bench", "--rounds", "1000000000"], 2, r"--rounds must be at most 100, got 1000000000"),
    (
        "work",
        ["compare", "--repeats", "1000", "--duration", "60", *OUT],
        2,
        r"the comparison \(1 circle\(s\) x 7 "
        r"rows x 1000 repeats\): 7,000 runs, 1,680,000,000 samples in all, would hold about 338 GiB at once, more "
        r"than [\d.]+ GiB \(50% of this machine's",
    ),
    (
        "work",
        ["compare", "--repeats", "20", "--duration", "6", "--max-runs", "10", *OUT],
        2,
        r"the comparison "
        r"\(1 circle\(s\) x 7 rows x 20 repeats\) is 140 runs, more than the limit of 10; give --max-runs 140",
    ),
    ("files", ["run", "circle", "--config", "/dev/zero", *OUT], 2, r"scenario file /dev/zero is a character device"),
    ("files", ["sweep", "/dev/zero", *OUT], 2, r"/dev/zero is a character device"),
    (
        "files",
        ["compare", "--compensator", "feedforward", "--nominal", "/dev/zero", *OUT],
        2,
        r"--nominal.*/dev/zero "
        r"is a character device",
    ),
    ("files", ["identify", "--from-csv", "/dev/zero", *OUT], 2, r"the log /dev/zero is a character device"),
    ("files", ["circular-test", "--from-csv", "/dev/zero", "--radius", "0.1", *OUT], 2, r"/dev/zero is a character"),
    (
        "files",
        ["circular-test", "--from-csv", "sparse.csv", "--radius", "0.1", *OUT],
        2,
        r"sparse\.csv is 3072 MiB, "
        r"more than the 512 MiB allowed",
    ),
    ("files", ["run", "circle", "--config", "fifo", *OUT], 2, r"fifo is a FIFO \(named pipe\)"),
    ("files", ["identify", "--from-csv", "fifo", *OUT], 2, r"the log fifo is a FIFO"),
    ("files", ["run", "circle", "--compensator", "nn", "--weights", "fifo", *OUT], 2, r"--weights fifo: .*is a FIFO"),
    ("files", ["run", "circle", "--config", ".", *OUT], 2, r"the scenario file \. is a directory"),
    (
        "short",
        ["run", "circle", "--stream", "--duration", "1.5", *OUT],
        2,
        r"--duration 1\.5: .*the shortest "
        r"duration that works is 5\.09\d* s",
    ),
    (
        "breakaway",
        ["run", "circle", "--drift-pct", "1e9", "--duration", "6", *OUT],
        2,
        r"--drift-pct 1000000000\.0: "
        r".*could never break away",
    ),
    (
        "breakaway",
        ["run", "circle", "--drift-pct", "5000", "--drift-t0-s", "1e6", *OUT],
        2,
        r"--drift-pct 5000\.0, "
        r"--drift-t0-s 1000000\.0: .*never break away",
    ),
    (
        "breakaway",
        ["run", "circle", "--ripple-pct", "99", "--friction-scale", "20", *OUT],
        2,
        r"--friction-scale "
        r"20\.0, --ripple-pct 99\.0: .*never break away",
    ),
    ("internal", ["compare", "--duration", "0.5", *OUT], 2, r"--duration 0\.5: .*shortest duration that works"),
    ("internal", ["bench", "--duration", "1e9"], 2, r"--duration 1e\+09: a bench run is held in memory: at most 600 s"),
    (
        "internal",
        ["circular-test", "--from-csv", "huge.csv", "--radius", "0.1", *OUT],
        2,
        r"huge\.csv: a coordinate "
        r"of 1e\+300 m",
    ),
    (
        "blame",
        ["run", "circle", "--velocity-filter-s", "0.05", "--sensors", "encoder", *OUT],
        2,
        r"--velocity-filter-s "
        r"0\.05: .*velocity filter .* stable without it.*longest filter these gains take is about 0\.0\d+ s",
    ),
    (
        "blame",
        ["run", "circle", "--friction-param", "static_pos_n=1", *OUT],
        2,
        r"drop_pos_n 2\.1 N is above "
        r"static_pos_n 1 N",
    ),
    (
        "blame",
        ["run", "circle", "--friction-spread-pct", "1e9", *OUT],
        2,
        r"--friction-spread-pct 1000000000\.0: must "
        r"be in \[0, 30\]",
    ),
    (
        "blame",
        ["run", "circle", "--compensator", "nn", "--weights", "w300.json", *OUT],
        2,
        r"w300\.json: W2\[0, 0\] "
        r"is 1e\+300",
    ),
    ("blame", ["run", "circle", "--kp", "1e-300", *OUT], 2, r"--kp 1e-300: .*raise kp or kv: gains this small"),
    ("blame", ["run", "circle", "--kv-x", "1e-12", *OUT], 2, r"--kv-x 1e-12: .*raise kp or kv"),
    (
        "statuses",
        ["sweep", "refused.toml", *OUT],
        2,
        r"every one of the 2 points is refused; the first, "
        r"\{'controller.kv_rad_s': 5000\}: .*unstable",
    ),
    ("statuses", ["identify", "--from-csv", ".", *OUT], 2, r"the log \. is a directory"),
]


@pytest.mark.parametrize(("row", "argv", "status", "message"), CASES, ids=[f"{c[0]}-{i}" for i, c in enumerate(CASES)])
def test_each_finding_ends_with_its_status_naming_the_value_and_leaves_nothing(
    tmp_path, monkeypatch, row, argv, status, message
):
    monkeypatch.chdir(tmp_path)
    _inputs(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    got, _, err = run_cli(argv)  # argparse's own refusals too (SystemExit)
    assert got == status, err
    assert re.search(message, err), err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no output, log or staging directory


def test_train_threads_are_bounded_by_the_cores(tmp_path, monkeypatch, capsys):
    pytest.importorskip("torch")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(["train", "--quick", "--threads", "100000"])
    assert exc.value.code == 2
    assert f"threads 100000 is more than {4 * cores()}" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "board").write_text("a file")
    with pytest.raises(SystemExit) as exc:
        main(["train", "--quick", "--tensorboard", "board"])
    assert exc.value.code == 2 and "board exists and is not a directory" in capsys.readouterr().err


def test_a_sweep_whose_every_run_fails_exits_1_with_the_table(tmp_path, monkeypatch):
    """Points that build but whose runs fail: the table says why, and the status says none ran."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text('[run]\nduration_s = 6.0\n[sweep]\n"controller.kv_rad_s" = [1400, 1600]\n')
    code, _, err = run_cli(["sweep", "s.toml", "--out", "out", "--quiet"])
    assert code == 1
    assert "every one of the 2 runs failed" in err
    assert (tmp_path / "out" / "results.csv").is_file()


def test_a_loop_with_no_crossover_is_analysed_not_an_error(tmp_path):
    """`loop --kv 1e9` was an internal error shown as bad input; the loop is unstable, and the report says so."""
    code, out, _ = run_cli(["loop", "--kv", "1e9", "--out", str(tmp_path / "l")])
    assert code == 0
    assert "UNSTABLE" in out
    assert (tmp_path / "l" / "nyquist.png").is_file()


def test_a_streamed_run_too_short_leaves_no_directory(tmp_path):
    with pytest.raises(ValueError, match=r"shortest duration that works is 5\.09"):
        xytable.run("circle", duration_s=1.5, record_to=tmp_path / "a" / "b" / "c")
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- internal errors are bugs: status 1


def test_a_bug_inside_a_run_exits_1_with_one_line_and_writes_nothing(tmp_path, monkeypatch):
    """A deliberately broken law: its ValueError is xytable's bug, not the input's, so it is not status 2."""
    from xytable.sim import result

    def broken(*_a, **_k):
        raise ValueError("a broken law's own ValueError")

    monkeypatch.setattr(result, "tracking_metrics", broken)
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(["run", "circle", "--duration", "6", "--out", "out", "--quiet"])
    assert code == 1
    assert re.search(r"xytable: internal error at test_bounded\.py:\d+: ValueError: a broken law's own ValueError", err)
    assert "XYTABLE_DEBUG=1" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setenv("XYTABLE_DEBUG", "1")
    code, _, err = run_cli(["run", "circle", "--duration", "6", "--out", "out", "--quiet"])
    assert code == 1
    assert "Traceback" in err
    assert list(tmp_path.iterdir()) == []


BROKEN_LAW = """
import xytable
from xytable.physics.friction import FRICTION_LAWS
from xytable.physics.karnopp import KARNOPP, karnopp_force

def kernel(ctx, p, s, v, f, x, m, dt):
    if abs(v) > 0.01:
        raise ValueError("the kernel's own bug")
    return karnopp_force(ctx, p, s, v, f, x, m, dt)

FRICTION_LAWS.add(xytable.FrictionLaw(name="broken", kernel=kernel, params=KARNOPP.params,
                                      level_offsets=KARNOPP.level_offsets))
"""
BROKEN_LAW_RUN = [
    "run",
    "circle",
    "--friction",
    "broken",
    "--engine",
    "python",
    "--duration",
    "6",
    "--out",
    "o",
    "--quiet",
]


@pytest.mark.parametrize("engine", ["python", "fast"])
def test_a_broken_friction_law_is_its_own_fault_of_status_1(tmp_path, engine):
    """A user's law whose kernel raises ValueError inside the run: status 1, not 2, and not xytable's bug; the
    message names the law and its line, the same on both engines."""
    argv = [e if e != "python" else engine for e in BROKEN_LAW_RUN]
    code, _, err = run_cli(argv, cwd=tmp_path, in_process=False, setup=BROKEN_LAW, timeout=300)
    assert code == 1, err
    assert "the friction law 'broken' on " in err and "raised ValueError: the kernel's own bug at <string>:" in err
    assert "internal error" not in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- the API as strict as the CLI


def test_two_simulations_cannot_share_one_plant():
    plant = MujocoPlant(xytable.Params())
    s1 = xytable.Simulation("circle", plant=plant, duration_s=2.0)
    with pytest.raises(ValueError, match="stepped by another open Simulation"):
        xytable.Simulation("circle", plant=plant, duration_s=2.0)
    s1.step_samples(10)
    assert s1.samples_done == 10
    s1.close()
    with xytable.Simulation("circle", plant=plant, duration_s=2.0) as s2:
        with pytest.raises(RuntimeError, match="no sample has run yet"):
            s2.result()
        with pytest.raises(TypeError, match="two forces in N"):
            s2.step(("1", "2"))
        with pytest.raises(TypeError, match="two forces in N"):
            s2.step((1.0, True))


def test_an_unclosed_simulation_is_silent_at_exit():
    code = "import xytable\ns = xytable.Simulation('circle', duration_s=2.0)\ns.step_samples(5)\n"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr


def test_api_arguments_are_checked_when_made():
    from xytable.batch import run_batch
    from xytable.envs.table import XYTableEnv

    with pytest.raises(TypeError, match="Params has no group 'nonsense'"):
        xytable.Params().with_changes(nonsense={"a": 1})
    with pytest.raises(TypeError, match=r"Params.controller has no field 'kp'"):
        xytable.Params().with_changes(controller={"kp": 1})
    with pytest.raises(TypeError, match="run_batch takes Scenarios; item 0 is a str"):
        run_batch(["circle"])
    with pytest.raises(ValueError, match=r"run.duration_s must be a finite number, got nan"):
        xytable.Scenario.from_names("circle", duration_s=float("nan"))
    with pytest.raises(ValueError, match="reward_scale_per_m must be a finite number"):
        XYTableEnv(reward_scale_per_m=float("nan"))
    with pytest.raises(ValueError, match=r"friction_scale_range 39: .*never break away"):
        XYTableEnv(friction_scale_range=(38, 39))
    with pytest.raises(ValueError, match=r"friction_spread_pct 1e\+09: .*must be in \[0, 30\]"):
        XYTableEnv(friction_spread_pct=1e9)


def test_help_lists_only_what_the_command_takes(capsys):
    with pytest.raises(SystemExit):
        main(["compare", "--help"])
    assert "--weights" not in capsys.readouterr().out


def test_the_clis_marginal_peak_is_at_most_50_bytes_a_sample_over_what_the_run_holds():
    """xytable run with metrics, figures and trace.npz, 40 s against 160 s: 530-570 B a recorded sample before
    the figures drew envelopes one at a time, the metrics summed their fits a block at a time and the npz was
    written in blocks; 238-240 B since, over the 200 B the run then held (its record and reference).  The
    record gained the estimated velocity (16 B): the run holds 216 B, and the CLI peaks at 256."""
    from xytable.bench.memory_bench import cli_marginal
    from xytable.engine.trace import BYTES_PER_SAMPLE

    assert cli_marginal(160.0) <= BYTES_PER_SAMPLE + 50.0


def test_an_identified_law_with_an_unknown_key_and_a_nul_in_a_name_are_bad_input(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    doc = {"law": "karnopp", "axes": {"x": {"karnopp": {"bogus": 1.0}}, "y": {"karnopp": {"bogus": 1.0}}}}
    (tmp_path / "id.json").write_text(json.dumps(doc))
    code, _, err = run_cli(["run", "circle", "--compensator", "model", "--nominal", "id.json", *OUT])
    assert code == 2
    assert "karnopp.bogus is not one of its parameters" in err
    (tmp_path / "s.toml").write_text('[path]\nname = "circle"\n[compensator]\nname = "nn"\nweights = "a\\u0000b"\n')
    code, _, err = run_cli(["run", "--config", "s.toml", *OUT])
    assert code == 2
    assert "cannot read" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["id.json", "s.toml"]


def test_a_tool_that_fails_while_rendering_is_status_1_not_bad_input(tmp_path, monkeypatch):
    """ffmpeg ending with an error is the machine's, not the input's (2) and not xytable's bug."""
    from xytable.video import video

    monkeypatch.setattr(
        video,
        "_ffmpeg",
        lambda tmp, **_: subprocess.Popen(["sh", "-c", "cat > /dev/null; exit 3"], stdin=subprocess.PIPE),
    )
    monkeypatch.chdir(tmp_path)
    status, _, err = run_cli(["video", "steps", "--duration", "0.3", "--fps", "10", "--out", "v.mp4", "--quiet"])
    assert status == 1, err
    assert "xytable: error: ffmpeg failed with status 3" in err and "internal error" not in err
    assert list(tmp_path.iterdir()) == []

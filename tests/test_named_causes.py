"""Bad input named before the work, and divergences blamed on their cause: each finding of the bounded-work
review as a case, with values of its own (not the review's).

Each refusal runs in a clean working directory and must exit 2, name what
the user gave (the option, the file and its key), print no traceback, stay
a few lines long, and leave the directory as it found it.
"""

import json
import os
import re
import resource
import socket
import subprocess
import sys

import numpy as np
import pytest
from conftest import run_cli

import xytable
from xytable.control.nn_weights import default_weights_path
from xytable.core.validate import InputError, brief
from xytable.physics.variation import Variation

HUGE = "7" * 350  # an integer past the largest float, written out

COMPENSATOR = """
from dataclasses import dataclass
import xytable

@dataclass(frozen=True)
class Push:
    force_n: float = 1e9

def push(ctx, p, s, sig):
    return ctx[p]

PUSH = xytable.CompensatorLaw(name="push", kernel=push, params=Push(), reads=())
"""


def _inputs(d):
    """The files the cases read, made in the working directory before each case."""
    (d / "deep.toml").write_text("x = " + "[" * 3000 + "]" * 3000 + "\n")
    (d / "sweep_deep.toml").write_text('[sweep]\n"path.radius_m" = ' + "[" * 3000 + "]" * 3000 + "\n")
    (d / "radius.toml").write_text(f"[path]\nradius_m = {HUGE}\n")
    (d / "seed.toml").write_text(f"[run]\nseed = {2**64}\n")
    (d / "sweep_seed.toml").write_text(f'[sweep]\n"run.seed" = [3, {2**70}]\n')
    (d / "kt.toml").write_text("[log]\nkt = -2.5\n")
    (d / "lf_deep.toml").write_text("[log]\nkt = " + "[" * 3000 + "]" * 3000 + "\n")
    (d / "small.toml").write_text('[sweep]\n"path.radius_m" = [0.04, 0.05]\n[run]\nduration_s = 6\n')
    doc = json.loads(default_weights_path().read_text())
    (d / "loud.json").write_text(json.dumps({**doc, "output_scale_n": 3e9}))
    (d / "push.py").write_text(COMPENSATOR)
    (d / "blank.toml").write_text('[compensator]\nname_y = "  "\n')
    (d / "w3.json").write_text(json.dumps({**doc, "W3": [[0.5]], "b3": [0.0]}))
    (d / "twice.json").write_text('{"W1": [[0]], ' + json.dumps(doc)[1:])
    (d / "random_nothing.toml").write_text('[sweep]\n"path.radius_m" = [0.05]\n[sweep.random]\nn = 3\n')
    os.symlink("selfloop", d / "selfloop")
    columns = [f"c{i}" for i in range(18_000)]
    (d / "wide.csv").write_text(",".join(columns) + "\n" + ",".join("1" for _ in columns) + "\n")


OUT = ["--out", "out"]
GIF = ["--out", "c.gif"]
CASES = [  # (finding, argv, message)
    # 1: work bounded before it starts
    (
        "gif",
        ["video", "circle", "--duration", "200", "--fps", "90", "--size", "1600x900", "--compare", "none,nn", *GIF],
        r"a GIF of 18,000 frames of 3200x900 pixels .* would hold about [\d.]+ GiB at once.*write an \.mp4",
    ),
    ("ray", ["sweep", "small.toml", "--backend", "ray", "--address", "127.0.0.1:9", *OUT], r"Connection refused"),
    ("ray", ["sweep", "small.toml", "--backend", "ray", "--address", "headnode", *OUT], r"'headnode': give HOST:PORT"),
    # 2: values near the float limits, deep nesting and oversized integers in files
    (
        "floats",
        ["run", "circle", "--ripple-pct", "3", "--ripple-wavelength-m", "1e-9", *OUT],
        r"--ripple-wavelength-m 1e-09: must be in \[1e-06, 1000\] m",
    ),
    ("floats", ["run", "circle", "--ripple-pct", "3", "--ripple-wavelength-m", "5e4", *OUT], r"got 50000"),
    ("files", ["run", "circle", "--config", "deep.toml", *OUT], r"deep\.toml: TOML nested too deeply"),
    ("files", ["sweep", "sweep_deep.toml", *OUT], r"sweep_deep\.toml: TOML nested too deeply"),
    ("files", ["run", "circle", "--config", "radius.toml", *OUT], r"radius\.toml:2: .*an integer of 350 digits"),
    ("files", ["run", "circle", "--config", "seed.toml", *OUT], r"seed\.toml:2: run\.seed .*64 bits at most"),
    ("files", ["sweep", "sweep_seed.toml", *OUT], r"sweep_seed\.toml:2: .*64 bits at most, got one of 22 digits"),
    (
        "files",
        ["identify", "--from-csv", "nolog.csv", "--log-format", "kt.toml", *OUT],
        r"kt\.toml: \[log\] kt must be a positive finite number, got -2\.5",
    ),
    ("files", ["identify", "--from-csv", "nolog.csv", "--log-format", "lf_deep.toml", *OUT], r"nested too deeply"),
    # 3: output names checked as they will be staged
    ("names", ["run", "circle", "--out", "n" * 245], r"is 245 bytes; xytable writes it under a staging name 18"),
    ("names", ["video", "circle", "--out", "v" * 230 + ".mp4"], r"is 234 bytes; .* at most 223 bytes"),
    # 4: causes named before the run
    (
        "cause",
        ["run", "circle", "--radius", "0.05", "--frequency", "3", *OUT],
        r"--frequency 3\.0: the circle reference accelerates at up to 17\.77 m/s\^2 on X, so its 16\.92 kg need "
        r"300\.[56] N, more than the amplifier's 142\.1 N",
    ),
    ("cause", ["circular-test", "--radius", "0.05", "--feed", "20", *OUT], r"--radius 0\.05, --feed 20: .*need"),
    ("cause", ["circular-test", "--feed", "2000", *OUT], r"--feed 2000: the circle path repeats every"),
    (
        "cause",
        ["run", "circle", "--velocity-estimator", "observer", "--estimator-bandwidth-hz", "1500", *OUT],
        r"one code of the paper sensors \(through its observer velocity at 1500 Hz\) moves the velocity loop's "
        r"command by [\d.]+ N at once, more than the amplifier's whole range .*the estimator's bandwidth",
    ),
    (
        "cause",
        ["run", "circle", "--sensors", "encoder", "--encoder-counts", "100", *OUT],
        r"--encoder-counts 100: .*one code of the encoder sensors .* 541\.3 N at once.*more encoder counts",
    ),
    # 8: messages that name what the user gave, in the command's own words
    ("words", ["run", "circle", "--frequency", "1e-200", *OUT], r"^xytable: error: --frequency 1e-200: the path's"),
    ("words", ["video", "circle", "--duration", "5e6", "--out", "v.mp4"], r"shorten --duration$"),
    ("words", ["compare", "--duration", "5e6", *OUT], r"shorten --duration$"),
    ("words", ["compare-plants", "--duration", "5e6"], r"^xytable: error: --duration 5e\+06: .*shorten --duration$"),
    ("words", ["run", "circle", "--kp", HUGE, *OUT], r"got 7{40}\.\.\.\(350 characters\)\.\.\.7{20}$"),
    ("words", ["reproduce", "--circle-duration", "4e6", *OUT], r"^xytable: error: --circle-duration 4e\+06: "),
    ("words", ["reproduce", "--steps-duration", "0.01", *OUT], r"^xytable: error: --steps-duration 0\.01: .*1 s$"),
    ("words", ["circular-test", "--from-csv", "wide.csv", "--radius", "0.1", *OUT], r"a header of 114,889 char"),
    # found by scripts/fuzz_inputs.py: each with a value of its own
    (
        "fuzz",
        ["run", "circle", "--drift-t0-s", "30", *OUT],
        r"--drift-t0-s 30\.0 does nothing without a non-zero --drift-pct",
    ),
    ("fuzz", ["run", "circle", "--friction-seed", "9", *OUT], r"without a non-zero --friction-spread-pct"),
    ("fuzz", ["run", "circle", "--velocity-filter-s", "0.002", *OUT], r"does nothing without --sensors encoder"),
    ("fuzz", ["run", "circle", "--friction-scale", "3e7", *OUT], r"--friction-scale 30000000\.0: must be at most"),
    ("fuzz", ["run", "circle", "--config", "blank.toml", *OUT], r"compensator\.name_y must be a compensator's name"),
    ("fuzz", ["run", "circle", "--compensator", "nn", "--weights", "w3.json", *OUT], r"W3 is not a layer of"),
    ("fuzz", ["run", "circle", "--compensator", "nn", "--weights", "twice.json", *OUT], r"key 'W1' is given twice"),
    ("fuzz", ["compare", "--compensator", "nn,,none", *OUT], r"--compensator 'nn,,none': item 2 is empty"),
    ("fuzz", ["video", "circle", "--compare", "nn,", "--out", "v.mp4"], r"--compare 'nn,': item 2 is empty"),
    ("fuzz", ["sweep", "small.toml", "--sweep", "=0.1,0.2", *OUT], r"--sweep '=0\.1,0\.2': write KEY=V1,V2"),
    ("fuzz", ["sweep", "small.toml", "--sweep", "outputs.format=npz,csv", *OUT], r"outputs\.format says where"),
    ("fuzz", ["sweep", "random_nothing.toml", *OUT], r"\[sweep\.random\] gives no key to draw"),
    ("fuzz", ["circular-test", "--radius", "1e306", *OUT], r"--radius 1e\+306, --feed 0\.314159: the circle's freq"),
    (
        "fuzz",
        ["circular-test", "--from-csv", "nolog.csv", "--radius", "0.1", "--centre", "5e4,0", *OUT],
        r"--centre 5e4,0",
    ),
    ("fuzz", ["identify", "--experiment", "stribeck", "--mass-kg", "3e9", *OUT], r"--mass-kg 3e9: at most 100000 kg"),
    ("fuzz", ["run", "steps", "--plant", "analytic", "--duration", "700", *OUT], r"--duration 700 \(past 600 s, str"),
    ("fuzz", ["train", "--quick", "--friction", "frictionless", "--out", "w.json"], r"no slip force to learn"),
    ("fuzz", ["train", "--quick", "--friction_axis", "y", "--out", "w.json"], r"--friction-axis y gives the data of x"),
    ("fuzz", ["train", "--steps", "5", "--samples", HUGE, "--out", "w.json"], r"would hold about inf GiB at once"),
    ("fuzz", ["train", "--quick", "--out", "selfloop"], r"--out selfloop is a dangling symbolic link"),
    ("fuzz", ["bench", "--quick", "--out", "selfloop"], r"--out selfloop is a dangling symbolic link"),
]


@pytest.mark.parametrize(("finding", "argv", "message"), CASES, ids=[f"{c[0]}-{i}" for i, c in enumerate(CASES)])
def test_each_finding_is_refused_naming_what_was_given_and_writes_nothing(
    tmp_path, monkeypatch, finding, argv, message
):
    if finding == "ray":
        pytest.importorskip("ray")
    monkeypatch.chdir(tmp_path)
    _inputs(tmp_path)
    (tmp_path / "nolog.csv").write_text("t,x,force\n0,0,0\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    status, _, err = run_cli(argv)
    assert status == 2, err
    last = err.strip().splitlines()[-1]
    assert re.search(message, last), err
    assert "Traceback" not in err and len(last) < 1600
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no output, staging or MUJOCO_LOG.TXT


@pytest.mark.parametrize(
    ("argv", "cause"),
    [
        (["--compensator", "nn", "--weights", "loud.json"], r"the compensator's output reached [\d.e+]+ N, past the "),
        (["--compensator", "push.py:PUSH", "--engine", "python"], r"the compensator's output reached 1e\+09 N"),
        (["--compensator", "push.py:PUSH", "--engine", "fast"], r"the compensator's output reached 1e\+09 N"),
    ],
)
def test_a_divergence_that_a_compensator_drives_is_blamed_on_it_not_the_gains(tmp_path, monkeypatch, argv, cause):
    monkeypatch.chdir(tmp_path)
    _inputs(tmp_path)
    status, _, err = run_cli(["run", "circle", "--duration", "6", *argv, *OUT])
    assert status == 2, err
    assert re.search(cause, err) and "check the gains" not in err and "the gains kp" not in err, err
    assert not (tmp_path / "out").exists()


def test_an_overshoot_past_a_reference_at_the_travels_end_is_blamed_on_the_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    status, _, err = run_cli(["run", "square", "--side", "0.2997", *OUT])
    assert status == 2, err
    assert re.search(r"the reference comes within 0\.15 mm of the travel's end, so the table's overshoot left", err)
    assert "check the gains" not in err


def test_a_path_inside_the_amplifier_runs_and_the_gains_are_still_blamed_where_they_are_at_fault(tmp_path):
    # just under the force bound: 0.1 m at 1.4 Hz needs 131 N of the 142 N
    assert run_cli(["run", "circle", "--frequency", "1.4", "--out", tmp_path / "o"])[0] == 0
    status, _, err = run_cli(["run", "circle", "--kv", "1400", "--duration", "6", "--out", tmp_path / "p"])
    assert status == 2 and "the gains kp/kv/ti" in err, err


def test_a_streamed_run_past_the_address_space_limit_is_refused_before_any_file(tmp_path):
    limit = 2_500_000_000  # bytes: the interpreter, numpy and MuJoCo take about 0.3 GB of it

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    argv = [sys.executable, "-m", "xytable.cli", "run", "circle", "--duration", "3000", "--out", "o"]
    env = {**os.environ, "MUJOCO_GL": "osmesa"}
    proc = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, preexec_fn=cap, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert re.search(r"12,000,000 samples maps 2\.59 GB of files, .*limited to 2\.5 GB \(ulimit -v\)", proc.stderr)
    assert list(tmp_path.iterdir()) == []


def test_an_output_that_is_a_link_to_a_directory_is_written_through_it(tmp_path):
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to("real")
    for extra in ([], ["--force"]):  # into the empty directory, then replacing xytable's own
        status, _, err = run_cli(["run", "circle", "--duration", "6", "--out", tmp_path / "link", *extra])
        assert status == 0, err
        assert (tmp_path / "link").is_symlink() and (tmp_path / "real" / "metrics.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]  # no staging left beside


def test_an_export_into_a_directory_not_yet_made_is_written_with_the_output(tmp_path):
    ref = tmp_path / "refs" / "x" / "circle.csv"
    argv = ["identify", "--experiment", "circle", "--export-reference", ref, "--out", tmp_path / "o"]
    status, _, err = run_cli(argv)
    assert status == 0, err
    assert ref.is_file() and (tmp_path / "o" / "identified.json").is_file()
    assert ref.read_text().startswith("t_s,x_ref_m,x_ref_vel_m_s")


def test_the_api_refuses_what_the_cli_refuses():
    with pytest.raises(InputError, match=r"ripple_wavelength_m must be in \[1e-06, 1000\] m"):
        Variation(ripple_pct=2.0, ripple_wavelength_m=2e-7)
    with pytest.raises(InputError, match=r"nested too deeply"):
        xytable.Scenario.from_toml("[path]\nradius_m = " + "[" * 4000 + "]" * 4000)
    with pytest.raises(InputError, match=r"radius_m must be a finite number, got an integer of 350 digits"):
        xytable.Scenario.from_toml(f"[path]\nradius_m = {HUGE}")
    with pytest.raises(InputError, match=r"the path's default duration_s .* stream it to disk \(record_to=\)"):
        xytable.Scenario.from_names("circle", frequency_hz=1e-9)


def test_a_message_names_a_long_value_by_its_ends_and_stays_short():
    assert brief("got " + "9" * 500) == "got " + "9" * 40 + "...(500 characters)..." + "9" * 20
    assert len(brief(" ".join(["word"] * 2000))) < 1600
    text = "a path /tmp/x/y.csv and 1e+300"
    assert brief(text) == text


def test_the_ray_check_times_out_within_its_bound(monkeypatch):
    from xytable.sweep import runner

    def silent(address, timeout):
        assert timeout == runner.RAY_CONNECT_TIMEOUT_S
        raise TimeoutError

    monkeypatch.setattr(socket, "create_connection", silent)
    with pytest.raises(InputError, match=r"cannot reach 10\.0\.0\.9:6379 within 10 s \(no answer\)"):
        runner.check_ray_address("10.0.0.9:6379")
    assert np.isfinite(runner.RAY_CONNECT_TIMEOUT_S)


@pytest.mark.parametrize(
    ("servo", "refused", "runs"),
    [  # the thresholds docs/reliability.md states: one code over the amplifier's whole range, 2 x 142.1 N
        ({"kv_rad_s": 1681.0}, True, False),
        ({"kv_rad_s": 1679.0}, False, False),
        ({"sensors": "encoder", "encoder_counts_per_rev": 190}, True, False),
        ({"sensors": "encoder", "encoder_counts_per_rev": 191}, False, False),
        ({"velocity_estimator": "observer", "estimator_bandwidth_hz": 670.0}, True, False),
        ({"velocity_estimator": "observer", "estimator_bandwidth_hz": 660.0}, False, False),
        ({"velocity_estimator": "observer", "estimator_bandwidth_hz": 600.0}, False, True),
    ],
)
def test_one_code_past_the_amplifiers_range_is_refused_at_the_documented_thresholds(servo, refused, runs):
    import dataclasses

    from xytable.analysis.stability import check_codes
    from xytable.physics.params import Params

    p = Params()
    p = dataclasses.replace(p, controller=dataclasses.replace(p.controller, **servo))
    if refused:
        with pytest.raises(InputError, match=r"one code of the .* whole range of 2 x 142\.1 N"):
            check_codes(p)
    else:
        check_codes(p)
    if runs:  # below the bound a run is left to the run-time watch, and this one runs
        assert xytable.run("circle", params=p, duration_s=3.0, metrics=False).duration_s == 3.0

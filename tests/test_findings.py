"""Every finding of the reliability review, as a case: refused with status 2, named, and nothing written.

Each case is ``(finding, argv, message)``: the command line, run in a clean
working directory, must exit 2 with ``message`` (a regex) on stderr, no
traceback, and leave that directory as it found it (no ``MUJOCO_LOG.TXT``,
no staging directory, no half-written output).  The signals (findings 2 and
4) are in ``test_interrupts.py``, the memory bound (12) in ``test_stream.py``,
the up-front output checks (3) also in ``test_outputs.py``.
"""

import json
import re
from dataclasses import dataclass

import mujoco
import numpy as np
import pytest
from conftest import run_cli

import xytable
from xytable import FrictionLaw, offsets
from xytable.control.nn_weights import default_weights_path
from xytable.core.law import Words
from xytable.engine.errors import MujocoWarningError

CIRCLE_CSV = "t,x,y\n" + "".join(
    f"{t:.4f},{0.1 * np.cos(np.pi * t):.6f},{0.1 * np.sin(np.pi * t):.6f}\n" for t in np.arange(0, 2.2, 0.01)
)


def _files(d):
    """The few input files the cases read, made in the working directory before each case."""
    (d / "bom.csv").write_text(CIRCLE_CSV, encoding="utf-8-sig")
    (d / "zero.csv").write_text("t,x,y\n" + "".join(f"{t:.2f},0,0\n" for t in np.arange(0, 2.2, 0.01)))
    (d / "deep.json").write_text("[" * 100_000)
    (d / "latin1.json").write_bytes(b'{"version": "\xe9"}')
    doc = json.loads(default_weights_path().read_text())
    (d / "vtrue.json").write_text(json.dumps({**doc, "version": True}))
    (d / "arch.json").write_text(json.dumps({**doc, "architecture": {**doc["architecture"], "layers": [5, 6, 1]}}))
    with open(d / "huge.json", "wb") as f:  # sparse: 100 MB that costs no disk
        f.truncate(100 << 20)


OUT = ["--out", "out"]
CASES = [
    # 1: unstable loops refused up front, limit cycles caught at run time
    (1, ["run", "circle", "--kv", "5000", "--duration", "4.5", *OUT], r"unstable with kp 6/s, kv 5000 rad/s"),
    (1, ["run", "circle", "--ti", "1e-4", *OUT], r"unstable .*ti 0\.0001"),
    (1, ["run", "circle", "--kv", "1400", "--duration", "6", *OUT], r"limit cycle of saturation"),
    (1, ["run", "circle", "--kv", "2000", "--duration", "6", *OUT], r"--kv 2000\.0: on X, one code .* 338\.3 N"),
    # 3: outputs that cannot be, refused before the run
    (3, ["run", "circle", "--out", ""], r"--out '' is empty"),
    (3, ["run", "circle", "--out", "bom.csv"], r"--out bom\.csv exists and is not a directory"),
    (3, ["run", "circle", "--out", "bom.csv/x"], r"--out bom\.csv/x: cannot create or write in"),
    (3, ["circular-test", "--out", "x" * 300], r"more than the filesystem's 255"),
    (3, ["video", "circle", "--out", "clip.txt"], r"must end in \.mp4 or \.gif"),
    # 5: bounds before allocation
    (5, ["run", "circle", "--duration", "1e308", *OUT], r"duration_s 1e\+308 s is inf samples"),
    (5, ["run", "circle", "--duration", "1e9", *OUT], r"more than the limit of 345600000"),
    (5, ["run", "circle", "--duration", "1e-9", *OUT], r"under 4 samples"),
    (5, ["run", "circle", "--frequency", "1e-9", *OUT], r"more than the limit"),
    (5, ["circular-test", "--feed", "1e-6", *OUT], r"more than the limit"),
    (5, ["compare-plants", "--fine-substeps", "1000000000"], r"fine_substeps must be in 1\.\.1000"),
    # 6: references the loop cannot see
    (6, ["run", "circle", "--frequency", "1e6", "--duration", "1", *OUT], r"repeats every 1e-06 s, under 20 samples"),
    (6, ["run", "steps", "--period", "1e-6", *OUT], r"repeats every 1e-06 s"),
    # 7: outside the travel, blamed on the option
    (7, ["run", "circle", "--radius", "0.2", *OUT], r"outside the \+-0\.15 m travel: check radius_m = 0\.2"),
    (7, ["run", "circle", "--radius", "10", *OUT], r"reaches 10 m on X"),
    (7, ["run", "steps", "--amplitude", "0.2", *OUT], r"check amplitude_m = 0\.2"),
    # 8: training validated up front
    (8, ["train", "--quick", "--lr", "inf", "--out", "w.json"], r"lr must be a positive finite number"),
    (8, ["train", "--quick", "--lr", "1e308", "--out", "w.json"], r"lr must be .* up to 1e6, got 1e\+308"),
    (8, ["train", "--quick", "--lr_final_fraction", "nan", "--out", "w.json"], r"lr_final_fraction must be in 0\.\.1"),
    (8, ["train", "--quick", "--lr_final_fraction", "-1", "--out", "w.json"], r"lr_final_fraction must be in 0\.\.1"),
    (8, ["train", "--quick", "--input_scale_m_s", "inf", "--out", "w.json"], r"input_scale_m_s must be"),
    (8, ["train", "--quick", "--steps", "5", "--out", "w.json"], r"--quick sets .*do not give --steps"),
    (8, ["train", "--samples", "1", "--out", "w.json"], r"samples must be at least 6"),
    (8, ["train", "--quick", "--out", str(default_weights_path())], r"inside the xytable package"),
    # 9: what MuJoCo would have warned about, named up front; no MUJOCO_LOG.TXT (checked for every case)
    (9, ["run", "circle", "--friction-param", "viscous_pos_n_s_per_m=1e300", *OUT], r"viscous_pos_n_s_per_m = 1e\+300"),
    (
        9,
        ["run", "circle", "--friction-param", "static_pos_n=1e300", "--friction-param", "drop_pos_n=1", *OUT],
        r"static_pos_n = 1e\+300 N is at or above the amplifier's",
    ),
    (9, ["run", "circle", "--friction-scale", "40", *OUT], r"could never break away"),
    # 10: weights files
    (
        10,
        ["run", "circle", "--compensator", "nn", "--weights", "huge.json", *OUT],
        r"huge\.json is 100 MiB, more "
        r"than the 16 MiB allowed",
    ),
    (10, ["run", "circle", "--compensator", "nn", "--weights", "/dev/zero", *OUT], r"/dev/zero is a character device"),
    (10, ["run", "circle", "--compensator", "nn", "--weights", "deep.json", *OUT], r"deep\.json: JSON nested too"),
    (10, ["run", "circle", "--compensator", "nn", "--weights", "latin1.json", *OUT], r"latin1\.json: not UTF-8"),
    (10, ["run", "circle", "--compensator", "nn", "--weights", "vtrue.json", *OUT], r"vtrue\.json: unknown version"),
    (10, ["run", "circle", "--compensator", "nn", "--weights", "arch.json", *OUT], r"arch\.json: .*layers"),
    # 11: options that do not apply, and degenerate CSVs
    (11, ["circular-test", "--centre", "0,0", *OUT], r"--centre applies to a measured path only"),
    (11, ["circular-test", "--from-csv", "bom.csv", "--radius", "0.1", "--feed", "0.1", *OUT], r"--feed applies to a"),
    (
        11,
        ["circular-test", "--from-csv", "bom.csv", "--radius", "0.1", "--compensator", "nn", *OUT],
        r"--compensator does not apply",
    ),
    (11, ["run", "circle", "--weights", "vtrue.json", *OUT], r"--weights vtrue.json: weights are only used with nn"),
    (11, ["circular-test", "--from-csv", "zero.csv", "--radius", "0.1", *OUT], r"zero\.csv: every point is at"),
    (
        11,
        ["circular-test", "--from-csv", "bom.csv", "--radius", "0.1", "--centre", "nan,nan", *OUT],
        r"--centre must be finite, got 'nan,nan'",
    ),
    (11, ["run", "circle", "--stream", "--format", "csv", *OUT], r"a streamed run writes its trace as"),
    (11, ["circular-test", "--direction", "cw", *OUT], r"--direction applies to a ballbar export"),
    (11, ["circular-test", "--from-csv", "bom.csv", "--radius", "0.1", "--kp", "8", *OUT], r"--kp does not apply"),
]


@pytest.mark.parametrize(("finding", "argv", "message"), CASES, ids=[f"{c[0]}-{i}" for i, c in enumerate(CASES)])
def test_each_finding_is_refused_with_status_2_by_name_and_writes_nothing(
    tmp_path, monkeypatch, finding, argv, message
):
    monkeypatch.chdir(tmp_path)
    _files(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    status, _, err = run_cli(argv)  # argparse's own refusals too (SystemExit)
    assert status == 2, err
    assert re.search(message, err), err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing new: no output, log or staging


def test_a_bom_csv_is_read(tmp_path):
    (tmp_path / "bom.csv").write_text(CIRCLE_CSV, encoding="utf-8-sig")
    out = tmp_path / "out"
    code, _, err = run_cli(["circular-test", "--from-csv", tmp_path / "bom.csv", "--radius", "0.1", "--out", out])
    assert code == 0, err
    assert json.loads((out / "report.json").read_text())["conditions"]["source"].endswith("bom.csv")


@pytest.mark.parametrize("engine", ["fast", "python"])
@pytest.mark.parametrize(
    ("kw", "named"),
    [
        ({"params": xytable.Params}, "params"),
        ({"params": "paper"}, "params"),
        ({"weights": "nn.json"}, "weights"),
        ({"compensator": object()}, "compensator"),
        ({"radius_m": "0.1"}, "radius_m"),
        ({"radius_m": True}, "radius_m"),
        ({"duration_s": True}, "duration_s"),
        ({"duration_s": "3"}, "duration_s"),
    ],
)
def test_wrong_types_are_type_errors_naming_the_argument_on_both_engines(engine, kw, named):
    with pytest.raises(TypeError, match=named):
        xytable.run("circle", engine=engine, **kw)


@pytest.mark.parametrize("engine", ["fast", "python"])
@pytest.mark.parametrize("value", ["6", True, None, [6.0]])
def test_a_gain_that_is_not_a_real_number_is_refused_alike_on_both_engines(engine, value):
    with pytest.raises(TypeError, match=r"ControllerParams\.kp_per_s must be a real number"):
        xytable.run("circle", engine=engine, params=xytable.Params().with_changes(controller={"kp_per_s": value}))


def test_numpy_numbers_are_real_numbers():
    p = xytable.Params().with_changes(controller={"kp_per_s": np.float32(6.0), "kv_rad_s": np.int64(70)})
    assert xytable.run("circle", params=p, duration_s=0.5, metrics=False).trace.t.shape == (2000,)


def test_reproduce_exits_1_when_a_claim_fails(tmp_path):
    """A network with its output layer zeroed compensates nothing: the paper's claims about it fail."""
    doc = json.loads(default_weights_path().read_text())
    doc["W2"] = np.zeros_like(np.asarray(doc["W2"])).tolist()
    doc["b2"] = np.zeros_like(np.asarray(doc["b2"])).tolist()
    (tmp_path / "zero.json").write_text(json.dumps(doc))
    argv = ["reproduce", "--weights", str(tmp_path / "zero.json"), "--circle-duration", "6", "--steps-duration", "4"]
    code, _, err = run_cli([*argv, "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 1
    assert "claims that do not hold:" in err


@dataclass(frozen=True)
class Absurd:
    force_n: float = 1e30


(FORCE,) = offsets(Absurd, "force_n")


def absurd_friction(ctx: Words, p: int, s: int, v: float, f: float, x: float, m: float, dt: float) -> float:
    """A user's law with a typo in its units: nothing at rest, an absurd force once the axis moves."""
    return ctx[p + FORCE] if v > 0.0 else (-ctx[p + FORCE] if v < 0.0 else 0.0)


@pytest.mark.parametrize("engine", ["fast", "python"])
def test_a_mujoco_warning_is_an_error_with_mujocos_text_and_no_log_file(tmp_path, monkeypatch, engine):
    """Finding 9: MuJoCo's default handler wrote MUJOCO_LOG.TXT into the working directory."""
    monkeypatch.chdir(tmp_path)
    law = FrictionLaw(name="absurd", kernel=absurd_friction, params=Absurd())
    before = mujoco.MjLogConfig.get().logto_file
    with pytest.raises(MujocoWarningError, match=r"mjWARN_BADQACC .*: Nan, Inf or huge value in QACC .* friction"):
        xytable.run("circle", friction=law, engine=engine, duration_s=2.0, metrics=False)
    assert list(tmp_path.iterdir()) == []
    assert mujoco.MjLogConfig.get().logto_file == before  # the handler's config is restored after the run

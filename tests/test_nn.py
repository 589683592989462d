"""The friction network: training, the weights file, inference in the loop, and the paper's claims."""

import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import xytable
from xytable.cli import main
from xytable.cli.train import load_training
from xytable.control.nn import network_law
from xytable.control.nn_data import fit_report
from xytable.control.nn_weights import WeightsError, load_weights, weights_from_dict
from xytable.core.signals import SIGNALS, V_MEAS
from xytable.report.reproduce import reproduce


@pytest.fixture(scope="module")
def quick_weights(tmp_path_factory):
    path = tmp_path_factory.mktemp("nn") / "quick.json"
    w = load_training().main(["--quick", "--seed=3", f"--out={path}", f"--tensorboard={path.parent / 'tb'}"])
    return path, w


def kernel_outputs(weights, windows):
    """The network kernel in the loop, fed each window oldest first, on a context of its own."""
    law = network_law(weights)
    out = []
    for row in windows:
        params, state = law.param_words(), law.state_words()
        ctx = [*params, *state, *[0.0] * len(SIGNALS)]
        sig = len(params) + len(state)
        for x in row[::-1]:  # oldest first, so that the window is the row, newest first
            ctx[sig + V_MEAS] = float(x)
            y = law.kernel(ctx, 0, len(params), sig)
        out.append(y)
    return out


def test_training_without_torch_says_what_to_install(tmp_path):
    """torch is an extra: a run never needs it, and xytable train without it names the install."""
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['torch'] = None\n"
        "from xytable.cli import main\n"
        f"print(main(['train', '--quick', '--out={tmp_path / 'w.json'}']))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "2" and "xytable[train]" in out.stderr
    assert not (tmp_path / "w.json").exists()


def test_reproduce_runs_without_torch(tmp_path):
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['torch'] = None\n"
        "from xytable.cli import main\n"
        f"main(['reproduce', '--circle-duration', '5.5', '--steps-duration', '2', '--out', '{tmp_path / 'r'}'])\n"
        "assert 'torch' not in sys.modules or sys.modules['torch'] is None"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode in (0, 1), out.stderr  # 1: a claim fails on the short runs; it still ran
    assert (tmp_path / "r" / "summary.json").is_file()


def test_training_refuses_to_write_into_the_package(capsys):
    pkg = Path(xytable.__file__).parent / "data" / "friction_nn.json"
    assert main(["train", "--quick", f"--out={pkg}"]) == 2
    assert "inside the xytable package" in capsys.readouterr().err


def test_training_logs_its_loss_beside_the_weights_and_to_tensorboard(quick_weights):
    path, w = quick_weights
    rows = (path.parent / "quick.loss.csv").read_text().splitlines()
    assert rows[0] == "step,loss,lr" and len(rows) == 1 + 300  # --quick: 300 steps, one row each
    steps, losses, lrs = zip(*(map(float, r.split(",")) for r in rows[1:]), strict=True)
    assert steps == tuple(range(300)) and all(math.isfinite(x) and x > 0 for x in losses)
    assert lrs[0] == 0.01 and lrs[-1] < lrs[0]  # the cosine schedule
    assert np.mean(losses[-30:]) < 0.5 * np.mean(losses[:30])
    assert (path.parent / "quick.loss.png").stat().st_size > 10_000
    events = list((path.parent / "tb").glob("events.out.tfevents.*"))
    assert len(events) == 1 and events[0].stat().st_size > 1000
    assert w.meta["config"]["tensorboard"] is True  # no machine path in the weights file


def test_quick_training_lowers_the_loss_and_writes_a_valid_file(quick_weights):
    path, w = quick_weights
    doc = json.loads(path.read_text())
    assert doc["final_loss"] < 0.5 * doc["initial_loss"]
    assert doc["seed"] == 3 and doc["config"]["quick"] is True
    for key in ("architecture", "friction", "data", "fit", "format", "version"):
        assert key in doc
    again = load_weights(path)
    assert_allclose(again.layers[0][0], w.layers[0][0], rtol=0, atol=0)


def test_training_is_reproducible(quick_weights, tmp_path):
    w = load_training().main(["--quick", "--seed=3", f"--out={tmp_path / 'b.json'}"])
    assert_allclose(w.layers[0][0], quick_weights[1].layers[0][0], rtol=0, atol=0)


def test_python_forward_equals_torch():
    torch = pytest.importorskip("torch")
    w = load_weights()
    net = torch.nn.Sequential(torch.nn.Linear(5, 5), torch.nn.Tanh(), torch.nn.Linear(5, 1)).double()
    (w1, b1), (w2, b2) = w.layers
    with torch.no_grad():
        net[0].weight[:] = torch.tensor(w1)
        net[0].bias[:] = torch.tensor(b1)
        net[2].weight[:] = torch.tensor(w2)
        net[2].bias[:] = torch.tensor(b2)
    rng = np.random.default_rng(0)
    v = np.round(rng.uniform(-0.5, 0.5, (500, 5)) / 0.01) * 0.01
    with torch.no_grad():
        ref = net(torch.tensor(v / w.input_scale_m_s)).numpy()[:, 0] * w.output_scale_n
    assert_allclose(kernel_outputs(w, v), ref, rtol=0, atol=1e-6)
    assert_allclose(w.forward(v), ref, rtol=0, atol=1e-9)


def test_shipped_network_gives_the_floats_of_the_original_5_5_1_kernel():
    """The generic MLP kernel sums in the order the 5-5-1 kernel did: same floats, not merely close ones."""
    w = load_weights()
    (w1, b1), (w2, b2) = w.layers
    s = 1.0 / w.input_scale_m_s
    rows = [[float(x) * s for x in row] for row in w1]
    out_w = [float(x) * w.output_scale_n for x in w2[0]]
    out_b = float(b2[0]) * w.output_scale_n
    v = np.round(np.random.default_rng(5).uniform(-0.5, 0.5, (300, 5)) / 0.01) * 0.01
    expected = []
    for a, b, c, d, e in v:
        out = out_b
        for j in range(5):
            r = rows[j]
            out += out_w[j] * math.tanh(r[0] * a + r[1] * b + r[2] * c + r[3] * d + r[4] * e + float(b1[j]))
        expected.append(out)
    assert kernel_outputs(w, v) == expected


@pytest.mark.parametrize("hidden", ["10", "8,8"])
def test_other_architectures_train_and_run_on_both_engines(tmp_path, hidden):
    path = tmp_path / "w.json"
    load_training().main(["--quick", f"--hidden={hidden}", f"--out={path}"])
    w = load_weights(path)
    assert w.sizes == [5, *map(int, hidden.split(",")), 1]
    runs = [
        xytable.run("circle", compensator="nn", weights=w, engine=e, duration_s=1.0, metrics=False)
        for e in ("fast", "python")
    ]
    assert [r.engine for r in runs] == ["fast", "python"]
    np.testing.assert_array_equal(runs[0].trace.pos, runs[1].trace.pos)
    np.testing.assert_array_equal(runs[0].trace.u_c, runs[1].trace.u_c)
    assert np.any(runs[0].trace.u_c != 0.0)


def test_training_on_another_law_fits_that_law_and_says_so(tmp_path):
    """The network can learn a friction the plant does not have: LuGre's curve at 80% of its levels."""
    path = tmp_path / "w.json"
    w = load_training().main(["--quick", "--friction=lugre", "--friction_scale=0.8", f"--out={path}"])
    meta = json.loads(path.read_text())
    assert meta["friction"]["law"] == "lugre" and meta["friction"]["static_n"] == pytest.approx(0.8 * 3.8)
    assert meta["fit"]["static_force_n"] == pytest.approx(0.8 * 3.8)
    scaled = xytable.FRICTION_LAWS.get("lugre").scaled(0.8)
    v = np.array([[0.2] * 5, [-0.1] * 5])
    assert_allclose(w.forward(v), scaled.steady_state(v[:, 0], scaled.params), atol=0.4)  # quick: a rough fit
    nominal = fit_report(w)["rms_slip_error_n"]
    assert fit_report(w, friction=scaled)["rms_slip_error_n"] < nominal  # closer to what it learned


def test_training_refuses_an_unknown_law(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["train", "--quick", "--friction=teflon"])
    assert exc.value.code == 2 and "teflon" in capsys.readouterr().err


def test_weights_round_trip(tmp_path):
    w = load_weights()
    w.save(tmp_path / "w.json")
    again = load_weights(tmp_path / "w.json")
    for (wa, ba), (wb, bb) in zip(again.layers, w.layers, strict=True):
        assert_allclose(wa, wb, rtol=0, atol=0)
        assert_allclose(ba, bb, rtol=0, atol=0)
    assert again.meta["seed"] == w.meta["seed"]


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.update(W1=[[0.0] * 4] * 5), "W1 has shape"),
        (lambda d: d["b1"].__setitem__(2, float("nan")), "NaN"),
        (lambda d: d.pop("W2"), "missing key W2"),
        (lambda d: d.update(version=99), "unknown version"),
        (lambda d: d.update(version=True), "unknown version"),
        (lambda d: d.update(format="something"), "format"),
        (lambda d: d.update(input_scale_m_s=-1), "input_scale_m_s"),
        (lambda d: d["architecture"].update(layers=[5, 6, 1]), "W1 has shape"),
        (lambda d: d["architecture"].update(layers=[5, 5, 2]), "end in 1"),
        (lambda d: d["architecture"].update(layers=[5, True, 1]), "architecture.layers"),
        # every key is used or refused: an activation the engines do not compute, weights that are not numbers
        (lambda d: d["architecture"].update(hidden_activation="softsign"), r"hidden_activation is 'softsign'"),
        (lambda d: d["architecture"].update(output_activation="sigmoid"), r"output_activation is 'sigmoid'"),
        (lambda d: d["W2"][0].__setitem__(3, False), r"W2\[0\]\[3\] is False, not a number"),
        (lambda d: d["b1"].__setitem__(4, "-0.25"), r"b1\[4\] is '-0.25', not a number"),
        (lambda d: d["W1"][2].__setitem__(1, -(7**500)), r"W1\[2\]\[1\] is an integer of 423 digits"),
        (lambda d: d.update(input_scale_m_s=3**900), "input_scale_m_s must be a positive number up to 1e6"),
    ],
)
def test_bad_weights_are_refused(mutate, message):
    doc = load_weights().to_dict()
    mutate(doc)
    with pytest.raises(WeightsError, match=message):
        weights_from_dict(doc)


@pytest.mark.parametrize("content", ['{"format": "xytable-friction-nn"', "[1, 2]", '{"version": 1}'])
def test_bad_weights_file_exits_2_and_writes_nothing(tmp_path, capsys, content):
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    out = tmp_path / "out"
    code = main(["run", "circle", "--compensator", "nn", "--weights", str(bad), "--out", str(out)])
    assert code == 2 and "bad.json" in capsys.readouterr().err
    assert not out.exists()


def test_shipped_weights_fit_within_3_percent_of_fs():
    fit = fit_report(load_weights())
    assert fit["rms_slip_error_fraction_of_fs"] <= 0.03
    assert fit["samples_fast"] > 10000 and fit["samples_near_zero"] > 1000
    assert fit["rms_slip_error_near_zero_n"] > fit["rms_slip_error_n"]  # reported, not hidden


def test_reproduce_short_has_every_key(tmp_path):
    summary = reproduce(tmp_path / "rep", durations_s={"circle": 5.5, "steps": 2.0}, plant="analytic")
    names = {p.name for p in (tmp_path / "rep").iterdir()}
    assert {f"fig{n:02d}" for n in range(6, 14)} == {n[:5] for n in names if n.startswith("fig")}
    assert {"summary.json", "summary.md"} <= names
    for case in ("circle", "steps"):
        for comp in ("none", "model", "nn"):
            m = summary[case][comp]
            assert {"rms_tracking_error_m", "max_tracking_error_m", "axes"} <= set(m)
    assert {"circular_deviation_m", "max_reversal_spike_m"} <= set(summary["circle"]["nn"])
    assert {"rms_slip_error_n", "static_force_n"} <= set(summary["nn_fit"])
    written = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert written["claims"] == summary["claims"] and written["schema_version"] == 1
    assert written["provenance"]["sample_s"] == 250e-6 and "mujoco" in written["provenance"]


def test_paper_claims_hold_on_the_default_scenarios(tmp_path):
    summary = reproduce(tmp_path / "rep")
    failed = [k for k, ok in summary["claims"].items() if not ok]
    assert failed == []


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--n_profiles=50000000", "--steps=10"], r"n_profiles 50000000 x samples 2000 would hold about 7\.45e\+03"),
        (["--samples=300000000"], r"would hold about .* GiB at once"),
        (["--quick", "--batch=40000"], r"batch 40000 is more than the 31,872 windows of the data"),
        (["--steps=2000000"], r"steps 2000000 is more than 1,000,000"),
        (["--seed=-2"], r"seed must be >= 0"),
    ],
)
def test_training_is_bounded_before_any_data_are_made(tmp_path, capsys, argv, message):
    """Each axis of the work (profiles, samples, batch, steps) against the data and memory it implies: refused
    by name, status 2, before a sample is simulated (these would have taken hours or all the memory)."""
    from xytable.cli import main

    with pytest.raises(SystemExit) as exc:  # train/train.py's own parser refuses
        main(["train", *argv, f"--out={tmp_path / 'w.json'}"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert "data:" not in err and not (tmp_path / "w.json").exists()


def test_tensorboard_without_its_package_is_refused_before_the_data(tmp_path, capsys, monkeypatch):
    from xytable.cli import main

    monkeypatch.setitem(sys.modules, "tensorboard", None)
    with pytest.raises(SystemExit) as exc:
        main(["train", "--quick", f"--tensorboard={tmp_path / 'tb'}", f"--out={tmp_path / 'w.json'}"])
    assert exc.value.code == 2
    captured = capsys.readouterr()
    assert "xytable[train]" in captured.err and "data:" not in captured.out + captured.err

"""The friction network: training, the weights file, inference in the loop, and the paper's claims."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from xytable.cli import main
from xytable.compensator import NNCompensator, WeightsError, load_weights, weights_from_dict
from xytable.nn_data import fit_report
from xytable.reproduce import reproduce


@pytest.fixture(scope="module")
def quick_weights(tmp_path_factory):
    from train.train import main as train_main

    path = tmp_path_factory.mktemp("nn") / "quick.json"
    w = train_main(["--quick", "--seed=3", f"--out={path}"])
    return path, w


def test_quick_training_lowers_the_loss_and_writes_a_valid_file(quick_weights):
    path, w = quick_weights
    doc = json.loads(path.read_text())
    assert doc["final_loss"] < 0.5 * doc["initial_loss"]
    assert doc["seed"] == 3 and doc["config"]["quick"] is True
    for key in ("architecture", "friction", "data", "fit", "format", "version"):
        assert key in doc
    again = load_weights(path)
    assert_allclose(again.w1, w.w1, rtol=0, atol=0)


def test_training_is_reproducible(quick_weights, tmp_path):
    from train.train import main as train_main

    w = train_main(["--quick", "--seed=3", f"--out={tmp_path / 'b.json'}"])
    assert_allclose(w.w1, quick_weights[1].w1, rtol=0, atol=0)


def test_python_forward_equals_torch():
    torch = pytest.importorskip("torch")
    w = load_weights()
    net = torch.nn.Sequential(torch.nn.Linear(5, 5), torch.nn.Tanh(), torch.nn.Linear(5, 1)).double()
    with torch.no_grad():
        net[0].weight[:] = torch.tensor(w.w1)
        net[0].bias[:] = torch.tensor(w.b1)
        net[2].weight[:] = torch.tensor(w.w2)
        net[2].bias[:] = torch.tensor(w.b2)
    rng = np.random.default_rng(0)
    v = np.round(rng.uniform(-0.5, 0.5, (500, 5)) / 0.01) * 0.01
    with torch.no_grad():
        ref = net(torch.tensor(v / w.input_scale_m_s)).numpy()[:, 0] * w.output_scale_n
    comp = NNCompensator(w)
    loop_out = []
    for row in v:  # feed oldest first so the history is the row, newest first
        comp.reset()
        for x in row[::-1]:
            y = comp(float(x))
        loop_out.append(y)
    assert_allclose(loop_out, ref, rtol=0, atol=1e-6)
    assert_allclose(w.forward(v), ref, rtol=0, atol=1e-9)


def test_weights_round_trip(tmp_path):
    w = load_weights()
    w.save(tmp_path / "w.json")
    again = load_weights(tmp_path / "w.json")
    for a in ("w1", "b1", "w2", "b2"):
        assert_allclose(getattr(again, a), getattr(w, a), rtol=0, atol=0)
    assert again.meta["seed"] == w.meta["seed"]


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.update(W1=[[0.0] * 4] * 5), "W1 has shape"),
        (lambda d: d["b1"].__setitem__(2, float("nan")), "NaN"),
        (lambda d: d.pop("W2"), "missing keys W2"),
        (lambda d: d.update(version=99), "unknown version"),
        (lambda d: d.update(format="something"), "format"),
        (lambda d: d.update(input_scale_m_s=-1), "input_scale_m_s"),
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
    summary = reproduce(tmp_path / "rep", durations_s={"circle": 4.0, "steps": 2.0}, plant="analytic")
    names = {p.name for p in (tmp_path / "rep").iterdir()}
    assert {f"fig{n:02d}" for n in range(6, 14)} == {n[:5] for n in names if n.startswith("fig")}
    assert {"summary.json", "summary.md"} <= names
    for case in ("circle", "steps"):
        for comp in ("none", "model", "nn"):
            m = summary[case][comp]
            assert {"rms_tracking_error_m", "max_tracking_error_m", "axes"} <= set(m)
    assert {"circular_deviation_m", "max_reversal_spike_m"} <= set(summary["circle"]["nn"])
    assert {"rms_slip_error_n", "static_force_n"} <= set(summary["nn_fit"])
    assert json.loads((tmp_path / "rep" / "summary.json").read_text())["claims"] == summary["claims"]


def test_paper_claims_hold_on_the_default_scenarios(tmp_path):
    summary = reproduce(tmp_path / "rep")
    failed = [k for k, ok in summary["claims"].items() if not ok]
    assert failed == []

"""Training takes a Scenario: the plant's friction and the servo's sensors and estimator from a scenario file
(``--scenario``) or the run's options for those keys, the same data as the options they replace, bit for bit;
the old spellings read with a warning; bad input refused by name before any data are made."""

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

from xytable.analysis.identify import load_identified
from xytable.cli.train import load_training
from xytable.control.nn_data import dataset
from xytable.control.nn_weights import load_weights
from xytable.physics.friction import FRICTION_LAWS
from xytable.physics.karnopp import KARNOPP
from xytable.physics.params import ControllerParams, FrictionParams, Params

ROOT = Path(__file__).resolve().parent.parent
SHIPPED_SCENARIO = ROOT / "train" / "friction_nn.toml"
TINY = ["--steps", "5", "--n-profiles", "2", "--samples", "300", "--batch", "16", "--quiet"]
IDENTIFIED = {  # an identified.json of two axes that differ
    "law": "karnopp",
    "axes": {
        a: {"karnopp": {**dataclasses.asdict(FrictionParams()), "static_pos_n": s, "stribeck_neg_m_s": 0.12}}
        for a, s in (("x", 3.2), ("y", 4.4))
    },
}


def data_of(argv, out):
    """The training set (inputs in m/s, targets in N) that train.py makes for this command line."""
    train = load_training()
    cfg, target = train.setup([*argv, f"--out={out}"])
    return train.training_set(cfg, target)


def old_default_data(*, n_profiles=256, samples=2000, friction=None, axis=0, **controller):
    """The data as train.py made them before it took a Scenario: its Config's law, scaled by its
    friction_scale (1.0 unless given), its ControllerParams of the estimator fields, the axis' mass."""
    law = (friction or KARNOPP).scaled(controller.pop("scale", 1.0))
    x, y, _ = dataset(
        seed=0,
        n_profiles=n_profiles,
        samples=samples,
        friction=law,
        controller=ControllerParams(**controller),
        mass_kg=Params().axis_mass_kg[axis],
    )
    return x, y


def assert_same(a, b):
    assert all(np.array_equal(p, q) for p, q in zip(a, b, strict=True))


def test_the_shipped_networks_scenario_gives_its_training_data_bit_for_bit(tmp_path):
    """train/friction_nn.toml with the defaults gives the data of today's default config, bit for bit, at
    full size (256 x 2000: under a second); and the shipped file's own record agrees: its config, friction and
    data description, and its initial loss (a function of the data and the seed's initial weights) is
    reproduced to the last bit from the scenario's data."""
    torch = pytest.importorskip("torch")
    train = load_training()
    cfg, target = train.setup(["--scenario", str(SHIPPED_SCENARIO), f"--out={tmp_path / 'w.json'}"])
    via_scenario = train.training_set(cfg, target)
    assert len(via_scenario[0]) == 256 * (2000 - 4)
    assert_same(via_scenario, data_of([], tmp_path / "w.json"))  # today's default config
    assert_same(via_scenario, old_default_data())
    meta = load_weights().meta
    shared = [k for k in meta["config"] if k != "out"]  # the file records its name; this test writes elsewhere
    assert {k: meta["config"][k] for k in shared} == {k: getattr(cfg, k) for k in shared}
    assert target.law.name == "karnopp" and meta["friction"] == dataclasses.asdict(target.law.params)  # no "law" then
    for key in ("seed", "profiles", "samples_per_profile", "sample_s", "velocity_resolution_m_s"):
        assert meta["data"][key] == {"profiles": 256, "samples_per_profile": 2000}.get(key, meta["data"][key])
    assert target.controller == ControllerParams() and target.mass_kg == Params().axis_mass_kg[0]
    threads = torch.get_num_threads()
    torch.set_num_threads(cfg.threads)  # the shipped file's: a sum over threads rounds by their number
    try:
        torch.manual_seed(cfg.seed)
        x, y, _ = train.make_data(cfg, torch, target)
        model = train.make_model(cfg, torch)
        with torch.no_grad():
            first = (0.5 * torch.mean((y - model(x)) ** 2)).item()
    finally:
        torch.set_num_threads(threads)
    assert first == meta["initial_loss"]


@pytest.mark.parametrize(
    ("old", "new", "toml", "expected"),
    [
        (
            ["--velocity_estimator=kalman", "--estimator_disturbance"],
            ["--velocity-estimator", "kalman", "--estimator-disturbance"],
            '[controller]\nvelocity_estimator = "kalman"\nestimator_disturbance = true\n',
            {"velocity_estimator": "kalman", "estimator_disturbance": True},
        ),
        (
            ["--velocity_estimator", "kalman", "--estimator_friction", "--estimator_force_noise_n", "0.1"],
            ["--velocity-estimator", "kalman", "--estimator-friction", "--estimator-force-noise-n", "0.1"],
            '[controller]\nvelocity_estimator = "kalman"\nestimator_friction = true\nestimator_force_noise_n = 0.1\n',
            {"velocity_estimator": "kalman", "estimator_friction": True, "estimator_force_noise_n": 0.1},
        ),
        (
            ["--velocity_estimator=observer", "--estimator_disturbance", "--friction_axis=y"],
            ["--velocity-estimator", "observer", "--estimator-disturbance", "--friction-axis", "y"],
            '[controller]\nvelocity_estimator = "observer"\nestimator_disturbance = true\n',
            {"velocity_estimator": "observer", "estimator_disturbance": True, "axis": 1},
        ),
        (
            ["--friction=lugre", "--friction_scale=0.8"],
            ["--friction", "lugre", "--friction-scale", "0.8"],
            '[plant]\nfriction = "lugre"\nscale = 0.8\n',
            {"friction": FRICTION_LAWS.get("lugre"), "scale": 0.8},
        ),
    ],
    ids=["kalman-disturbance", "kalman-friction-noise", "observer-disturbance-y", "lugre-scaled"],
)
def test_the_scenario_gives_the_data_of_the_old_options(tmp_path, capsys, old, new, toml, expected):
    """Each servo and plant option train had of its own, by its old spelling (with a warning), by the run's
    option, and by a scenario file: the data train.py made with the old option, bit for bit."""
    (tmp_path / "s.toml").write_text(toml)
    axis = ["--friction-axis", "y"] if expected.get("axis") else []
    want = old_default_data(n_profiles=32, samples=1000, **expected)
    assert_same(data_of(["--quick", *old], tmp_path / "w.json"), want)
    assert "is spelt" in capsys.readouterr().err
    assert_same(data_of(["--quick", *new], tmp_path / "w.json"), want)
    assert_same(data_of(["--quick", "--scenario", str(tmp_path / "s.toml"), *axis], tmp_path / "w.json"), want)
    assert capsys.readouterr().err == ""


def test_an_identified_law_by_the_old_friction_option_by_nominal_and_by_the_file(tmp_path, capsys):
    """``--friction FILE.json --friction_axis y`` (the old form) is ``--nominal FILE.json --friction-axis y`` and
    a file's ``[compensator] nominal``: the data of the identified Y law, as train.py made them."""
    ident = tmp_path / "identified.json"
    ident.write_text(json.dumps(IDENTIFIED))
    (tmp_path / "s.toml").write_text(f'[compensator]\nnominal = "{ident}"\n')
    law = KARNOPP.with_params(FrictionParams(**load_identified(str(ident), "y")))
    want = old_default_data(n_profiles=32, samples=1000, friction=law, axis=1)
    assert_same(data_of(["--quick", f"--friction={ident}", "--friction_axis=y"], tmp_path / "w.json"), want)
    err = capsys.readouterr().err
    assert "--friction FILE.json is spelt --nominal FILE.json now" in err and "--friction_axis is spelt" in err
    assert_same(data_of(["--quick", "--nominal", str(ident), "--friction-axis", "y"], tmp_path / "w.json"), want)
    assert_same(data_of(["--quick", "--scenario", str(tmp_path / "s.toml"), "--friction-axis=y"], tmp_path / "w"), want)


def test_the_old_spellings_read_with_a_warning(capsys):
    train = load_training()
    p = train.make_parser()
    argv = ["--n_profiles=5", "--lr_final_fraction", "0.1", "--friction", "id.json", "--seed=1", "--friction_scale=2"]
    assert train.dashed(argv, p) == [
        "--n-profiles=5",
        "--lr-final-fraction",
        "0.1",
        "--nominal",
        "id.json",
        "--seed=1",
        "--friction-scale=2",
    ]
    err = capsys.readouterr().err
    for old, new in (("--n_profiles", "--n-profiles"), ("--friction_scale", "--friction-scale")):
        assert f"xytable train: {old} is spelt {new} now; the old spelling goes in the next release" in err
    options = [a for a in p._actions if a.option_strings and a.dest != "help"]
    assert all("_" not in s for a in options for s in a.option_strings)  # every option spelt with dashes


def test_the_weights_file_records_its_scenario_and_data_which_train_it_again(tmp_path):
    """The file records the scenario keys it was trained on (and the data's SHA-256): those keys, as a scenario
    file, give the same data again."""
    out = tmp_path / "w.json"
    argv = [*TINY, "--velocity-estimator", "kalman", "--estimator-disturbance", "--friction", "lugre"]
    assert run_cli(["train", *argv, "--out", out])[0] == 0
    meta = json.loads(out.read_text())
    keys = meta["scenario"]["keys"]
    assert keys["plant.friction"] == "lugre" and keys["controller.estimator_disturbance"] is True
    assert meta["scenario"]["axis"] == "x" and meta["scenario"]["file"] == ""
    tables: dict = {}
    for dotted, value in keys.items():
        table, _, key = dotted.partition(".")
        tables.setdefault(table, {})[key] = value
    import tomli_w

    (tmp_path / "again.toml").write_text(tomli_w.dumps(tables))
    train = load_training()
    again = data_of([*TINY, "--scenario", str(tmp_path / "again.toml")], tmp_path / "w2.json")
    assert train.data_digest(*again) == meta["data"]["sha256"]
    assert_same(again, data_of(argv, tmp_path / "w2.json"))


@pytest.mark.parametrize(
    ("argv", "files", "message"),
    [
        (["--scenario", "nope.toml"], {}, r"cannot read the scenario file 'nope\.toml'"),
        (["--scenario", "s.toml"], {"s.toml": '[plant]\nfrictoin = "lugre"\n'}, r"s\.toml:2: plant\.frictoin: unkno"),
        (
            ["--scenario", "s.toml"],
            {"s.toml": "[path]\nradius_m = 0.05\n"},
            r"s\.toml:2: path\.radius_m = 0\.05 does nothing for training",
        ),
        (
            ["--scenario", "s.toml"],
            {"s.toml": '[compensator]\nname = "nn"\n'},
            r"s\.toml:2: compensator\.name = 'nn' does nothing for training",
        ),
        (
            ["--scenario", "s.toml"],
            {"s.toml": "[controller]\nkp_per_s = 4.0\n"},
            r"s\.toml:2: controller\.kp_per_s = 4\.0 does nothing for training",
        ),
        (["--kp", "4"], {}, r"unrecognized arguments: --kp 4"),
        (["--friction", "teflon"], {}, r"--friction teflon: unknown friction law 'teflon'"),
        (["--friction-y", "lugre"], {}, r"--friction-y does nothing when training X"),
        (["--friction-axis", "y"], {}, r"--friction-axis y gives the data of x"),
        (["--sensors", "encoder"], {}, r"--sensors encoder with the measured velocity"),
        (["--nominal", "id.json", "--friction", "lugre"], {"id.json": json.dumps(IDENTIFIED)}, r"give one"),
        (["--nominal", "bad.json"], {"bad.json": '{"law": "lugre"}'}, r"--nominal bad\.json: .*not an identified"),
        (
            ["--scenario", "s.toml"],
            {
                "s.toml": '[compensator]\nnominal = "id.json"\nnominal_digest = "ab12"\n',
                "id.json": json.dumps(IDENTIFIED),
            },
            r"s\.toml: compensator\.nominal_digest: recorded ab12, but id\.json now gives [0-9a-f]{64}: the file",
        ),
        (["--friction", "frictionless"], {}, r"friction frictionless has no slip force to learn"),
    ],
)
def test_bad_input_is_refused_by_name_before_any_data(tmp_path, monkeypatch, argv, files, message):
    monkeypatch.chdir(tmp_path)
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    status, out, err = run_cli(["train", *TINY, *argv, "--out", "w.json"])
    assert status == 2, err
    last = err.strip().splitlines()[-1]
    assert re.search(message, last), err
    assert "Traceback" not in err and "data:" not in out
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(files)

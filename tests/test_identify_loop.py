"""The loop's simulation-error fit (`identify --fit loop`): the truth recovered from closed-loop circle logs, the
laws that cannot be recovered refused, and compensators set or trained on the identified law."""

import dataclasses
import json
import re

import numpy as np
import pytest
from test_identify import TRUTH

import xytable
from xytable import FrictionParams, Params
from xytable.cli import main
from xytable.control.nn import network_law
from xytable.control.nn_weights import load_weights
from xytable.paths import make_path
from xytable.paths.logged import Logged
from xytable.physics.karnopp import KARNOPP
from xytable.physics.lugre import LUGRE, LuGreParams
from xytable.physics.model import load_model, substeps_per_sample
from xytable.sim.experiment import IDENTIFY_CIRCLE
from xytable.sim.fit_loop import fit_loop, twin
from xytable.sim.run import run

ENCODER = Params().with_changes(controller={"sensors": "encoder"})
PLANT = tuple(KARNOPP.with_params(p) for p in TRUTH)
LUGRE_TRUTH = (  # neither is the law's default, from which the fit starts
    LuGreParams(
        static_n=3.5,
        coulomb_n=1.5,
        stribeck_m_s=0.1,
        stiffness_n_per_m=2e5,
        damping_n_s_per_m=1500,
        viscous_n_s_per_m=0.5,
    ),
    LuGreParams(
        static_n=3.0,
        coulomb_n=1.8,
        stribeck_m_s=0.05,
        stiffness_n_per_m=5e4,
        damping_n_s_per_m=1000,
        viscous_n_s_per_m=0.3,
    ),
)


def _circle_fit(truth: tuple, law: str = "karnopp", **circle: float) -> dict:
    path = make_path("circle", **(circle or IDENTIFY_CIRCLE))
    friction = tuple((LUGRE if law == "lugre" else KARNOPP).with_params(p) for p in truth)
    log = run(path, params=ENCODER, friction=friction, duration_s=3 * path.period_s, metrics=False).trace
    return fit_loop(path, log.pos_meas, params=ENCODER, law=law)


@pytest.fixture(scope="module")
def karnopp_fit():
    return _circle_fit(TRUTH)


def test_the_loop_fit_recovers_each_axis_and_direction_from_a_circle(karnopp_fit):
    """From Table 1's law, on the identification circle's encoder log: Fs, dF and B within 3%, x_cr within 10%."""
    for axis, truth in zip("xy", TRUTH, strict=True):
        fit = karnopp_fit[axis]
        for name, value in fit["params"].items():
            tol = 0.10 if name.startswith("stribeck") else 0.03
            assert abs(value / getattr(truth, name) - 1) <= tol, (axis, name, value, getattr(truth, name))
            assert abs(value - getattr(truth, name)) <= fit["ci95"][name], (axis, name, value, fit["ci95"][name])
        assert fit["roughness"] < 0.25 and fit["residual_rms_m"] < 20e-9  # the encoder's 19 nm code


def test_where_the_circle_is_too_slow_for_b_the_interval_says_so():
    """On the paper's circle (0.31 m/s) Y-'s exponential (x_cr 0.25 m/s) has not died out, B trades against it and
    comes out up to ~3% off; on a 0.3 Hz one (0.19 m/s) up to ~10%.  The intervals widen to cover the truth."""
    for hz in (0.5, 0.3):
        fits = _circle_fit(TRUTH, radius_m=0.1, frequency_hz=hz)
        for axis, truth in zip("xy", TRUTH, strict=True):
            for name, value in fits[axis]["params"].items():
                assert abs(value - getattr(truth, name)) <= fits[axis]["ci95"][name], (hz, axis, name, value)


def test_lugre_presliding_stiffness_and_damping_are_recovered():
    """sigma0 and sigma1 from the bristles' presliding at the circle's reversals, with the rest of the law."""
    fits = _circle_fit(LUGRE_TRUTH, "lugre")
    for axis, truth in zip("xy", LUGRE_TRUTH, strict=True):
        for name, value in fits[axis]["params"].items():
            tol = 0.10 if name in ("stiffness_n_per_m", "damping_n_s_per_m", "stribeck_m_s") else 0.03
            assert abs(value / getattr(truth, name) - 1) <= tol, (axis, name, value)
            assert abs(value - getattr(truth, name)) <= fits[axis]["ci95"][name], (axis, name, value)


def test_the_papers_sensors_are_refused_not_fitted(tmp_path, capsys):
    """With 0.25 mm and 1 cm/s codes in the loop, the log is set by the quantizers' switching: refused, exit 2."""
    out = tmp_path / "id"
    assert main(["identify", "--experiment", "circle", "--sensors", "paper", "--out", str(out)]) == 2
    assert "does not respond smoothly" in capsys.readouterr().err
    assert not out.exists()


def test_a_users_log_with_its_reference_gives_what_the_experiment_gives(tmp_path, capsys):
    """The experiment's log.csv, read back with the log's servo options, fits the same law as the experiment."""
    common = ["--sensors", "encoder"]
    argv = ["identify", "--experiment", "circle", *common, "--friction", "lugre", "--law", "lugre"]
    assert main([*argv, "--out", str(tmp_path / "exp")]) == 0
    log = tmp_path / "exp" / "log.csv"
    assert log.read_text().startswith("t_s,x_pos_meas_m,y_pos_meas_m,x_force_n,y_force_n,x_ref_m,y_ref_m\n")
    assert (
        main(
            [
                "identify",
                "--from-csv",
                str(log),
                "--fit",
                "loop",
                "--law",
                "lugre",
                *common,
                "--out",
                str(tmp_path / "log"),
            ]
        )
        == 0
    )
    a, b = (json.loads((tmp_path / d / "identified.json").read_text()) for d in ("exp", "log"))
    assert a["method"] == b["method"] == "loop" and b["law"] == "lugre"
    for axis in "xy":
        for name, value in a["axes"][axis]["lugre"].items():
            assert b["axes"][axis]["lugre"][name] == pytest.approx(value, rel=1e-3), (axis, name)
    assert (tmp_path / "log" / "stribeck.png").exists()
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x_x,x_y\n" + "".join(f"{i * 250e-6},0,0\n" for i in range(200)))
    assert main(["identify", "--from-csv", str(bad), "--fit", "loop", "--out", str(tmp_path / "bad")]) == 2
    assert "missing ref_x,ref_y" in capsys.readouterr().err


@pytest.mark.parametrize("sample_s", [1e-3, 3e-4], ids=["1 ms", "0.3 ms"])
def test_a_log_at_its_own_sample_is_fitted_at_it(tmp_path, capsys, sample_s):
    """A drive whose servo samples at 1 ms, or at 0.3 ms: the loop fit simulates the log at its own sample
    (time in ms here), its physics stepped at 250 us or finer (:func:`~xytable.sim.fit_loop.twin`), as the
    machine here is.  MuJoCo, whose 0.25 ms step does not divide 0.3 ms, is stepped at 0.15 ms through
    MjSpec."""
    params = ENCODER.with_changes(controller={"sample_s": sample_s})
    path = make_path("circle", **IDENTIFY_CIRCLE)
    machine = twin(params)
    tr = run(path, params=params, friction=PLANT, plant=machine, duration_s=3 * path.period_s, metrics=False).trace
    log = tmp_path / "log.csv"
    np.savetxt(
        log,
        np.column_stack([tr.t * 1e3, tr.pos_meas, tr.ref]),
        delimiter=",",
        header="t,x_x,x_y,ref_x,ref_y",
        comments="",
    )
    argv = ["identify", "--from-csv", str(log), "--fit", "loop", "--sensors", "encoder", "--units", "t=ms"]
    assert main([*argv, "--out", str(tmp_path / "id")]) == 0
    doc = json.loads((tmp_path / "id" / "identified.json").read_text())
    assert doc["provenance"]["logs"][0]["sample_s"] == pytest.approx(sample_s)
    assert doc["schema_version"] == 1 and doc["provenance"]["sample_s"] == pytest.approx(sample_s)  # the fit's
    assert doc["provenance"]["xytable"] == xytable.__version__ and "mujoco" in doc["provenance"]
    for axis, truth in zip("xy", TRUTH, strict=True):
        for name, value in doc["axes"][axis]["karnopp"].items():
            assert value == pytest.approx(getattr(truth, name), rel=0.03 if "stribeck" not in name else 0.1), name
    model = load_model(params)
    assert model.opt.timestep * substeps_per_sample(model, sample_s) == pytest.approx(sample_s)


def test_a_logged_reference_is_the_paths_own():
    """A logged circle sampled back at the servo's instants: the same positions, velocities within O(dt^2)."""
    circle = make_path("circle")
    t = np.arange(4000) * 250e-6
    x, v, _ = circle.sample(t)
    xl, vl, _ = Logged(x_m=x).sample(t)
    assert np.array_equal(xl, x)
    assert np.max(np.abs(vl[1:-1] - v[1:-1])) < 1e-6


def _as_identified(params: tuple, path) -> str:
    doc = {"law": "karnopp", "axes": {a: {"karnopp": dataclasses.asdict(p)} for a, p in zip("xy", params, strict=True)}}
    path.write_text(json.dumps(doc))
    return str(path)


def test_compensators_on_the_identified_law_reach_the_true_laws_g(karnopp_fit, tmp_path, capsys):
    """feedforward set on the identified law, and the network trained on it, within 10% of G on the true law's;
    on the default circle and on two nobody tuned for, with both sensor models for feedforward."""
    truth = _as_identified(TRUTH, tmp_path / "truth.json")
    fitted = tuple(FrictionParams(**karnopp_fit[a]["params"]) for a in "xy")
    identified = _as_identified(fitted, tmp_path / "identified.json")
    circles = ((0.1, 0.5), (0.08, 0.7), (0.03, 0.8))
    for sensors in ("paper", "encoder"):
        params = Params().with_changes(controller={"sensors": sensors})
        for radius, hz in circles:
            g = [
                run(
                    "circle",
                    compensator="feedforward",
                    friction=PLANT,
                    params=params,
                    nominal_friction=nominal,
                    radius_m=radius,
                    frequency_hz=hz,
                ).metrics["circular_deviation_m"]
                for nominal in (TRUTH, fitted)
            ]
            assert abs(g[1] / g[0] - 1) <= 0.10, (sensors, radius, hz, g)
    nets = {}
    for name, source in (("truth", truth), ("identified", identified)):
        for axis in "xy":
            out = tmp_path / f"{name}_{axis}.json"
            argv = [
                "train",
                "--quiet",
                "--steps=600",
                "--n_profiles=32",
                f"--friction={source}",
                f"--friction_axis={axis}",
                f"--out={out}",
            ]
            assert main(argv) == 0
            nets[name, axis] = network_law(load_weights(out))
    for radius, hz in circles:
        g = [
            run(
                "circle",
                compensator=(nets[name, "x"], nets[name, "y"]),
                friction=PLANT,
                params=ENCODER,
                radius_m=radius,
                frequency_hz=hz,
            ).metrics["circular_deviation_m"]
            for name in ("truth", "identified")
        ]
        assert abs(g[1] / g[0] - 1) <= 0.10, (radius, hz, g)
    capsys.readouterr()
    assert (
        main(["run", "circle", "--compensator", "feedforward", "--nominal", identified, "--out", str(tmp_path / "run")])
        == 0
    )
    ct = tmp_path / "ct"
    assert (
        main(
            [
                "circular-test",
                "--compensator",
                "none,feedforward",
                "--nominal",
                identified,
                "--sensors",
                "encoder",
                "--out",
                str(ct),
            ]
        )
        == 0
    )
    told = json.loads((ct / "report.json").read_text())["compared"]["feedforward"]["conditions"]["nominal_friction"]
    assert told["y"]["static_neg_n"] == pytest.approx(fitted[1].static_neg_n)
    assert main(["run", "circle", "--compensator", "nn", "--nominal", identified, "--out", str(tmp_path / "r2")]) == 2
    assert "--nominal applies to model, feedforward" in capsys.readouterr().err
    assert not (tmp_path / "r2").exists()


def _loop_log(rows: int, dt: float = 250e-6, header: str = "t,x_x,x_y,ref_x,ref_y") -> str:
    return header + "\n" + "".join(f"{i * dt:.9f},{i * 1e-5},{i * 1e-5},{i * 1e-5},{i * 1e-5}\n" for i in range(rows))


def test_identify_lists_no_option_of_a_compensator_it_does_not_run(capsys):
    with pytest.raises(SystemExit):
        main(["identify", "--help"])
    text = capsys.readouterr().out
    assert "--friction-scale" in text and not any(o in text for o in ("--nominal", "--model-params", "--weights"))


@pytest.mark.parametrize(
    ("text", "extra", "message"),
    [
        (  # a row missing: the loop fit needs every sample
            "".join(line for i, line in enumerate(_loop_log(200).splitlines(keepends=True)) if i != 9),
            [],
            r"line 10: the loop fit needs one row per servo sample \(250 us\); this step is 500",
        ),
        (_loop_log(50), [], "time must increase over at least 100 samples"),
        (_loop_log(200, header="t,x_x,x_y,ref_x,ref_q"), [], "missing ref_y"),
        (_loop_log(200), ["--mass-kg", "17"], "--mass-kg applies to the plateau fit"),
        (_loop_log(200), ["--friction-scale", "1.2"], "--friction-scale does not apply to a log"),
    ],
)
def test_a_loop_log_that_cannot_be_fitted_is_refused_before_any_fit(tmp_path, capsys, text, extra, message):
    log = tmp_path / "log.csv"
    log.write_text(text)
    assert main(["identify", "--from-csv", str(log), "--fit", "loop", *extra, "--out", str(tmp_path / "o")]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]

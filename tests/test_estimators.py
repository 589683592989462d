"""Velocity estimators in the loop: the engines agree on them bit for bit, the gains meet their independent
references (pole placement's separation principle, python-control's Kalman design), and what they do to the
table is measured, where it helps and where it does not."""

import dataclasses

import numpy as np
import pytest

from xytable import Params, run
from xytable.analysis.stability import loop_matrix
from xytable.cli import main
from xytable.engine.plants import AnalyticPlant, MujocoPlant
from xytable.paths import make_path
from xytable.physics.estimators import DISTURBANCE_N, DISTURBANCE_TIME_S, kalman_gains
from xytable.physics.estimators import model as _model

OBSERVER = {"velocity_estimator": "observer"}
KALMAN_D = {"velocity_estimator": "kalman", "estimator_disturbance": True}
# The Kalman filter that trusts its model: Table 1's friction in it, and a tenth of the default process noise.
KALMAN_F = {"velocity_estimator": "kalman", "estimator_friction": True, "estimator_force_noise_n": 0.1}


def _params(servo, grid=(0.0, 0.0)):
    return (
        Params()
        .with_changes(controller={**servo, "grid_offset": grid[0]})
        .with_changes(controller_y={**servo, "grid_offset": grid[1]})
    )


@pytest.mark.parametrize(
    "servo",
    [OBSERVER, {**OBSERVER, "estimator_disturbance": True}, KALMAN_D, KALMAN_F],
    ids=["observer", "observer+d", "kalman+d", "kalman+friction"],
)
def test_the_engines_agree_bit_for_bit_with_an_estimator(servo):
    p = _params(servo)
    for plant in (lambda e: MujocoPlant(p, engine=e), lambda e: AnalyticPlant(p, engine=e)):
        a, b = (
            run(
                "circle",
                params=p,
                plant=plant(e),
                friction="karnopp",
                compensator="feedforward",
                duration_s=1.5,
                metrics=False,
            ).trace
            for e in ("python", "fast")
        )
        assert np.array_equal(a.pos, b.pos) and np.array_equal(a.vel_est, b.vel_est)
        assert not np.array_equal(a.vel_est, a.vel_meas)  # the loop read the estimate, not the converter


def test_measured_reads_the_converter():
    tr = run("circle", duration_s=1.0, metrics=False).trace
    assert np.array_equal(tr.vel_est, tr.vel_meas, equal_nan=True)


@pytest.mark.parametrize("bandwidth_hz", [0.5, 25.0, 400.0, 1999.0])
@pytest.mark.parametrize("disturbance", [False, True])
def test_the_closed_loop_keeps_the_servos_poles_and_adds_the_observers(bandwidth_hz, disturbance):
    """The separation principle, on the sampled map the stability check builds: with the observer's model
    exact, the loop's eigenvalues are the servo's (the loop on the true velocity) and the observer's, all at
    exp(-2 pi f T).  So no bandwidth below Nyquist can destabilise a loop that is stable without it."""
    c = dataclasses.replace(Params().controller, sensors="ideal")
    m = Params().axis_mass_kg[0]
    servo = np.linalg.eigvals(loop_matrix(c, m))
    est = dataclasses.replace(
        c, velocity_estimator="observer", estimator_bandwidth_hz=bandwidth_hz, estimator_disturbance=disturbance
    )
    both = np.linalg.eigvals(loop_matrix(est, m))
    n = 3 if disturbance else 2
    pole = np.exp(-2 * np.pi * bandwidth_hz * c.sample_s)
    expected = np.concatenate([servo, np.full(n, pole), [0.0]])  # and the force word, a pure delay
    for z in expected:  # a pole of multiplicity n moves by eps^(1/n) under rounding
        assert np.min(np.abs(both - z)) < 1e-4, (z, both)
    assert max(abs(both)) < 1


def test_the_kalman_gain_is_python_controls():
    """An independent design: ``control.dlqe`` gives the predictor gain A K of the current-form K used here."""
    import control

    t, m = 250e-6, 16.9
    for disturbance, noise_n in ((False, 1.0), (True, 1.0), (False, 0.1), (True, 0.1)):
        a, b = _model(t, m, disturbance)
        lx, lv = kalman_gains(t, m, disturbance, 0.25e-3, 0.01, noise_n)
        k = np.column_stack([lx, lv])
        n = len(a)
        c = np.eye(n)[:2]
        q = np.outer(b, b) * noise_n**2
        if disturbance:
            q[2, 2] += DISTURBANCE_N**2 * t / DISTURBANCE_TIME_S
        r = np.diag([0.25e-3**2 / 12, 0.01**2 / 12])
        predictor, _, _ = control.dlqe(a, np.eye(n), c, q + np.eye(n) * 1e-30, r)
        assert np.allclose(predictor, a @ k, rtol=1e-6, atol=1e-9), disturbance


def _g(servo, radius_m, frequency_hz, friction="frictionless", compensator="none", repeats=2, **names):
    """Mean G (um) over repeats that vary the start phase and each axis' grid offset."""
    rng = np.random.default_rng(7)
    out = []
    for _ in range(repeats):
        path = make_path("circle", radius_m=radius_m, frequency_hz=frequency_hz, start_phase=float(rng.random()))
        res = run(
            path, params=_params(servo, tuple(rng.random(2))), friction=friction, compensator=compensator, **names
        )
        out.append(res.metrics["circular_deviation_m"] * 1e6)
    return float(np.mean(out))


CIRCLES = [(0.1, 0.5), (0.15, 0.2), (0.02, 1.0)]
# Circles the estimators were not tuned on: 0.22 m/s; 0.68 m/s at 3.8 m/s^2; 0.28 m/s at 2.7 m/s^2; and the
# grid's slow corner, 0.02 m at 0.03 m/s, where the 1 cm/s code is a third of the speed.
UNTUNED = [(0.05, 0.7), (0.12, 0.9), (0.03, 1.5), (0.02, 0.03 / (2 * np.pi * 0.02))]


def test_the_estimate_is_finer_than_the_velocity_code():
    """Frictionless default circle, the paper's sensors: the estimate's rms error against the true velocity is
    0.34 (observer) and 0.11 (Kalman) of the 1 cm/s converter's; with the disturbance state, 0.90 and 0.48."""
    for servo in (OBSERVER, {"velocity_estimator": "kalman"}):
        tr = run("circle", params=_params(servo), friction="frictionless", metrics=False).trace
        late = tr.t > 3.0
        err_est = np.sqrt(np.mean((tr.vel_est[late] - tr.vel[late]) ** 2))
        err_meas = np.sqrt(np.mean((tr.vel_meas[late] - tr.vel[late]) ** 2))
        assert err_est < 0.4 * err_meas, (servo, err_est, err_meas)


@pytest.mark.parametrize(("radius_m", "frequency_hz"), CIRCLES)
def test_the_frictionless_reference_falls_with_an_estimator(radius_m, frequency_hz):
    """Measured: the Kalman filter takes the frictionless G to 0.26-0.36 of the measured velocity's, and a
    3 Hz observer to 0.13-0.23 (the README's table): below half on every circle."""
    measured = _g({}, radius_m, frequency_hz)
    assert _g({"velocity_estimator": "kalman"}, radius_m, frequency_hz) < 0.5 * measured
    assert _g({**OBSERVER, "estimator_bandwidth_hz": 3.0}, radius_m, frequency_hz) < 0.35 * measured


def test_with_friction_an_estimator_without_its_disturbance_is_worse():
    """The finding the README reports: on the Karnopp plant the model without friction misreads stiction,
    and G with no compensation is several times the measured velocity's; the disturbance state brings it to
    1.3 times, and with feedforward below the measured velocity's frictionless reference (0.53)."""
    measured = _g({}, 0.1, 0.5, "karnopp")
    assert _g({"velocity_estimator": "kalman"}, 0.1, 0.5, "karnopp") > 2.0 * measured
    assert _g(KALMAN_D, 0.1, 0.5, "karnopp") < 1.5 * measured
    assert _g(KALMAN_D, 0.1, 0.5, "karnopp", "feedforward") < 0.65 * _g({}, 0.1, 0.5)


@pytest.mark.parametrize(("radius_m", "frequency_hz"), CIRCLES + UNTUNED)
def test_a_kalman_filter_that_trusts_its_model_halves_the_floor_and_compensates_below_it(radius_m, frequency_hz):
    """On the twin, Karnopp plant: with 0.1 N of process noise the frictionless G is 0.09-0.36 of the measured
    velocity's on these circles (1 N leaves the fast 0.12 m circle at 0.61), and with Table 1's friction in
    the model, feedforward reaches 0.08-0.37 of the measured velocity's frictionless reference, and is below
    none with the same estimator (measured, 3 repeats; the README's tables)."""
    twin = {"plant": "analytic"}
    floor = _g({}, radius_m, frequency_hz, **twin)
    quiet = {"velocity_estimator": "kalman", "estimator_force_noise_n": 0.1}
    assert _g(quiet, radius_m, frequency_hz, **twin) < 0.5 * floor
    compensated = _g(KALMAN_F, radius_m, frequency_hz, "karnopp", "feedforward", **twin)
    assert compensated < 0.5 * floor
    assert compensated < _g(KALMAN_F, radius_m, frequency_hz, "karnopp", **twin)


@pytest.mark.parametrize("scale", [0.7, 1.3])
def test_the_model_that_knows_the_friction_fails_when_the_friction_changes(scale):
    """The finding the README reports: the same filter on a table whose friction is 30% off Table 1's (worn or
    cold, and the compensator not told) is worse than the measured velocity, with or without feedforward;
    the sub-code velocity is only as good as the model it trusts."""
    from xytable.physics.variation import Variation

    off = {"plant": "analytic", "variation": Variation(scale=scale)}
    for comp in ("none", "feedforward"):
        assert _g(KALMAN_F, 0.1, 0.5, "karnopp", comp, **off) > 1.5 * _g({}, 0.1, 0.5, "karnopp", comp, **off)


def _settling_um(servo, friction):
    rng = np.random.default_rng(3)
    out = [
        run("steps", params=_params(servo, tuple(rng.random(2))), friction=friction, plant="analytic").metrics[
            "step_settling_error_m"
        ]
        * 1e6
        for _ in range(2)
    ]
    return float(np.mean(out))


def test_the_steps_settle_no_better_than_the_position_code_allows():
    """The finding the README reports: an exact velocity leaves the frictionless settling error where it is
    (the PI integral winds on the 0.25 mm code's error and the axis hunts across its edges); the Kalman filter
    with its disturbance lowers it (measured 0.74 frictionless, 0.60 on Karnopp) but not to half, which would
    take every step to rest in the reference's own code (q/3 = 83 um there, 0.48 of the measured velocity's)."""
    exact = {"velocity_resolution_m_s": 1e-9, "adc_bits": 32}
    for friction in ("frictionless", "karnopp"):
        measured = _settling_um({}, friction)
        assert _settling_um(KALMAN_D, friction) < 0.85 * measured, friction
    measured = _settling_um({}, "frictionless")
    assert 0.9 * measured < _settling_um(exact, "frictionless") < 1.1 * measured
    assert measured > 1.5 * 0.25e3 / 3  # well above what resting in the right code would leave


def test_with_an_encoder_the_kalman_filter_does_no_harm():
    servo = {"sensors": "encoder"}
    measured = _g(servo, 0.1, 0.5, "karnopp", repeats=1)
    assert _g({**servo, **KALMAN_D}, 0.1, 0.5, "karnopp", repeats=1) <= 1.05 * measured


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--velocity-estimator", "bogus"], r"unknown velocity estimator 'bogus': choose one of measured"),
        (
            ["--velocity-estimator", "observer", "--estimator-bandwidth-hz", "2000"],
            r"2000 Hz is not below the 2000 Hz Nyquist rate",
        ),
        (
            ["--velocity-estimator", "kalman", "--estimator-bandwidth-hz", "5"],
            r"5 Hz sets the observer's poles; the kalman velocity has none",
        ),
        (["--estimator-disturbance"], r"estimator_disturbance is a velocity estimator's state; the measured"),
        (["--estimator-friction"], r"estimator_friction is a velocity estimator's model; the measured"),
        (
            ["--velocity-estimator", "observer", "--estimator-force-noise-n", "0.1"],
            r"0.1 N is the Kalman filter's process noise; the observer velocity has none",
        ),
    ],
)
def test_a_bad_estimator_is_refused_before_any_run(tmp_path, capsys, argv, message):
    import re

    assert main(["run", "circle", *argv, "--out", str(tmp_path / "o")]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("option", ["--estimator-bandwidth-hz", "--estimator-force-noise-n"])
@pytest.mark.parametrize("value", ["0", "-3", "nan"])
def test_a_bandwidth_or_noise_that_is_not_positive_is_refused(tmp_path, capsys, option, value):
    with pytest.raises(SystemExit) as exc:
        main(["run", "circle", option, value, "--out", str(tmp_path / "o")])
    assert exc.value.code == 2
    assert f"{option} must be a positive finite number, got {value}" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_the_figures_draw(tmp_path):
    from xytable.report.estimator_figures import polar_figure, reversal_figure

    r = run("circle", params=_params(OBSERVER), friction="frictionless")
    polar_figure([("observer", r)], tmp_path / "polar.png", "t")
    reversal_figure(r, tmp_path / "reversal.png", "t")
    assert (tmp_path / "polar.png").stat().st_size > 10_000 and (tmp_path / "reversal.png").stat().st_size > 10_000


def test_the_networks_data_are_what_the_estimator_reads():
    """Training data for an estimator: the estimate of a run's own estimator kernel, to rounding, on a history
    the run also makes (the kernel and the vectorised replay are two implementations of one filter)."""
    from xytable.control.nn_data import estimated
    from xytable.physics.friction import FRICTION_LAWS

    for servo in (KALMAN_D, {**KALMAN_F, "estimator_disturbance": True}):
        p = _params(servo)
        tr = run("circle", params=p, friction="frictionless", duration_s=1.0, metrics=False).trace
        law = FRICTION_LAWS.get("frictionless")
        v = tr.vel[:, 0]
        replay = estimated(v[None, :], p.controller, law, Params().axis_mass_kg[0])[0]
        # the replay rebuilds the positions and the force from the velocity (the circle starts 0.1 m out, 400
        # whole codes, which the estimator's start at the first reading takes up): 6e-16 m/s apart when measured
        assert np.max(np.abs(replay - tr.vel_est[:, 0])) < 1e-12, servo


def test_train_learns_from_the_estimators_output(tmp_path):
    import json

    out = tmp_path / "nn.json"
    argv = ["train", "--quick", "--quiet", "--velocity_estimator=kalman", "--estimator_disturbance", f"--out={out}"]
    assert main(argv) == 0
    data = json.loads(out.read_text())["data"]
    assert data["velocity_estimator"] == "kalman" and data["estimator_disturbance"] is True
    assert data["inputs"].startswith("the kalman's estimate of")
    with pytest.raises(SystemExit) as exc:
        main(["train", "--quick", "--velocity_estimator=bogus", f"--out={tmp_path / 'b.json'}"])
    assert exc.value.code == 2 and not (tmp_path / "b.json").exists()


def test_the_network_retrained_for_the_estimate_closes_the_gap(tmp_path):
    """`xytable train --velocity_estimator kalman --estimator_disturbance` (the default training): under that
    filter the network closes at least 90% of the gap between none and the frictionless reference on the
    default circle and the slow 0.15 m one (measured: 110% and 115%, 4 repeats)."""
    from xytable.control.nn_weights import load_weights

    out = tmp_path / "nn.json"
    argv = ["train", "--quiet", "--velocity_estimator=kalman", "--estimator_disturbance", f"--out={out}"]
    assert main(argv) == 0
    weights = load_weights(out)
    for r, f in ((0.1, 0.5), (0.15, 0.2)):
        none, floor = _g(KALMAN_D, r, f, "karnopp"), _g(KALMAN_D, r, f)
        rng = np.random.default_rng(7)
        got = []
        for _ in range(2):
            path = make_path("circle", radius_m=r, frequency_hz=f, start_phase=float(rng.random()))
            res = run(
                path,
                params=_params(KALMAN_D, tuple(rng.random(2))),
                friction="karnopp",
                compensator="nn",
                weights=weights,
            )
            got.append(res.metrics["circular_deviation_m"] * 1e6)
        assert (none - np.mean(got)) >= 0.9 * (none - floor), (r, f, none, np.mean(got), floor)


def test_a_trace_written_before_the_estimators_loads(tmp_path):
    from xytable.engine.trace import Trace

    tr = run("circle", duration_s=0.5, metrics=False).trace
    old = {k: v for k, v in tr.as_dict().items() if k != "vel_est_m_s"}
    np.savez(tmp_path / "trace.npz", **old)
    back = Trace.load(tmp_path / "trace.npz")
    assert np.array_equal(back.vel_est, tr.vel_meas, equal_nan=True)

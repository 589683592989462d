"""Nothing wrong leaves the program silently: unstable loops, runs out of bounds, aliased or unreachable paths."""

import subprocess
import sys
import time

import numpy as np
import pytest

import xytable
from xytable.analysis import loop
from xytable.analysis.stability import UnstableLoopError, pole_radius
from xytable.cli import main
from xytable.engine.errors import DivergenceError


def _params(**gains):
    return xytable.Params().with_changes(controller=gains)


@pytest.mark.parametrize(
    "gains",
    [
        {"kv_rad_s": 5000.0},
        {"kv_rad_s": 10000.0},
        {"ti_s": 1e-4},
        {"ti_s": 1e-6},
        {"kp_per_s": 3200.0},
        {"kp_per_s": 2000.0, "kv_rad_s": 30.0},
        {"kp_per_s": 50.0, "ti_s": 0.002},
    ],
)
def test_unstable_gains_are_refused_before_the_run(gains):
    t0 = time.perf_counter()
    with pytest.raises(UnstableLoopError, match=r"unstable with kp .* a closed-loop pole at \|z\| = 1\.\d"):
        xytable.run("circle", params=_params(**gains), duration_s=60.0)
    assert time.perf_counter() - t0 < 2.0  # refused, not run


def test_the_stability_check_agrees_with_python_control():
    rng = np.random.default_rng(1)
    for _ in range(40):  # gains nobody picked: stable and unstable ones
        gains = {
            "kp_per_s": float(10 ** rng.uniform(0, 3.5)),
            "kv_rad_s": float(10 ** rng.uniform(1, 4)),
            "ti_s": float(10 ** rng.uniform(-5, -0.5)),
        }
        p = _params(**gains)
        ours = pole_radius(p.controller, p.axis_mass_kg[0])
        theirs = float(np.max(np.abs(loop.closed_loop_poles(loop.axis_loop(p, 0)))))
        assert ours == pytest.approx(theirs, rel=1e-6), gains


@pytest.mark.parametrize("kv", [1400.0, 1500.0, 1600.0])  # from 1681 it is refused before the run
def test_a_limit_cycle_of_saturation_is_a_divergence(kv):
    """Linearly stable, or nearly, but one 1 cm/s velocity code times M Kv is over the amplifier's limit:
    the paper's sensors make the loop chatter between the limits.  Before, it reported a better G."""
    p = _params(kv_rad_s=kv)
    assert pole_radius(p.controller, p.axis_mass_kg[0]) < 1.0  # the linear loop is stable: caught at run time
    with pytest.raises(DivergenceError, match=r"limit cycle of saturation .* saturated on \d+% .* times a second"):
        xytable.run("circle", params=p, duration_s=4.5, metrics=False)


@pytest.mark.parametrize("kv", [251.0, 1000.0])
def test_stiff_but_quiet_loops_still_run(kv):
    """The Hz reading of Kv, and 1000 rad/s, saturate on a few % of samples at most: no limit cycle."""
    for sensors in ("paper", "encoder"):
        r = xytable.run("circle", params=_params(kv_rad_s=kv, sensors=sensors))
        assert r.metrics["circular_deviation_m"] < 200e-6


def test_the_cli_refuses_an_unstable_loop_with_status_2(capsys):
    assert main(["run", "circle", "--kv", "5000", "--duration", "4.5", "--out", "/nonexistent-never-written"]) == 2
    assert "kv 5000" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"duration_s": 1e308}, r"duration_s 1e\+308 s is inf samples .* limit of 2400000"),
        ({"duration_s": 1e9}, r"more than the limit .* raise max_samples"),
        ({"duration_s": 1e-9}, r"under 4 samples"),
        ({"frequency_hz": 1e6, "duration_s": 1.0}, r"repeats every 1e-06 s, under 20 samples .* frequency_hz = 1e\+06"),
        ({"frequency_hz": 1e-9}, r"more than the limit"),
        ({"radius_m": 0.2}, r"reaches 0.2 m on X, outside the \+-0.15 m travel: check radius_m = 0.2"),
        ({"radius_m": 10.0}, r"reaches 10 m on X"),
    ],
)
def test_runs_out_of_bounds_are_refused_before_any_allocation(kw, message):
    with pytest.raises(ValueError, match=message):
        xytable.run("circle", **kw)


def test_steps_out_of_bounds_are_refused():
    with pytest.raises(ValueError, match=r"repeats every 1e-06 s"):
        xytable.run("steps", period_s=1e-6)
    with pytest.raises(ValueError, match=r"reaches 0\.2 m on X"):
        xytable.run("steps", amplitude_m=0.2)


def test_max_samples_raises_the_limit_knowingly():
    with pytest.raises(ValueError, match="limit of 100"):
        xytable.run("circle", duration_s=0.1, max_samples=100)
    assert xytable.run("circle", duration_s=0.1, max_samples=400, metrics=False).trace.t.shape == (400,)


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "circle", "--duration", "1e308"],
        ["run", "circle", "--duration", "1e-9"],
        ["run", "circle", "--frequency", "1e6", "--duration", "1"],
        ["run", "steps", "--period", "1e-6"],
        ["run", "circle", "--radius", "0.2"],
        ["run", "circle", "--out", ""],
        ["run", "circle", "--duration", "700", "--max-samples", "1000"],
    ],
)
def test_the_cli_refuses_them_with_status_2_and_writes_nothing(argv, tmp_path):
    argv = argv if "--out" in argv else [*argv, "--out", str(tmp_path / "out")]
    proc = subprocess.run(
        [sys.executable, "-m", "xytable.cli", *argv], capture_output=True, text=True, cwd=tmp_path, timeout=120
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("usage:") or proc.stderr.startswith("xytable: error: ")
    assert "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == []  # nothing, not even MUJOCO_LOG.TXT

"""The compiled engine against the Python reference: the same step, so the same trajectory to the last bit."""

import ctypes

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_array_equal

import xytable
from xytable.engine import compiled
from xytable.engine.errors import DivergenceError
from xytable.engine.layout import USERDATA_WORDS
from xytable.engine.mjlayout import struct_layout
from xytable.physics.model import load_model
from xytable.physics.params import Params

FIELDS = ("pos", "vel", "pos_meas", "vel_meas", "u_r", "u_c", "force", "friction", "friction_state")


def _divergence(**kw) -> str:
    with pytest.raises(DivergenceError) as exc:
        xytable.run(kw.pop("scenario"), duration_s=2.5, metrics=False, **kw)
    return str(exc.value)


@pytest.mark.parametrize("scenario", xytable.PATHS.names())
@pytest.mark.parametrize("compensator", xytable.COMPENSATORS.names())
def test_fast_and_python_engines_agree(scenario, compensator):
    kw = {"compensator": compensator, "duration_s": 2.5, "metrics": False}  # the metrics: see the next test
    runs = {e: xytable.run(scenario, engine=e, **kw) for e in ("fast", "python")}
    a, b = runs["fast"], runs["python"]
    assert (a.engine, b.engine) == ("fast", "python")
    assert np.max(np.abs(a.trace.pos - b.trace.pos)) <= 1e-9
    for f in FIELDS:  # in fact bit for bit: the same kernels in the same order
        assert_array_equal(getattr(a.trace, f), getattr(b.trace, f), err_msg=f)


@pytest.mark.parametrize("scenario", xytable.PATHS.names())
def test_fast_and_python_engines_give_the_same_metrics(scenario):
    a, b = (xytable.run(scenario, compensator="feedforward-adaptive", engine=e) for e in ("fast", "python"))
    assert a.metrics == b.metrics


@pytest.mark.parametrize("friction", xytable.FRICTION_LAWS.names())
@pytest.mark.parametrize("scenario", ["circle", "steps"])
def test_fast_and_python_engines_agree_on_every_plant_law(friction, scenario):
    """Every registered plant friction law, under the network, with drift and ripple where the law allows."""
    law = xytable.FRICTION_LAWS.get(friction)
    varies = law.levels and not law.native  # drift and ripple need levels, and a law xytable computes
    var = xytable.Variation(drift_pct=-20.0, drift_tau_s=1.0, ripple_pct=5.0) if varies else None
    runs = [
        xytable.run(
            scenario, compensator="nn", friction=friction, variation=var, engine=e, duration_s=2.5, metrics=False
        )
        for e in ("fast", "python")
    ]
    for f in FIELDS:
        assert_array_equal(getattr(runs[0].trace, f), getattr(runs[1].trace, f), err_msg=f)


@pytest.mark.parametrize("sensors", ["encoder", "ideal"])
@pytest.mark.parametrize("compensator", ["nn-online", "feedforward+dob", "repetitive", "reversal-pulse-learn"])
def test_engines_agree_with_other_sensors_and_learning_compensators(sensors, compensator):
    p = Params().with_changes(controller={"sensors": sensors, "velocity_filter_s": 1e-3, "velocity_ff": 0.5})
    a, b = (
        xytable.run("circle", compensator=compensator, engine=e, duration_s=2.5, params=p, metrics=False)
        for e in ("fast", "python")
    )
    for f in FIELDS:
        assert_array_equal(getattr(a.trace, f), getattr(b.trace, f), err_msg=f)
    assert_array_equal(a.compensator_states[0], b.compensator_states[0])  # the learnt state too


def test_engines_agree_unquantized_and_with_other_gains():
    p = Params().with_changes(controller={"sensors": "ideal", "kp_per_s": 15.0, "ti_s": 0.02})
    a, b = (
        xytable.run("circle", compensator="nn", engine=e, duration_s=1.0, params=p, metrics=False)
        for e in ("fast", "python")
    )
    assert_array_equal(a.trace.pos, b.trace.pos)
    assert a.trace.vel_meas[100, 0] != round(a.trace.vel_meas[100, 0], 2)  # really unquantized


def test_engines_agree_open_loop():
    t = np.arange(2000) * 250e-6
    force = np.stack([6.0 * np.sin(2 * np.pi * 2 * t), np.full_like(t, 2.0)], axis=1)
    a, b = (xytable.run_open_loop(force, engine=e) for e in ("fast", "python"))
    assert_array_equal(a.pos, b.pos)
    assert np.all(a.pos[:, 1] == 0.0)  # 2 N < Fs: the Y axis sticks in both


@pytest.mark.parametrize("engine", ["fast", "python"])
def test_divergence_is_reported_the_same_way(engine):
    p = Params().with_changes(controller={"kv_rad_s": 1650.0, "kp_per_s": 40.0})  # linearly stable: caught at run time
    with pytest.raises(DivergenceError, match="limit cycle of saturation") as info:
        xytable.run("circle", params=p, engine=engine, duration_s=2.0, metrics=False)
    assert "t = " in str(info.value) and "saturated" in str(info.value)


def test_divergence_messages_are_identical():
    p = Params().with_changes(controller={"kv_rad_s": 1650.0, "kp_per_s": 40.0})
    msgs = []
    for engine in ("fast", "python"):
        with pytest.raises(DivergenceError) as info:
            xytable.run("circle", params=p, engine=engine, duration_s=2.0, metrics=False)
        msgs.append(str(info.value))
    assert msgs[0] == msgs[1]


def test_callback_ignores_other_models_and_data():
    """The compiled callback is process-global; an MjData without a context is stepped untouched."""
    m = load_model(nuserdata=USERDATA_WORDS)
    d = mujoco.MjData(m)
    other = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><joint name="j" type="slide" axis="1 0 0"/><geom size=".1"/></body>'
        "</worldbody></mujoco>"
    )
    od = mujoco.MjData(other)
    d.qvel[:] = od.qvel[:] = 0.05
    with compiled.installed():
        mujoco.mj_step(m, d, 100)
        mujoco.mj_step(other, od, 100)
    assert d.qvel[0] == od.qvel[0] == 0.05  # no friction was injected: no context
    assert mujoco.get_mjcb_control() is None


def test_struct_layout_reads_the_real_fields():
    lay = struct_layout()
    m = load_model(nuserdata=USERDATA_WORDS)
    d = mujoco.MjData(m)
    d.time = 0.625
    assert ctypes.c_double.from_address(d._address + lay.time).value == 0.625
    assert ctypes.c_uint64.from_address(d._address + lay.qfrc_passive).value == d.qfrc_passive.ctypes.data
    assert ctypes.c_int64.from_address(m._address + lay.nuserdata).value == m.nuserdata == 2


@pytest.mark.parametrize("module", ["xytable.control.estimator", "xytable.physics.variation"])
def test_cache_key_changes_with_every_file_the_step_calls_into(module, monkeypatch):
    """An edit of a file the step calls (the estimator's word block, say) must miss the disk cache: a stale
    build reads words at old offsets and crashes the process."""
    import importlib
    from pathlib import Path

    before = compiled.step_key(compiled._offsets())
    edited = importlib.import_module(module).__file__
    read = Path.read_bytes
    monkeypatch.setattr(Path, "read_bytes", lambda p: read(p) + (b"#" if str(p) == edited else b""))
    assert compiled.step_key(compiled._offsets()) != before


def test_a_run_imports_neither_torch_nor_compiles_twice(tmp_path):
    """torch is for training only; a fresh process compiles the step into the disk cache, and the next one
    loads it instead of compiling it."""
    import os
    import subprocess
    import sys

    code = (
        "import sys, time; t = time.perf_counter(); import xytable; from xytable.engine import compiled; "
        "r = xytable.run('steps', duration_s=0.2, metrics=False); "
        "print('torch' in sys.modules, r.engine, compiled.compiled().cached)"
    )
    env = {**os.environ, "XYTABLE_CACHE_DIR": str(tmp_path)}
    outs = [
        subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
        for _ in range(2)
    ]
    assert outs == ["False fast False\n", "False fast True\n"]  # compiled, then loaded from the disk cache
    assert any(tmp_path.rglob("*.nbi")) and any(tmp_path.glob("step-*/header.json"))


LAWS = [("karnopp", name) for name in xytable.COMPENSATORS.names()]


@pytest.mark.parametrize("scenario", xytable.PATHS.names())
@pytest.mark.parametrize(("friction", "compensator"), LAWS)
def test_compiled_twin_follows_the_compiled_mujoco_plant(scenario, friction, compensator):
    """The twin's Euler step is MuJoCo's for this rigid, uncoupled table: equal to rounding, no MuJoCo call."""
    from xytable.engine.plants import AnalyticPlant, MujocoPlant

    kw = {"friction": friction, "compensator": compensator, "duration_s": 2.0, "metrics": False}
    twin = xytable.run(scenario, plant=AnalyticPlant(Params(), engine="fast"), **kw)
    mj = xytable.run(scenario, plant=MujocoPlant(Params(), engine="fast"), **kw)
    assert (twin.engine, mj.engine) == ("fast", "fast")
    assert np.max(np.abs(twin.trace.pos - mj.trace.pos)) <= 1e-12


@pytest.mark.parametrize("fine_substeps", [1, 7])
def test_compiled_twin_equals_the_python_twin_bit_for_bit(fine_substeps):
    from xytable.engine.plants import AnalyticPlant

    runs = [
        xytable.run(
            "circle",
            compensator="nn",
            plant=AnalyticPlant(Params(), fine_substeps=fine_substeps, engine=e),
            duration_s=1.0,
            metrics=False,
        )
        for e in ("fast", "python")
    ]
    assert [r.engine for r in runs] == ["fast", "python"]
    for field in FIELDS:
        assert_array_equal(getattr(runs[0].trace, field), getattr(runs[1].trace, field), err_msg=field)

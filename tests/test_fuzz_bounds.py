"""Property-based tests (hypothesis) of what the first fuzz suite left out: sweep specs, video options and the
Gymnasium env's constructor.  Each input is refused naming what is wrong, or accepted and sound.

No sweep point and no video frame is run: the work starts behind a stand-in that ends the command with a
status of its own (99) once everything up front has been checked.
"""

import math
import os
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_fuzz import _status  # tests/ is on the path: the runner is that file's

FAST = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
)
ACCEPTED = 99


def _accepted(*_a, **_k):
    raise SystemExit(ACCEPTED)  # past every up-front check: the work would start here


def _toml(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


SWEPT = [
    "path.radius_m",
    "path.frequency_hz",
    "plant.scale",
    "controller.kp_per_s",
    "controller.sensors",
    "compensator.name",
    "run.seed",
    "path.clockwise",
    "plant.drift_pct",
    "nonsense.key",
    "path.radius",
]
VALUE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(-(10**12), 10**12),
    st.booleans(),
    st.sampled_from(["paper", "encoder", "none", "nn", "bogus", ""]),
)


@FAST
@given(
    axes=st.dictionaries(st.sampled_from(SWEPT), st.one_of(st.lists(VALUE, max_size=4), VALUE), max_size=4),
    n=st.one_of(st.none(), st.integers(-3, 10**12), st.floats(allow_nan=True), st.booleans()),
)
def test_a_sweep_spec_is_refused_by_name_or_every_point_is_checked(axes, n, monkeypatch, capsys):
    from xytable.cli import sweep

    monkeypatch.setattr(sweep, "run_points", _accepted)
    lines = ["[sweep]", *(f'"{k}" = {_toml(v)}' for k, v in axes.items())]
    if n is not None:
        lines += ["[sweep.random]", f"n = {_toml(n)}", '"plant.scale" = [0.8, 1.2]']
    with tempfile.TemporaryDirectory() as tmp:
        with open(os.path.join(tmp, "s.toml"), "w") as f:
            f.write("\n".join(lines) + "\n")
        status = _status(["sweep", "s.toml", "--out", "out", "--quiet"], tmp)
        err = capsys.readouterr().err
        assert "Traceback" not in err and "internal error" not in err, err
        assert status in (2, ACCEPTED), err
        if status == 2:
            assert "s.toml" in err or "sweep" in err, err
            assert sorted(os.listdir(tmp)) == ["s.toml"]


VIDEO_OPTIONS = {
    "--fps": st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.sampled_from(["30", "0", "1e9"])),
    "--size": st.one_of(st.text(alphabet="0123456789x-. ", max_size=10), st.sampled_from(["640x480", "63x64"])),
    "--camera": st.sampled_from(["overview", "top", "closeup", "side", ""]),
    "--workers": st.one_of(st.integers(-5, 10**6).map(str), st.sampled_from(["two", "1.5"])),
    "--duration": st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.sampled_from(["1", "1e9"])),
    "--compare": st.sampled_from(["none,nn", "none,none", "nn,bogus", ",", "none"]),
}


@FAST
@given(
    options=st.dictionaries(st.sampled_from(sorted(VIDEO_OPTIONS)), st.just(None), max_size=4).flatmap(
        lambda keys: st.fixed_dictionaries({k: VIDEO_OPTIONS[k] for k in keys})
    )
)
def test_video_options_are_refused_by_name_before_any_run(options, monkeypatch, capsys):
    from xytable.video import video

    monkeypatch.setattr(video, "simulate", _accepted)
    argv = ["video", "circle", "--out", "v.mp4", "--quiet", *[f"{k}={v}" for k, v in options.items()]]
    with tempfile.TemporaryDirectory() as tmp:
        status = _status(argv, tmp)
        err = capsys.readouterr().err
        assert "Traceback" not in err and "internal error" not in err, err
        assert status in (2, ACCEPTED), err
        if status == 2:
            assert any(k.lstrip("-") in err for k in options) or "compensator" in err, err
        assert os.listdir(tmp) == []


ENV_ARGS = {
    "duration_s": st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.none(), st.text(max_size=3)),
    "friction_scale_range": st.one_of(
        st.tuples(st.floats(allow_nan=True), st.floats(allow_nan=True)),
        st.tuples(st.floats(0.1, 3.0), st.floats(0.1, 3.0)),
        st.integers(),
    ),
    "friction_spread_pct": st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=2)),
    "action_repeat": st.one_of(st.integers(-3, 50), st.floats(), st.booleans()),
    "reward_scale_per_m": st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e6])),
    "sensors": st.sampled_from(["paper", "encoder", "ideal", "bogus"]),
    "compensator": st.sampled_from(["none", "nn", "bogus"]),
}


@pytest.mark.filterwarnings("ignore::UserWarning")
@FAST
@given(
    kwargs=st.dictionaries(st.sampled_from(sorted(ENV_ARGS)), st.just(None), max_size=3).flatmap(
        lambda keys: st.fixed_dictionaries({k: ENV_ARGS[k] for k in keys})
    )
)
def test_the_env_constructor_refuses_by_name_or_gives_finite_steps(kwargs):
    from xytable.envs.table import XYTableEnv

    try:
        env = XYTableEnv(**kwargs)
    except (ValueError, TypeError) as exc:
        text = str(exc)
        named = {"duration_s": "duration", "sensors": "sensors", "compensator": "compensator"}
        assert any(named.get(k, k) in text for k in kwargs), text
        return
    obs, _ = env.reset(seed=0)
    obs, reward, _, _, _ = env.step(np.zeros(2))
    assert np.all(np.isfinite(obs)) and math.isfinite(reward)
    env.close()

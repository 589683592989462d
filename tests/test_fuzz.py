"""Property-based tests (hypothesis) over the CLI options and the API: refused by name, or accepted and sound.

Nothing here runs a simulation: a refusal must come before one, and an
accepted input is checked where it is resolved (the ``Scenario``), so the suite
stays well under a minute.
"""

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from xytable import COMPENSATORS, FRICTION_LAWS, Params
from xytable.analysis.csv_log import CsvError, read_path_csv
from xytable.analysis.stability import pole_radius
from xytable.cli import main
from xytable.control.nn_weights import WeightsError, default_weights_path, load_weights
from xytable.engine.engines import NAMES as ENGINES
from xytable.physics.sensors import SENSORS
from xytable.sim.run import prepare
from xytable.sim.scenario import Scenario
from xytable.sim.scenario_key import FORMATS

# capsys is read (and so emptied) by every example
FAST = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
)

# values a number option must refuse: not numbers, not finite, not positive
BAD_NUMBERS = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "NaN", "1e999", "-1", "0", "-0.0", "1,5", "0x10", "", " ", "1 2", "six"]),
    st.floats(max_value=0.0, allow_nan=False).map(repr),
    st.text(alphabet="abcxyz!@#%^&*(){}[]|;:'\",<>?/\\~`", min_size=1, max_size=8),
)
NUMBER_OPTIONS = ["--duration", "--radius", "--frequency", "--kp", "--kv", "--ti", "--kp-x", "--ti-y", "--feed"]


def _status(argv, cwd):
    old = os.getcwd()
    os.chdir(cwd)
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code
    finally:
        os.chdir(old)


@FAST
@given(option=st.sampled_from(NUMBER_OPTIONS), value=BAD_NUMBERS)
def test_a_bad_number_is_refused_naming_the_option_and_nothing_is_written(option, value, capsys):
    with tempfile.TemporaryDirectory() as tmp:
        status = _status(["run", "circle", f"{option}={value}", "--out", "out", "--quiet"], tmp)
        err = capsys.readouterr().err
        assert status == 2, err
        assert option.lstrip("-") in err and "Traceback" not in err
        assert os.listdir(tmp) == []


@FAST
@given(
    option=st.sampled_from(["--compensator", "--friction", "--sensors", "--engine", "--plant", "--format"]),
    value=st.text(min_size=1, max_size=12).filter(lambda s: s.strip() and not s.startswith("-")),
)
def test_a_bad_name_is_refused_with_the_valid_choices(option, value, capsys):
    known = {*COMPENSATORS.names(), *FRICTION_LAWS.names(), *SENSORS.names(), *ENGINES, "mujoco", "analytic", *FORMATS}
    if value.strip() in known or "," in value or "+" in value:
        return  # a valid name, or a list: not this property's
    with tempfile.TemporaryDirectory() as tmp:
        status = _status(["run", "circle", f"{option}={value}", "--out", "out", "--quiet"], tmp)
        err = capsys.readouterr().err
        assert status == 2, err
        assert "Traceback" not in err and ("choose" in err or "choice" in err or "unknown" in err), err
        assert os.listdir(tmp) == []


REAL = st.floats(allow_nan=True, allow_infinity=True, width=64)
ANY = st.one_of(REAL, st.integers(-(10**6), 10**6), st.booleans(), st.none(), st.text(max_size=4))


@FAST
@given(
    duration=st.one_of(REAL, st.sampled_from([1e-9, 1e308, 1e9, 3.0])),
    radius=st.one_of(st.floats(1e-6, 1.0), ANY),
    frequency=st.one_of(st.floats(1e-3, 1e4), ANY),
    kp=st.one_of(st.floats(0.1, 1e4), ANY),
    kv=st.one_of(st.floats(1.0, 1e5), ANY),
    ti=st.one_of(st.floats(1e-6, 1.0), ANY),
)
def test_run_arguments_are_refused_by_name_or_accepted_sound(duration, radius, frequency, kp, kv, ti):
    """Either a clear refusal naming an argument, or a job that is bounded, stable and samples a real path."""
    given_names = ("duration_s", "radius_m", "frequency_hz", "kp_per_s", "kv_rad_s", "ti_s")
    try:
        params = Params().with_changes(controller={"kp_per_s": kp, "kv_rad_s": kv, "ti_s": ti})
        job = prepare(
            Scenario.from_names(
                "circle", duration_s=duration, params=params, metrics=False, radius_m=radius, frequency_hz=frequency
            )
        )
    except (ValueError, TypeError) as exc:
        text = str(exc)
        assert any(n in text for n in given_names) or "unstable" in text, text
        return
    assert 4 <= job.n_samples <= 2_400_000
    c = job.params.controller
    assert pole_radius(c, job.params.axis_mass_kg[0]) < 1.0
    assert all(isinstance(v, float) and math.isfinite(v) for v in (c.kp_per_s, c.kv_rad_s, c.ti_s))


def _weights_doc() -> dict:
    return json.loads(default_weights_path().read_text())


JSON = st.recursive(
    st.one_of(st.none(), st.booleans(), st.floats(allow_nan=False), st.integers(), st.text(max_size=5)),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=5), inner, max_size=4)),
    max_leaves=12,
)


@FAST
@given(key=st.sampled_from(sorted(_weights_doc())), value=JSON)
def test_a_corrupted_weights_file_is_refused_naming_the_file_or_still_loads(key, value):
    doc = {**_weights_doc(), key: value}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "w.json"
        path.write_text(json.dumps(doc))
        try:
            w = load_weights(path)
        except WeightsError as exc:
            assert str(path) in str(exc)
            return
        for layer in w.layers:  # what loads is usable: finite arrays of the declared sizes
            assert all(np.all(np.isfinite(a)) for a in layer)


@FAST
@given(text=st.text(alphabet="tx,y0123456789.-e\n \ufeffnaif", max_size=300))
def test_any_csv_text_is_read_or_refused_naming_the_file(text):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "path.csv"
        path.write_text(text)
        try:
            t, xy = read_path_csv(path)
        except CsvError as exc:
            assert str(path) in str(exc)
            return
        assert np.all(np.diff(t) > 0) and np.all(np.isfinite(xy))


@pytest.mark.parametrize("option", NUMBER_OPTIONS)
def test_every_number_option_is_fuzzed(option, capsys):
    """The options list above is the run command's: a renamed option would make the fuzz vacuous."""
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    assert option in capsys.readouterr().out

"""A law of the user's own, defined here and nowhere in the package, runs compiled and bit for bit in Python.

The toy friction law is Coulomb plus viscous friction with a stick band; the
toy compensator is a fixed-gain PD on the velocity error.  Neither is
registered: they are passed to :func:`xytable.run` as objects.
"""

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import xytable
from xytable import CompensatorLaw, FrictionLaw, offsets
from xytable.core.law import Words
from xytable.core.signals import V_MEAS, V_REF, X_MEAS, X_REF
from xytable.core.validate import check_fields_positive


@dataclass(frozen=True)
class CoulombViscous:
    coulomb_n: float = 2.0
    viscous_n_s_per_m: float = 3.0
    band_m_s: float = 1e-4

    def __post_init__(self):
        check_fields_positive(self)


FC, BV, BAND = offsets(CoulombViscous, "coulomb_n", "viscous_n_s_per_m", "band_m_s")


def coulomb_viscous(ctx: Words, p: int, s: int, v: float, f: float, x: float, m: float, dt: float) -> float:
    if v > ctx[p + BAND]:
        return ctx[p + FC] + ctx[p + BV] * v
    if v < -ctx[p + BAND]:
        return -ctx[p + FC] + ctx[p + BV] * v
    stick = f + m * v / dt  # the force that holds the axis within this step, capped at Coulomb
    return max(-ctx[p + FC], min(ctx[p + FC], stick))


@dataclass(frozen=True)
class PDGains:
    kp_n_per_m: float = 400.0
    kd_n_s_per_m: float = 30.0


KP, KD = offsets(PDGains, "kp_n_per_m", "kd_n_s_per_m")


def pd_on_velocity_error(ctx: Words, p: int, s: int, sig: int) -> float:
    """u_c = Kp (x_ref - x_meas) + Kd (v_ref - v_meas): it reads the reference, which the paper's laws never do."""
    return ctx[p + KP] * (ctx[sig + X_REF] - ctx[sig + X_MEAS]) + ctx[p + KD] * (ctx[sig + V_REF] - ctx[sig + V_MEAS])


TOY_FRICTION = FrictionLaw(name="toy-coulomb-viscous", kernel=coulomb_viscous, params=CoulombViscous())
TOY_PD = CompensatorLaw(
    name="toy-pd", kernel=pd_on_velocity_error, params=PDGains(), reads=("x_ref", "x_meas", "v_ref", "v_meas")
)


@pytest.mark.parametrize("path", xytable.PATHS.names())
def test_toy_laws_run_on_both_engines_bit_for_bit(path):
    kw = {"friction": TOY_FRICTION, "compensator": TOY_PD, "duration_s": 2.0, "metrics": False}
    runs = [xytable.run(path, engine=e, **kw) for e in ("fast", "python")]
    assert [r.engine for r in runs] == ["fast", "python"]
    a, b = runs
    for field in ("pos", "vel", "u_c", "u_r", "friction", "force"):
        assert_array_equal(getattr(a.trace, field), getattr(b.trace, field), err_msg=field)
    assert (a.compensator, a.friction) == ("toy-pd", "toy-coulomb-viscous")


def test_toy_laws_do_what_they_say():
    """Checked against the formulas written out here, on the recorded signals."""
    r = xytable.run("circle", friction=TOY_FRICTION, compensator=TOY_PD, duration_s=3.0, engine="fast", metrics=False)
    tr = r.trace
    moving = np.abs(tr.vel[:, 0]) > 1e-3
    expected = np.sign(tr.vel[moving, 0]) * 2.0 + 3.0 * tr.vel[moving, 0]
    np.testing.assert_allclose(tr.friction[moving, 0], expected, rtol=0, atol=1e-12)
    pd = 400.0 * (tr.ref - tr.pos_meas) + 30.0 * (tr.ref_vel - tr.vel_meas)
    np.testing.assert_allclose(tr.u_c, pd, rtol=0, atol=1e-9)
    karnopp = xytable.run("circle", duration_s=3.0, metrics=False).trace
    assert not np.allclose(karnopp.friction, tr.friction)  # the plant really used the toy law


def test_per_axis_laws_and_parameters():
    stronger = TOY_FRICTION.with_params(coulomb_n=3.0)
    r = xytable.run(
        "circle", friction=(TOY_FRICTION, stronger), compensator=("none", TOY_PD), duration_s=2.5, metrics=False
    )
    moving = np.abs(r.trace.vel) > 1e-3
    coulomb = np.abs(r.trace.friction - 3.0 * r.trace.vel)
    assert np.allclose(coulomb[moving[:, 0], 0], 2.0) and np.allclose(coulomb[moving[:, 1], 1], 3.0)
    assert np.all(r.trace.u_c[:, 0] == 0.0) and np.any(r.trace.u_c[:, 1] != 0.0)
    assert (r.friction, r.compensator) == ("toy-coulomb-viscous", "none/toy-pd")


def test_no_file_of_the_package_knows_the_toy_laws():
    package = Path(xytable.__file__).parent
    for source in package.rglob("*.py"):
        text = source.read_text()
        assert "toy-pd" not in text and "coulomb_viscous" not in text, source


def test_bad_law_declarations_are_refused():
    with pytest.raises(ValueError, match="unknown signals"):
        CompensatorLaw(name="x", kernel=pd_on_velocity_error, params=PDGains(), reads=("velocity",))
    with pytest.raises(ValueError, match=r"reads \['v_ref', 'x_ref'\] without declaring"):
        CompensatorLaw(name="x", kernel=pd_on_velocity_error, params=PDGains(), reads=("x_meas", "v_meas"))
    with pytest.raises(TypeError, match="in order"):
        offsets(PDGains, "kd_n_s_per_m", "kp_n_per_m")
    with pytest.raises(TypeError, match="dataclass instance"):
        FrictionLaw(name="x", kernel=coulomb_viscous, params=CoulombViscous)
    with pytest.raises(ValueError, match="coulomb_n"):
        TOY_FRICTION.with_params(coulomb_n=-1.0)
    with pytest.raises(ValueError, match="non-finite"):
        TOY_PD.with_params(kp_n_per_m=math.inf).param_words()


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"compensator": "magic"}, "magic"),
        ({"friction": "lugrey"}, "lugrey"),
        ({"compensator": 3}, "compensator.name must be a name"),
        ({"friction": ("karnopp",) * 3}, "pair"),
    ],
)
def test_unknown_or_wrong_laws_are_refused_with_the_valid_names(kwargs, named):
    with pytest.raises((ValueError, TypeError), match=named) as info:
        xytable.run("circle", duration_s=0.1, **kwargs)
    if isinstance(info.value, ValueError) and "unknown" in str(info.value):
        assert "choose one of" in str(info.value)


def test_a_law_numba_cannot_compile_runs_in_python_and_leaves_the_others_compiled():
    table = {"gain": 2.0}  # a dict: CPython runs this kernel, numba cannot compile it

    def dict_gain(ctx: Words, p: int, s: int, sig: int) -> float:
        return table["gain"] * (ctx[sig + V_REF] - ctx[sig + V_MEAS])

    law = CompensatorLaw(name="dict-gain", kernel=dict_gain, params=PDGains(), reads=("v_ref", "v_meas"))
    with pytest.warns(RuntimeWarning, match="failed to compile"):
        r = xytable.run("circle", compensator=law, duration_s=0.5, metrics=False)
    assert r.engine == "python" and np.any(r.trace.u_c != 0.0)
    with pytest.raises(Exception, match="failed to compile"):
        xytable.run("circle", compensator=law, duration_s=0.5, metrics=False, engine="fast")
    assert xytable.run("circle", compensator="nn", duration_s=0.5, metrics=False).engine == "fast"

"""Backlash against friction's lost motion at the reversals, and the causes' shares.

A friction spike (the axis sticks at its reversal, then the loop catches up)
is continuous at the reversal; backlash is a step there that holds.  The
diagnosis must name the first a spike and find no backlash above its noise,
on synthetic paths and on the simulated rigid table with friction (both
sensor models, with and without the network), and must still recover a
geometric backlash injected into those traces.
"""

import math

import numpy as np
import pytest

from xytable.analysis.ballbar import diagnose
from xytable.analysis.circular import evaluate_paths
from xytable.analysis.metrics import polar
from xytable.report.polar_plot import backlash_text

R, FEED, PITCH = 0.1, 0.314, 0.02
ENDS = ("x_pos", "x_neg", "y_pos", "y_neg")


def _lost_motion(phi_deg: np.ndarray, stick_deg: float, decay_deg: float) -> np.ndarray:
    """Friction's lost motion (m) in the direction of motion, ``phi_deg`` after the axis' last reversal: the
    axis stands still at its reversal while the command moves on (R (1 - cos phi)) until it breaks away at
    ``stick_deg``, then the loop catches up, exponentially over ``decay_deg``.  Continuous: no jump."""
    phi = np.radians(phi_deg)
    stuck = R * (1.0 - np.cos(np.minimum(phi, math.radians(stick_deg))))
    return np.where(phi_deg <= stick_deg, stuck, stuck * np.exp(-(phi_deg - stick_deg) / decay_deg))


def _friction_pass(s: float, stick_deg: float, decay_deg: float, noise_m: float, rng) -> tuple:
    """One direction of a table whose axes stick at each reversal (their own lost motion), as (theta, dr)."""
    th = s * np.arange(0.0, 360.0, 0.02)  # in time order, a sample every 0.02 degrees
    theta = np.radians(th)
    vx, vy = -s * np.sin(theta), s * np.cos(theta)
    lx = _lost_motion((s * th) % 180.0, stick_deg, decay_deg)  # since the last X reversal (0 or 180 degrees)
    ly = _lost_motion((s * (th - 90.0)) % 180.0, stick_deg, decay_deg)
    x = R * np.cos(theta) - np.sign(vx) * lx
    y = R * np.sin(theta) - np.sign(vy) * ly
    return np.degrees(np.arctan2(y, x)) % 360.0, np.hypot(x, y) - R + rng.normal(0.0, noise_m, len(x))


def _backlash(found: dict) -> dict[str, tuple[float, float]]:
    return {end: (found[f"backlash_{end}_m"], found[f"backlash_{end}_noise_m"]) for end in ENDS}


@pytest.mark.parametrize(("stick_deg", "decay_deg"), [(4.0, 5.0), (10.0, 15.0), (2.0, 2.0)])
def test_a_friction_spike_is_named_a_spike_and_not_backlash(stick_deg, decay_deg):
    """A lost motion of 61 to 1520 um at the breakaway (of which steps held over the half-circle, fitted outside
    +-8 degrees of the reversals as the old diagnosis did, take 0.5, 42 and 1341 um)."""
    rng = np.random.default_rng(1)
    passes = {d: _friction_pass(1.0 if d == "ccw" else -1.0, stick_deg, decay_deg, 0.1e-6, rng) for d in ("ccw", "cw")}
    found = diagnose(passes, radius_m=R, feed_m_s=FEED, pitch_m=PITCH, centre_m=(0.0, 0.0))
    for end, (b, noise) in _backlash(found).items():
        assert abs(b) <= noise < 2e-6, (end, b, noise)
    assert backlash_text(found, "x")[0].endswith("none above its noise")
    assert backlash_text(found, "y")[0].endswith("none above its noise")
    peak = R * (1.0 - math.cos(math.radians(stick_deg)))
    for spike in found["reversal_spikes"]:  # outwards: the axis stays behind at its extreme
        assert 0.4 * peak < spike["height_m"] < 1.5 * peak, spike  # the term's shape is the spike's only roughly
        assert 0.3 * stick_deg < spike["peak_deg"] < 3.0 * stick_deg + decay_deg, spike
        assert spike["decay_s"] == pytest.approx(math.radians(spike["decay_deg"]) * R / FEED, rel=0.01)
    assert {c["cause"] for c in found["contributions"][:2]} == {"reversal spikes X", "reversal spikes Y"}


def _inject(theta_deg: np.ndarray, dr: np.ndarray, s: float, ends: dict[str, float]) -> tuple:
    """The pass with a geometric backlash added at each end: the axis b / 2 behind in its direction of motion
    (the nominal one at the measured angle), X+ where cos > 0, X- where cos < 0, Y+ and Y- by sin."""
    a = np.radians(theta_deg)
    x, y = (R + dr) * np.cos(a), (R + dr) * np.sin(a)
    bx = np.where(np.cos(a) > 0, ends.get("x_pos", 0.0), ends.get("x_neg", 0.0))
    by = np.where(np.sin(a) > 0, ends.get("y_pos", 0.0), ends.get("y_neg", 0.0))
    x, y = x - bx / 2 * np.sign(-s * np.sin(a)), y - by / 2 * np.sign(s * np.cos(a))
    return np.degrees(np.arctan2(y, x)) % 360.0, np.hypot(x, y) - R


@pytest.mark.parametrize("b_um", [3.0, 5.0, 10.0])
@pytest.mark.parametrize("spike", [False, True])
def test_a_geometric_backlash_is_recovered_beside_a_friction_spike(b_um, spike):
    rng = np.random.default_rng(2)
    passes = {}
    for d in ("ccw", "cw"):
        s = 1.0 if d == "ccw" else -1.0
        th, dr = _friction_pass(s, 4.0, 5.0, 0.1e-6, rng) if spike else _friction_pass(s, 0.0, 1.0, 0.1e-6, rng)
        passes[d] = _inject(th, dr, s, dict.fromkeys(ENDS, b_um * 1e-6))
    found = diagnose(passes, radius_m=R, feed_m_s=FEED, pitch_m=PITCH, centre_m=(0.0, 0.0))
    for end, (b, noise) in _backlash(found).items():
        assert b == pytest.approx(b_um * 1e-6, rel=0.1), end
        assert abs(b) > noise, end
    assert backlash_text(found, "x")[0].endswith("X+, X- above noise")


# -- the simulated rigid table: friction, no backlash ------------------------------------------------------


def _simulate(sensors: str, compensator: str, radius_m: float, feed_m_s: float, friction: str = "karnopp"):
    from xytable import Params
    from xytable.sim.circular_test import simulate

    params = Params().with_changes(controller={"sensors": sensors})
    return simulate(compensator=compensator, radius_m=radius_m, feed_m_s=feed_m_s, params=params, friction=friction)


@pytest.mark.parametrize(
    ("sensors", "compensator", "radius_m", "feed_m_s"),
    [
        ("paper", "none", 0.1, 0.314),
        ("paper", "nn", 0.15, 0.5),
        ("encoder", "none", 0.05, 0.1),
        ("encoder", "nn", 0.1, 0.314),
    ],
)
def test_the_rigid_table_shows_no_backlash_above_its_noise(sensors, compensator, radius_m, feed_m_s):
    d = _simulate(sensors, compensator, radius_m, feed_m_s)["diagnostics"]
    for end, (b, noise) in _backlash(d).items():
        assert abs(b) <= noise, (end, b, noise)
    assert backlash_text(d, "x")[0].endswith("none above its noise")
    spikes = d["reversal_spikes"]
    assert len(spikes) == 8 and all(s["decay_deg"] > 0 and s["decay_s"] > 0 for s in spikes)
    assert all(abs(s["height_m"]) > 5e-6 for s in spikes), spikes  # friction's lost motion, named a spike
    if compensator == "none":  # the axis stays behind at its extreme: outwards
        assert all(s["height_m"] > 50e-6 for s in spikes), spikes
    shares = [c["share_percent"] for c in d["contributions"]]
    assert max(shares) <= 100.0 and sum(shares) + d["unexplained_percent"] == pytest.approx(100.0)
    assert d["contributions"][0]["cause"].startswith("reversal spikes")


@pytest.fixture(scope="module")
def rigid_encoder_passes():
    """The encoder-sensor table's passes about the commanded centre: with friction, and frictionless."""
    out = {}
    for friction in ("karnopp", "frictionless"):
        rep = _simulate("encoder", "none", R, FEED, friction)
        out[friction] = [(rep[k]["_t"], rep[k]["_xy"], 1.0 if k == "ccw" else -1.0) for k in ("ccw", "cw")]
    return out


@pytest.mark.parametrize("friction", ["karnopp", "frictionless"])
@pytest.mark.parametrize(
    "ends_um",
    [
        dict.fromkeys(ENDS, 3.0),
        dict.fromkeys(ENDS, 5.0),
        dict.fromkeys(ENDS, 10.0),
        {"x_pos": 3.0, "x_neg": 10.0, "y_pos": 5.0},
    ],
)
def test_backlash_injected_into_the_simulated_table_is_recovered(rigid_encoder_passes, friction, ends_um):
    paths = []
    for t, xy, s in rigid_encoder_passes[friction]:
        theta, r = polar(xy, (0.0, 0.0))
        th, dr = _inject(theta, r - R, s, {k: v * 1e-6 for k, v in ends_um.items()})
        paths.append((t, np.column_stack([(R + dr) * np.cos(np.radians(th)), (R + dr) * np.sin(np.radians(th))])))
    d = evaluate_paths(paths, nominal_radius_m=R, reference_centre=(0.0, 0.0), pitch_m=PITCH)["diagnostics"]
    for end, (b, noise) in _backlash(d).items():
        want = ends_um.get(end, 0.0) * 1e-6
        if want:
            assert b == pytest.approx(want, rel=0.1) and abs(b) > noise, (end, b, noise)
        else:
            assert abs(b) <= noise, (end, b, noise)

"""A drive's backlash, which holds but does not jump, against friction's lost motion, which decays.

On a ball-screw drive with play and friction on the carriage, the carriage
stands at its reversal while the nut crosses the play, and then follows b / 2
behind in its new direction: the play's lost motion is continuous at the
reversal and holds over the half-circle.  The diagnosis reads it as the lost
motion held once friction's has decayed
(:func:`xytable.analysis.ballbar_hold.settled_holds`); this checks it on a
synthetic drive, on the simulated compliant table in semi-closed loop (3, 5
and 10 um of play, encoder sensors), and that the closed loop, whose scale
reads the carriage, shows none.
"""

import math

import numpy as np
import pytest

from xytable import Params
from xytable.analysis.ballbar import diagnose
from xytable.analysis.ballbar_hold import held_lost_motion
from xytable.analysis.metrics import polar
from xytable.core.validate import InputError
from xytable.report.polar_plot import backlash_text
from xytable.sim.circular_test import simulate

R, FEED, PITCH = 0.1, 0.314, 0.02
ENDS = ("x_pos", "x_neg", "y_pos", "y_neg")


def _lag(phi_deg: np.ndarray, play_m: float, stick_deg: float, decay_deg: float) -> np.ndarray:
    """An axis' lag behind the command in its direction of motion (m), ``phi_deg`` after its last reversal:
    b / 2 behind before it; at it the axis stands while the command moves on (R (1 - cos phi)), through the
    play and then for friction's stick (to ``stick_deg``), and the loop then takes back friction's part over
    ``decay_deg``.  Continuous everywhere; b / 2 behind again once friction's part has decayed."""
    stood = R * (1.0 - np.cos(np.radians(phi_deg)))
    played = np.minimum(stood, play_m)
    stuck = np.clip(stood - play_m, 0.0, R * (1.0 - math.cos(math.radians(stick_deg))))
    after = np.degrees(np.arccos(1.0 - play_m / R)) + stick_deg  # the arc at which the axis breaks away
    friction = np.where(phi_deg <= after, stuck, stuck * np.exp(-(phi_deg - after) / decay_deg))
    return played - play_m / 2 + friction


def _drive_pass(s: float, play_m: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    th = s * np.arange(0.0, 360.0, 0.02)  # in time order
    theta = np.radians(th)
    lx = _lag((s * th) % 180.0, play_m, 2.0, 2.0)
    ly = _lag((s * (th - 90.0)) % 180.0, play_m, 2.0, 2.0)
    x = R * np.cos(theta) - np.sign(-s * np.sin(theta)) * lx
    y = R * np.sin(theta) - np.sign(s * np.cos(theta)) * ly
    return np.degrees(np.arctan2(y, x)) % 360.0, np.hypot(x, y) - R + rng.normal(0.0, 0.1e-6, len(x))


@pytest.mark.parametrize("b_um", [3.0, 5.0, 10.0])
def test_a_drives_play_that_does_not_jump_is_recovered(b_um):
    rng = np.random.default_rng(3)
    passes = {d: _drive_pass(1.0 if d == "ccw" else -1.0, b_um * 1e-6, rng) for d in ("ccw", "cw")}
    found = diagnose(passes, radius_m=R, feed_m_s=FEED, pitch_m=PITCH, centre_m=(0.0, 0.0))
    for end in ENDS:
        b, noise = found[f"backlash_{end}_m"], found[f"backlash_{end}_noise_m"]
        assert b == pytest.approx(b_um * 1e-6, rel=0.1) and abs(b) > noise, (end, b, noise)
    assert set(found["backlash_after_deg"].values()) <= {20.0, 30.0}
    assert found["contributions"][0]["cause"].startswith(("backlash", "reversal spikes"))


def test_the_arc_left_out_must_leave_some_of_the_half_circle():
    passes = {"ccw": _drive_pass(1.0, 0.0, np.random.default_rng(0))}
    for bad in (0.0, 90.0, -5.0, math.nan):
        with pytest.raises(InputError, match="after_deg"):
            held_lost_motion(passes, radius_m=R, feed_m_s=FEED, pitch_m=PITCH, after_deg=bad)


def _compliant(drive: str, feedback: str) -> dict:
    """The circular test of the compliant twin, 100 mm at 0.1 m/s, at a loop fast enough (Kv 251 rad/s, Kp 30/s)
    that friction's lost motion decays within 20 degrees; encoder sensors, no compensator."""
    params = Params().with_changes(controller={"sensors": "encoder", "kv_rad_s": 251.0, "kp_per_s": 30.0})
    rep = simulate(compensator="none", radius_m=R, feed_m_s=0.1, params=params, plant="compliant-analytic",
                   drive=drive, feedback=feedback)  # fmt: skip
    return rep["diagnostics"]


@pytest.mark.parametrize("b_um", [3.0, 5.0, 10.0])
def test_the_ballbar_recovers_the_play_of_the_drive_in_semi_closed_loop(b_um):
    d = _compliant(f"backlash-{b_um:g}um", "semi-closed")
    for end in ENDS:
        b, noise = d[f"backlash_{end}_m"], d[f"backlash_{end}_noise_m"]
        assert b == pytest.approx(b_um * 1e-6, rel=0.1) and abs(b) > noise, (end, b, noise)
    assert backlash_text(d, "x")[0].endswith("X+, X- above noise")


def test_the_closed_loop_hides_the_play_from_the_tool():
    """The scale on the carriage closes the loop: the motor takes up the play, and the tool shows none."""
    d = _compliant("backlash-5um", "closed")
    for end in ENDS:
        assert abs(d[f"backlash_{end}_m"]) <= d[f"backlash_{end}_noise_m"] < 1e-6, end
    assert backlash_text(d, "y")[0].endswith("none above its noise")


def test_polar_of_the_simulated_passes_is_what_the_diagnosis_reads():
    """The held lost motion of the report's own passes equals what the diagnosis took, end by end."""
    params = Params().with_changes(controller={"sensors": "encoder", "kv_rad_s": 251.0, "kp_per_s": 30.0})
    rep = simulate(compensator="none", radius_m=R, feed_m_s=0.1, params=params, plant="compliant-analytic",
                   drive="backlash-3um", feedback="semi-closed")  # fmt: skip
    d = rep["diagnostics"]
    passes = {}
    for way in ("ccw", "cw"):
        theta, r = polar(rep[way]["_xy"], (0.0, 0.0))
        passes[way] = (theta, r - R)
    for end, label in zip(ENDS, ("X+", "X-", "Y+", "Y-"), strict=True):
        after = d["backlash_after_deg"][label]
        held = held_lost_motion(passes, radius_m=R, feed_m_s=0.1, pitch_m=PITCH, after_deg=after)
        assert held[f"backlash_{end}"][0] == pytest.approx(d[f"backlash_{end}_m"], abs=1e-12), end

"""The ball screw's axial force on the nut, written once for MuJoCo's tendon and the twin.

The tendon's length ``stretch`` (m) is lead / 2 pi * rotor angle - carriage
position; ``rate`` (m/s) its derivative.  Outside the dead band [lo, hi]
(the backlash; lo = hi = 0 for a preloaded nut) the flank in contact is a
spring, which MuJoCo applies from the tendon's ``stiffness`` and
``springlength`` exactly as :func:`spring` writes it, and a damper, which
the engine applies (:func:`damper`).

With play the contact is one-sided: the damper may slow the flank's
approach and separation but never pull the flanks together, so the total is
clamped to push only.  A preloaded nut (lo = hi) holds both flanks: its
spring and damper act both ways, as one linear element.
"""

from __future__ import annotations


def spring(stretch: float, stiffness: float, lo: float, hi: float) -> float:
    """The tendon's spring force (N, positive lengthens it): MuJoCo's dead-band spring."""
    if stretch > hi:
        return stiffness * (hi - stretch)
    if stretch < lo:
        return stiffness * (lo - stretch)
    return 0.0


def damper(stretch: float, rate: float, spring_n: float, damping: float, lo: float, hi: float) -> float:
    """The damper's force (N, positive lengthens) given the spring's: in contact only, and one-sided with play."""
    if lo == hi:
        return -damping * rate
    if stretch > hi:  # pushed past the upper flank: the total may only shorten the tendon
        d = -damping * rate
        return d if spring_n + d <= 0.0 else -spring_n
    if stretch < lo:
        d = -damping * rate
        return d if spring_n + d >= 0.0 else -spring_n
    return 0.0

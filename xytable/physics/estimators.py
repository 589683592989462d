"""What the PI law reads as velocity: velocity estimators as declared records, found by name as laws are.

An :class:`Estimator` is a gain design for the model of :mod:`xytable.control.estimator` (a mass driven by the
applied force, corrected by the converters' readings with gains L_x on the position's innovation and L_v on
the velocity's): its ``gains`` function, the servo's fields it takes, and the kernel's code.  ``measured``
has no gains: the loop reads the converter, bit for bit the loop without an estimator.

``ControllerParams.velocity_estimator`` names one: ``measured``, ``observer``, ``kalman``, ``module:NAME``,
``path/to/file.py:NAME`` or an installed plugin of the group ``xytable.estimators``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from xytable.core.registry import Registry
from xytable.core.validate import InputError

# With the disturbance state, the Kalman filter's friction is a random walk that can swing by DISTURBANCE_N
# within DISTURBANCE_TIME_S.  From a measured scan (3-100 ms; feedforward on the Karnopp plant, three circles):
# 30 ms gave the lowest G on the three together, against 10 ms first tried.  (The white force a sample, the
# process noise, is ControllerParams.kalman_force_noise_n.)
DISTURBANCE_N = 1.0
DISTURBANCE_TIME_S = 0.03
# ControllerParams' fields an estimator may take, each with what it is (for the refusal of one it does not)
OPTIONAL_FIELDS = {
    "estimator_bandwidth_hz": "sets the observer's poles",
    "estimator_disturbance": "is a velocity estimator's state",
    "estimator_friction": "is a velocity estimator's model",
    "estimator_force_noise_n": "is the Kalman filter's process noise",
}


class Design(NamedTuple):
    """What the gains are computed from: the axis' model and the sensors' codes."""

    sample_s: float
    mass_kg: float
    disturbance: bool  # a constant disturbance (the friction) as a third state
    position_code_m: float
    velocity_code_m_s: float | None  # None: the velocity is no converter of its own (an encoder's difference)
    bandwidth_hz: float  # the servo's estimator_bandwidth_hz, else its sensor's default
    force_noise_n: float  # the servo's estimator_force_noise_n, else DEFAULT_FORCE_NOISE_N


Gains = Callable[[Design], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Estimator:
    """A velocity estimator: ``gains(design)`` returns (L_x, L_v), each of the state's length (2, or 3 with
    the disturbance); None for the converter's own velocity.  ``fields``, the servo's optional estimator
    fields it takes (:data:`OPTIONAL_FIELDS`); ``code``, the kernel's (0: it runs no model)."""

    name: str
    gains: Gains | None
    fields: tuple[str, ...] = ()
    code: float = 1.0
    doc: str = ""

    def __post_init__(self) -> None:
        unknown = [f for f in self.fields if f not in OPTIONAL_FIELDS]
        if unknown:
            raise InputError(f"Estimator {self.name!r}: {unknown[0]!r} is none of {', '.join(OPTIONAL_FIELDS)}")
        if (self.gains is None) != (self.code == 0.0):
            raise InputError(f"Estimator {self.name!r}: code 0 is the one without gains, and only it")

    @property
    def models(self) -> bool:
        """Whether it runs a model of the axis (else the loop reads the converter)."""
        return self.gains is not None

    @property
    def takes_disturbance(self) -> bool:
        """Whether it can estimate the friction as a state of its own."""
        return "estimator_disturbance" in self.fields

    def at(self, bandwidth_hz: float) -> str:
        """ " at 25 Hz" where it takes a bandwidth, else "": what a figure or a message adds to its name."""
        return f" at {bandwidth_hz:g} Hz" if "estimator_bandwidth_hz" in self.fields else ""


def model(sample_s: float, mass_kg: float, disturbance: bool) -> tuple[np.ndarray, np.ndarray]:
    """The semi-implicit Euler step as x_(k+1) = A x_k + B f_k, state (x, v[, d])."""
    h = sample_s / mass_kg
    a = np.array([[1.0, sample_s, -sample_s * h], [0.0, 1.0, -h], [0.0, 0.0, 1.0]])
    b = np.array([sample_s * h, h, 0.0])
    n = 3 if disturbance else 2
    return a[:n, :n], b[:n]


def observer_gain(sample_s: float, mass_kg: float, bandwidth_hz: float, disturbance: bool) -> np.ndarray:
    """L_x of the current-form observer with every error pole at exp(-2 pi f T).

    The error obeys e+ = (A - L h) e with h = C A, C = (1, 0[, 0]); det(zI - A + L h) is
    det(zI - A) (1 + h (zI - A)^-1 L), affine in L, so matching the wanted polynomial at n points that are
    not A's eigenvalues (all 1) solves for L, repeated poles included."""
    a, _ = model(sample_s, mass_kg, disturbance)
    n = len(a)
    h = a[0]
    pole = math.exp(-2 * math.pi * bandwidth_hz * sample_s)
    zs = [-1.0 - k for k in range(n)]  # far from z = 1
    rows, rhs = [], []
    for z in zs:
        resolvent = np.linalg.inv(z * np.eye(n) - a)
        rows.append(h @ resolvent)
        rhs.append((z - pole) ** n / np.linalg.det(z * np.eye(n) - a) - 1.0)
    return np.linalg.solve(np.array(rows), np.array(rhs))


def kalman_gains(
    sample_s: float,
    mass_kg: float,
    disturbance: bool,
    position_code_m: float,
    velocity_code_m_s: float | None,
    force_noise_n: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(L_x, L_v) of the steady-state Kalman filter in current form: K = P C' (C P C' + R)^-1, with a white
    force of ``force_noise_n`` a sample as the process noise."""
    from scipy.linalg import solve_discrete_are  # imported here: only a Kalman set-up needs it

    a, b = model(sample_s, mass_kg, disturbance)
    n = len(a)
    c = np.eye(n)[:2] if velocity_code_m_s else np.eye(n)[:1]
    codes = [position_code_m, velocity_code_m_s] if velocity_code_m_s else [position_code_m]
    r = np.diag([max(q, 1e-12) ** 2 / 12 for q in codes])
    q = np.outer(b, b) * force_noise_n**2
    if disturbance:  # the friction as a random walk that can swing by DISTURBANCE_N within DISTURBANCE_TIME_S
        q[2, 2] += DISTURBANCE_N**2 * sample_s / DISTURBANCE_TIME_S
    q += np.eye(n) * 1e-30  # the Riccati solver needs Q > 0 where the noise reaches no state directly
    p = solve_discrete_are(a.T, c.T, q, r)
    k = p @ c.T @ np.linalg.inv(c @ p @ c.T + r)
    lx = k[:, 0]
    lv = k[:, 1] if k.shape[1] > 1 else np.zeros(n)
    return lx, lv


def _observer(d: Design) -> tuple[np.ndarray, np.ndarray]:
    lx = observer_gain(d.sample_s, d.mass_kg, d.bandwidth_hz, d.disturbance)
    return lx, np.zeros(len(lx))


def _kalman(d: Design) -> tuple[np.ndarray, np.ndarray]:
    return kalman_gains(d.sample_s, d.mass_kg, d.disturbance, d.position_code_m, d.velocity_code_m_s, d.force_noise_n)


ESTIMATORS: Registry[Estimator] = Registry(
    "velocity estimator",
    group="xytable.estimators",
    accepts=lambda obj: isinstance(obj, Estimator),
    expected="an xytable.physics.estimators.Estimator",
)
MEASURED = ESTIMATORS.add(Estimator("measured", None, code=0.0, doc="the converter's velocity (the paper)"))
OBSERVER = ESTIMATORS.add(
    Estimator(
        "observer",
        _observer,
        ("estimator_bandwidth_hz", "estimator_disturbance", "estimator_friction"),
        code=1.0,
        doc="Luenberger: every error pole at the one bandwidth",
    )
)
KALMAN = ESTIMATORS.add(
    Estimator(
        "kalman",
        _kalman,
        ("estimator_force_noise_n", "estimator_disturbance", "estimator_friction"),
        code=2.0,
        doc="the steady-state Kalman filter of the converters' codes and a white force",
    )
)


def estimator(name: str) -> Estimator:
    """The velocity estimator by name or reference (:class:`InputError` naming the choices for an unknown one)."""
    return ESTIMATORS.get(name)

"""Friction that changes: a scale, seeded spread between runs, warm-up drift and position ripple.

It composes with any friction law: a law names its force levels
(``FrictionLaw.levels``), and a variation multiplies those and nothing else.

* ``scale`` and ``spread_pct`` are fixed for a run: the levels times
  ``scale * (1 + spread_pct/100 * N(0, 1))``, one draw per axis from
  ``numpy.random.default_rng(seed)``, so the same seed gives the same run.
* drift and ripple change during the run, so the step rewrites the levels
  before each friction call (:func:`vary_levels`), by the factor
  ``(1 + d w(t)) (1 + a sin(2 pi x / lambda))`` with d = drift_pct/100,
  a = ripple_pct/100, t the time since warm-up began (``drift_t0_s`` at the
  run's start) and x the axis position.  ``w(t) = 1 - exp(-t/tau)`` for the
  ``exp`` warm-up, ``min(t/tau, 1)`` for the ``ramp``.  The ripple's
  wavelength defaults to the screw lead: one period per screw turn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from math import exp, sin

import numpy as np

from xytable.core.law import Block, FrictionLaw, Words
from xytable.core.validate import InputError, check_number
from xytable.physics.params import TableParams

DRIFT_SHAPES = ("exp", "ramp")
# Beyond these a ripple is no ripple of a guideway or a screw: finer, its phase x/lambda outruns the sample
# (below 1e-300 m it overflows); longer, it is a constant factor, which scale already is.
RIPPLE_WAVELENGTH_M = (1e-6, 1e3)
MAX_SCALE = 1e6  # a factor on the friction levels: past it a level is no force an amplifier meets (nor finite)

# The block the step reads: then each level's word offset in the law's parameters, then its base value.
WORDS = Block("drift", "tau_s", "ramp", "t0_s", "ripple", "wavenumber_rad_per_m", "n_levels")
DRIFT, TAU, RAMP, T0, RIPPLE, WAVENUMBER, N_LEVELS = WORDS
HEAD = len(WORDS)


@dataclass(frozen=True)
class Variation:
    """How the friction levels of a plant law differ from its parameters; the defaults change nothing."""

    scale: float = 1.0  # factor on every level (1.2: 20% more friction)
    spread_pct: float = 0.0  # 1-sigma random change of the levels per axis and run, %
    seed: int = 0  # for spread_pct
    drift_pct: float = 0.0  # change once warm, % (-20: 20% less friction)
    drift_tau_s: float = 300.0  # warm-up time constant (exp) or duration (ramp), s
    drift_shape: str = "exp"
    drift_t0_s: float = 0.0  # time since warm-up began at the run's start, s
    ripple_pct: float = 0.0  # amplitude of the ripple of the levels along the travel, %
    ripple_wavelength_m: float = TableParams.screw_lead_m

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "drift_shape":
                if value not in DRIFT_SHAPES:
                    raise InputError(f"Variation.drift_shape must be one of {DRIFT_SHAPES}, got {value!r}")
            elif f.name == "seed":
                if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                    raise InputError(f"Variation.seed must be a non-negative integer, got {value!r}")
            else:
                check_number("Variation", f.name, value)
        for name in ("scale", "drift_tau_s", "ripple_wavelength_m"):
            check_number("Variation", name, getattr(self, name), positive=True, allow_zero=False)
        check_number("Variation", "drift_t0_s", self.drift_t0_s, positive=True)
        check_number("Variation", "spread_pct", self.spread_pct, positive=True)
        # The factor must stay positive: friction never pushes.
        if self.drift_pct <= -100.0:
            raise InputError(f"Variation.drift_pct must be above -100, got {self.drift_pct}")
        if not abs(self.ripple_pct) < 100.0:
            raise InputError(f"Variation.ripple_pct must be within (-100, 100), got {self.ripple_pct}")
        if not self.scale <= MAX_SCALE:
            raise InputError(f"Variation.scale must be at most {MAX_SCALE:g} (a friction factor), got {self.scale:g}")
        if not RIPPLE_WAVELENGTH_M[0] <= self.ripple_wavelength_m <= RIPPLE_WAVELENGTH_M[1]:
            raise InputError(
                f"Variation.ripple_wavelength_m must be in [{RIPPLE_WAVELENGTH_M[0]:g}, {RIPPLE_WAVELENGTH_M[1]:g}] m "
                f"(a micrometre to a kilometre), got {self.ripple_wavelength_m:g}"
            )
        if not 0.0 <= self.spread_pct <= 30.0:
            raise InputError(f"Variation.spread_pct must be in [0, 30] (a 1-sigma spread), got {self.spread_pct}")

    @property
    def varies_in_run(self) -> bool:
        return self.drift_pct != 0.0 or self.ripple_pct != 0.0

    @property
    def is_identity(self) -> bool:
        return self == Variation(seed=self.seed)

    def factors(self) -> tuple[float, float]:
        """The fixed factor on each axis' levels: ``scale`` times the seeded spread."""
        if self.spread_pct == 0.0:
            return self.scale, self.scale
        draws = np.random.default_rng(self.seed).standard_normal(2)
        # a draw below -3.2 sigma at the largest spread would make friction negative: held at 5% of the level
        out = [self.scale * max(1.0 + self.spread_pct / 100.0 * float(d), 0.05) for d in draws]
        return out[0], out[1]

    def apply(self, laws: tuple[FrictionLaw, FrictionLaw]) -> tuple[FrictionLaw, FrictionLaw]:
        """The laws with the fixed factors applied; a law without levels cannot vary and is refused."""
        if self.is_identity:
            return laws
        out = []
        for law, factor in zip(laws, self.factors(), strict=True):
            if not law.levels:
                raise InputError(f"friction law {law.name!r} declares no force levels: it cannot be scaled or varied")
            if self.varies_in_run and law.native:
                raise InputError(
                    "drift and ripple change the friction levels during the run, but MuJoCo computes the "
                    f"{law.name} law: use a law xytable computes (karnopp, lugre)"
                )
            out.append(law.scaled(factor) if factor != 1.0 else law)
        return out[0], out[1]

    def words(self, law: FrictionLaw) -> list[float]:
        """The block :func:`vary_levels` reads for ``law`` (already scaled), or [] if nothing varies in the run."""
        if not self.varies_in_run:
            return []
        index = law.level_words()
        base = [float(getattr(law.params, n)) for n in law.levels]
        head = WORDS.pack(
            drift=self.drift_pct / 100.0,
            tau_s=self.drift_tau_s,
            ramp=self.drift_shape == "ramp",
            t0_s=self.drift_t0_s,
            ripple=self.ripple_pct / 100.0,
            wavenumber_rad_per_m=2.0 * math.pi / self.ripple_wavelength_m,
            n_levels=len(index),
        )
        return [*head, *map(float, index), *base]


def level_factor(ctx: Words, b: int, t: float, x: float) -> float:
    """The drift and ripple factor at time ``t`` (s, since the run began) and position ``x`` (m)."""
    f = 1.0
    if ctx[b + DRIFT] != 0.0:
        age = ctx[b + T0] + t
        tau = ctx[b + TAU]
        w = (age / tau if age < tau else 1.0) if ctx[b + RAMP] != 0.0 else 1.0 - exp(-age / tau)
        f *= 1.0 + ctx[b + DRIFT] * w
    if ctx[b + RIPPLE] != 0.0:
        f *= 1.0 + ctx[b + RIPPLE] * sin(ctx[b + WAVENUMBER] * x)
    return f


def vary_levels(ctx: Words, b: int, p: int, t: float, x: float) -> None:
    """Kernel: rewrite the law's level words at ``ctx[p:]`` for time ``t`` and position ``x``."""
    f = level_factor(ctx, b, t, x)
    n = int(ctx[b + N_LEVELS])
    at = b + HEAD
    for j in range(n):
        ctx[p + int(ctx[at + j])] = ctx[at + n + j] * f

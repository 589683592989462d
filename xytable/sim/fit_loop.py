"""Friction identified from any closed-loop log: the simulation error of the loop against the logged positions.

The servo loop (the run's gains and sensors) is simulated on the log's own
reference with a candidate friction law, on the analytic twin (about 0.1 of
an ``mj_step`` a sample, and within 1e-6 m of MuJoCo), and the law's
parameters are moved by ``scipy.optimize.least_squares`` until the simulated
positions meet the logged ones.  scipy rather than ``mujoco.sysid``: the
unknowns sit in xytable's own friction law and step, not in the MJCF, and the
loop's sensors and hold delay are part of what is simulated.

The residual is the true simulated position less the logged one, in um,
every ``decimate`` samples.  Each parameter is fitted in logarithm (a drop
or a Coulomb level as a logistic fraction of its static level), so it stays
positive and below its bound.  The two axes do not interact, so one
simulation perturbs parameter j of both, and the Jacobian is block-diagonal.

Refused rather than written:
- a loop whose simulation does not respond smoothly to its friction: with
  the paper's 0.25 mm and 1 cm/s converters in the loop, a change in a
  parameter moves the quantizers' switching and the stick-slip it drives,
  so a finite difference measures that, not the law.  The Stribeck
  experiment's slow plateaus, which enter the stick band again and again,
  do the same with an encoder.  The test compares the
  Jacobian over two steps (:data:`STEP`, 4 x :data:`STEP`);
- a fit whose 95% interval exceeds half of a level or of the Stribeck
  velocity (as the plateau fit).

A parameter's interval is the widest of three: the Jacobian's, with the
residual's correlation counted (its effective sample count: 10 000
correlated samples are not 10 000 independent ones); the change that raises
the cost, the other parameters refitted, by as much as the simulation's own
small-scale roughness moves it (:func:`_cost_floor`); and the spread of two
fits from different starts (:func:`_two_fits`).  The optimizer stops where
the roughness hides the minimum, and the Jacobian alone does not know it:
without the last two, intervals were 5 to 50 times narrower than the error.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.core.validate import InputError
from xytable.engine.plants import AnalyticPlant
from xytable.paths.base import Path
from xytable.physics.friction import FRICTION_LAWS
from xytable.physics.params import ControllerParams, Params
from xytable.sim.run import run

STEP = 1e-2  # finite difference in the fitted (log) coordinates: 1%, wider than the stick band's roughness
ROUGH = 0.25  # the two steps' Jacobians may differ by this fraction (of its norm) for a smooth loop
PROBE = 1e-4  # the roughness probe: 0.01% of a parameter
DISPLACE = 0.1  # the second fit's start: each parameter 10% off, alternately up and down
SPAN = math.log(20.0)  # a parameter stays within a factor 20 of its start

# What is fitted, per law: (field, None) in logarithm, (field, of) as a logistic fraction of field ``of``.
_KARNOPP_DIRECTION = (
    ("static_{}_n", None),
    ("drop_{}_n", "static_{}_n"),
    ("stribeck_{}_m_s", None),
    ("viscous_{}_n_s_per_m", None),
)
UNKNOWNS: dict[str, tuple[tuple[str, str | None], ...]] = {
    "karnopp": tuple((name.format(s), of and of.format(s)) for s in ("pos", "neg") for name, of in _KARNOPP_DIRECTION),
    "lugre": (
        ("static_n", None),
        ("coulomb_n", "static_n"),
        ("stribeck_m_s", None),
        ("stiffness_n_per_m", None),
        ("damping_n_s_per_m", None),
        ("viscous_n_s_per_m", None),
    ),
}
# Determined within half of themselves, or the fit is refused (the others are reported with their interval).
REQUIRED = {"karnopp": ("static", "drop", "stribeck"), "lugre": ("static", "coulomb", "stribeck", "stiffness")}


def twin(params: Params) -> AnalyticPlant:
    """The analytic twin at a log's sample, its physics stepped at the table's 250 us or finer: one step a sample
    at the default (where it equals MuJoCo's), four at a 1 ms drive's, so that a slow sample's log is not fitted
    with a coarser integration than the table's own."""
    fine = max(1, math.ceil(params.controller.sample_s / ControllerParams().sample_s - 1e-9))
    return AnalyticPlant(params, fine_substeps=fine)


def _theta(params: Any, law: str) -> np.ndarray:
    out = []
    for name, of in UNKNOWNS[law]:
        value = getattr(params, name)
        if of is None:
            out.append(math.log(value))
        else:
            r = min(max(value / getattr(params, of), 1e-3), 1 - 1e-3)
            out.append(math.log(r / (1 - r)))
    return np.array(out)


def _params(theta: np.ndarray, template: Any, law: str) -> Any:
    values: dict[str, float] = {}
    for (name, of), z in zip(UNKNOWNS[law], theta, strict=True):
        values[name] = math.exp(z) if of is None else values[of] / (1.0 + math.exp(-z))
    return dataclasses.replace(template, **values)


@dataclass(frozen=True)
class _Loop:
    """The simulation the fit moves: the loop on ``path`` with a candidate law per axis, against the log."""

    path: Path
    params: Params
    law: str
    start: tuple[Any, Any]
    logged_m: np.ndarray  # (m, 2): the log every ``decimate`` samples
    decimate: int
    duration_s: float

    def residual_um(self, theta: np.ndarray) -> np.ndarray:
        """Simulated true positions less logged ones, um: X's samples, then Y's."""
        base = FRICTION_LAWS.get(self.law)
        laws = tuple(
            base.with_params(_params(th, s, self.law)) for th, s in zip(np.split(theta, 2), self.start, strict=True)
        )
        tr = run(
            self.path,
            params=self.params,
            friction=laws,
            plant=twin(self.params),
            duration_s=self.duration_s,
            metrics=False,
        ).trace
        return ((tr.pos_m[:: self.decimate] - self.logged_m) * 1e6).T.ravel()

    def jacobian(self, theta: np.ndarray, step: float = STEP) -> np.ndarray:
        """Forward differences; parameter j of both axes moves in one simulation (the axes do not interact)."""
        f0, k = self.residual_um(theta), len(theta) // 2
        half = len(f0) // 2
        jac = np.zeros((len(f0), len(theta)))
        for j in range(k):
            moved = theta.copy()
            moved[[j, k + j]] += step
            d = (self.residual_um(moved) - f0) / step
            jac[:half, j], jac[half:, k + j] = d[:half], d[half:]
        return jac


def fit_loop(
    path: Path,
    x_log_m: np.ndarray,
    *,
    params: Params,
    law: str = "karnopp",
    start: tuple[Any, Any] | None = None,
    decimate: int = 10,
) -> dict[str, dict[str, Any]]:
    """Fit ``law`` per axis so that the loop simulated on ``path`` meets ``x_log_m`` (n, 2), m.

    ``start`` is each axis' starting parameters (default: the law's own, Table 1's curve).  Returns, per axis
    "x" and "y", the parameters, their 95% intervals, the residual and the fit's own diagnostics; a loop or a
    log that does not determine the law raises ValueError naming why.
    """
    start = start or (FRICTION_LAWS.get(law).params,) * 2
    loop = _Loop(
        path,
        params,
        law,
        start,
        np.asarray(x_log_m, dtype=float)[::decimate],
        decimate,
        len(x_log_m) * params.controller.sample_s,
    )
    fits = _two_fits(loop, np.concatenate([_theta(s, law) for s in start]))
    # the axes do not interact: each takes the better of the two fits on its own residual
    k, half = len(fits[0].x) // 2, len(fits[0].fun) // 2
    best = [min(fits, key=functools.partial(_axis_cost, axis=i, half=half)) for i in range(2)]
    theta = np.concatenate([best[0].x[:k], best[1].x[k:]])
    fine, coarse, r = loop.jacobian(theta), loop.jacobian(theta, 4 * STEP), loop.residual_um(theta)
    floor = _cost_floor(loop.residual_um, theta, r)
    spread = np.abs(fits[0].x - fits[1].x)
    out = {}
    for i, axis in enumerate("xy"):
        rows, cols = slice(i * half, (i + 1) * half), slice(i * k, (i + 1) * k)
        out[axis] = _axis_result(
            axis, theta[cols], fine[rows, cols], coarse[rows, cols], r[rows], spread[cols], floor[i], start[i], law
        )
        out[axis]["evaluations"] = sum(f.nfev for f in fits)
    return out


def _axis_cost(fit: Any, *, axis: int, half: int) -> float:
    """A fit's squared residual over one axis' half of the residuals (X first, then Y)."""
    part = fit.fun[axis * half : (axis + 1) * half]
    return float(part @ part)


def _two_fits(loop: _Loop, theta0: np.ndarray) -> list[Any]:
    """From the start and from 10% off it: where the simulation's small-scale roughness stops the optimizer
    short in a valley of the cost, the two stop apart, and the interval must cover that."""
    from scipy.optimize import least_squares  # imported here: only identification needs it

    bounds = (theta0 - SPAN, theta0 + SPAN)
    other = np.clip(theta0 + DISPLACE * (-1.0) ** np.arange(len(theta0)), *bounds)
    try:
        return [
            least_squares(
                loop.residual_um,
                t0,
                jac=loop.jacobian,
                bounds=bounds,
                x_scale="jac",
                ftol=1e-12,
                xtol=1e-10,
                gtol=1e-12,
            )
            for t0 in (theta0, other)
        ]
    except ValueError as exc:  # scipy's: residuals that are not finite, from a log the loop cannot follow
        raise InputError(f"the loop fit cannot follow the log ({exc}): is it the servo's own loop?") from None


def _cost_floor(residual_um: Any, theta: np.ndarray, r0: np.ndarray) -> tuple[float, float]:
    """Per axis, how much the cost (half the squared residual, um^2) moves for steps of :data:`PROBE`, too
    small for its curvature to show: the simulation's small-scale roughness, which a minimum cannot be
    told apart within."""
    k, half = len(theta) // 2, len(r0) // 2
    c0 = [0.5 * float(r0[i * half : (i + 1) * half] @ r0[i * half : (i + 1) * half]) for i in range(2)]
    floor = [0.0, 0.0]
    for j in range(k):
        for sign in (-1.0, 1.0):
            moved = theta.copy()
            moved[[j, k + j]] += sign * PROBE
            r = residual_um(moved)
            for i in range(2):
                c = 0.5 * float(r[i * half : (i + 1) * half] @ r[i * half : (i + 1) * half])
                floor[i] = max(floor[i], abs(c - c0[i]))
    return floor[0], floor[1]


def _axis_result(
    axis: str,
    theta: np.ndarray,
    jf: np.ndarray,
    jc: np.ndarray,
    r: np.ndarray,
    spread: np.ndarray,
    floor: float,
    template: Any,
    law: str,
) -> dict[str, Any]:
    """One axis' parameters and intervals, or a ValueError if the loop or the log does not determine them."""
    k = len(theta)
    rough = float(np.linalg.norm(jf - jc) / max(float(np.linalg.norm(jc)), 1e-300))
    if not rough <= ROUGH:
        raise InputError(
            f"the {axis.upper()} loop does not respond smoothly to its friction (the Jacobian over "
            f"two steps differs by {rough:.0%}): discrete events, the quantizers' codes or the stops in "
            "the stick band, set what the log shows, so a simulation-error fit cannot determine the "
            "law; an encoder's log that keeps moving (a circle, not slow plateaus) can"
        )
    values = _params(theta, template, law)
    cov_theta = _covariance(jf, r, k)
    names = [name for name, _ in UNKNOWNS[law]]
    grad = np.array(
        [
            [
                (getattr(_params(theta + STEP * np.eye(k)[j], template, law), n) - getattr(values, n)) / STEP
                for j in range(k)
            ]
            for n in names
        ]
    )
    # The widest of: the statistical interval; the parameter's change that raises the cost (each other
    # parameter refitted) by the roughness floor, 0.5 dp^2 / (J'J)^-1_pp = floor; the two fits' spread.
    cov_floor = 2.0 * floor * np.linalg.pinv(jf.T @ jf)
    ci = np.maximum.reduce(
        [
            1.96 * np.sqrt(np.maximum(np.diag(grad @ cov_theta @ grad.T), 0.0)),
            np.sqrt(np.maximum(np.diag(grad @ cov_floor @ grad.T), 0.0)),
            np.abs(grad @ spread),
        ]
    )
    out = {n: float(getattr(values, n)) for n in names}
    loose = [
        f"{n} {out[n]:.3g} +- {e:.2g}"
        for n, e in zip(names, ci, strict=True)
        if n.startswith(REQUIRED[law]) and not e <= 0.5 * out[n]
    ]
    if loose:
        raise InputError(
            f"the {axis.upper()} log does not determine the {law} law ({'; '.join(loose)}, 95%): "
            "it does not excite what those parameters do"
        )
    return {
        "law": law,
        "params": out,
        "ci95": dict(zip(names, map(float, ci), strict=True)),
        "residual_rms_m": float(np.sqrt(np.mean(r**2))) * 1e-6,
        "samples": len(r),
        "roughness": rough,
    }


def _covariance(jac: np.ndarray, r: np.ndarray, k: int) -> np.ndarray:
    """The parameters' covariance, the residual's variance scaled by its correlation time (effective samples)."""
    m = len(r)
    centred = r - r.mean()
    spectrum = np.fft.rfft(centred, 2 * m)
    acf = np.fft.irfft(spectrum * np.conj(spectrum))[:m] / max(float(centred @ centred), 1e-300)
    below = np.flatnonzero(acf < 0.05)
    lag = int(below[0]) if len(below) else m
    tau = 1.0 + 2.0 * float(np.sum(acf[1:lag]))  # samples per independent one
    sigma2 = float(r @ r) / max(m - k, 1) * max(tau, 1.0)
    return sigma2 * np.linalg.pinv(jac.T @ jac)

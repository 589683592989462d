"""``xytable identify --fit loop``: the simulation-error fit, on the experiment's log or on a user's closed-loop log."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.analysis import identify
from xytable.cli.common import UsageError
from xytable.core.validate import InputError
from xytable.physics.params import FrictionParams, Params
from xytable.sim.experiment import EXPERIMENTS

LOG_COLUMNS = ("t", "x_x", "x_y", "ref_x", "ref_y")  # s, m: the loop's positions and its commanded ones
JITTER = 0.01  # of the sample time: a time column printed to the microsecond still reads as one row a sample
DECIMATE_SAMPLES = 12_000  # residual samples per axis: a long log is compared every k-th sample


def loop_log(log: Any, params: Params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t, the logged positions (n, 2) and the reference (n, 2) of a two-axis log (a
    :class:`~xytable.analysis.drive_log.Log`), one row per servo sample."""
    missing = [c for c in LOG_COLUMNS if c not in log.data]
    if missing:
        raise UsageError(
            f"{log.path}: line {log.report['header_line']}: --fit loop needs the columns "
            f"{','.join(LOG_COLUMNS)} (both axes and their reference); missing "
            f"{','.join(missing)}"
        )
    t = log.data["t"]
    dt = params.controller.sample_s
    steps = np.diff(t)
    if not np.allclose(steps, dt, rtol=JITTER, atol=0):
        i = int(np.argmax(~np.isclose(steps, dt, rtol=JITTER, atol=0)))
        raise UsageError(
            f"{log.path}: line {log.lines[i + 1]}: the loop fit needs one row per servo sample "
            f"({dt * 1e6:g} us); this step is {steps[i] * 1e6:.6g} us"
        )
    d = log.data
    return t, np.column_stack([d["x_x"], d["x_y"]]), np.column_stack([d["ref_x"], d["ref_y"]])


def at_sample(params: Params, sample_s: float, source: str) -> Params:
    """The servo at a log's own sample: the twin steps at it, and MuJoCo's timestep divides it (the model is
    edited through MjSpec where the file's does not).  The sensors' velocity code is one position code per
    sample, so it changes with the sample, as a drive's differenced velocity does."""
    changes = {"sample_s": sample_s}
    try:
        p = params.with_changes(controller=changes)
        return p if p.controller_y is None else p.with_changes(controller_y=changes)
    except InputError as exc:
        raise UsageError(f"{source}: the servo cannot run at the log's {sample_s * 1e6:.4g} us sample: {exc}") from None


def _lugre_steady(p: dict[str, float]) -> dict[str, float]:
    """LuGre's steady curve as the slip law's: x_cr = vs and B = sigma2 (delta = 1), symmetric."""
    one = {"static": "static_n", "stribeck": "stribeck_m_s", "viscous": "viscous_n_s_per_m"}
    karnopp = {
        f"{k}_{s}_{u}": p[v]
        for s in ("pos", "neg")
        for (k, v), u in zip(one.items(), ("n", "m_s", "n_s_per_m"), strict=True)
    }
    for s in ("pos", "neg"):
        karnopp[f"drop_{s}_n"] = p["static_n"] - p["coulomb_n"]
    return karnopp


@dataclass(frozen=True)
class FitLaw:
    """A law ``identify`` fits: whether the plateau fit gives it (else the loop fit alone does), and its
    parameters as the slip law's steady curve, which identified.json always holds."""

    name: str
    plateau_fit: bool
    karnopp: Callable[[dict[str, float]], dict[str, float]]


FIT_LAWS = {f.name: f for f in (FitLaw("karnopp", True, dict), FitLaw("lugre", False, _lugre_steady))}


def start_laws(law: str, points: dict[str, list[dict[str, Any]]] | None) -> tuple | None:
    """Where the fit starts: the plateau fit where there are plateaus (loose or not), else the law's defaults."""
    if not FIT_LAWS[law].plateau_fit or not points:
        return None
    out = []
    for name in ("x", "y"):
        try:
            dirs = [identify.fit_direction(points[name], s, strict=False) for s in (1.0, -1.0)]
        except (InputError, RuntimeError):
            return None
        fields = identify.karnopp_params({"positive": dirs[0], "negative": dirs[1]})
        fields = {k: max(v, 1e-3) for k, v in fields.items()}
        try:
            out.append(FrictionParams(**fields))
        except InputError:
            return None
    return tuple(out)


def fit_logged(path_obj: Any, x_log: np.ndarray, params: Params, law: str, start: tuple | None) -> dict[str, Any]:
    from xytable.sim.fit_loop import fit_loop

    decimate = max(1, math.ceil(len(x_log) / DECIMATE_SAMPLES))
    return fit_loop(path_obj, x_log, params=params, law=law, start=start, decimate=decimate)


def axis_document(
    res: dict[str, Any], points: list[dict[str, Any]], mass_kg: float, v_max_m_s: float
) -> dict[str, Any]:
    """One axis of identified.json: the law's parameters, their Karnopp (steady-curve) form, and each direction
    as the plateau fit writes it, so that ``train``, ``--nominal`` and the figure read either fit alike."""
    p, ci = res["params"], res["ci95"]
    karnopp = FIT_LAWS[res["law"]].karnopp(p)
    speeds = [abs(q["v_m_s"]) for q in points] or [1e-3, v_max_m_s]
    directions = {}
    for direction, s in (("positive", "pos"), ("negative", "neg")):
        directions[direction] = {
            "static_n": karnopp[f"static_{s}_n"],
            "drop_n": karnopp[f"drop_{s}_n"],
            "stribeck_m_s": karnopp[f"stribeck_{s}_m_s"],
            "viscous_n_s_per_m": karnopp[f"viscous_{s}_n_s_per_m"],
            "mass_kg": mass_kg,
            "speed_range_m_s": [min(speeds), max(speeds)],
        }
    fit_info = {k: v for k, v in res.items() if k not in ("params", "law")}
    return {
        "karnopp": karnopp,
        res["law"]: p,
        "fit": {"method": "loop", **fit_info, "ci95": ci},
        **directions,
        "points": points,
    }


def check_args(args: argparse.Namespace) -> None:
    """The fit's options that do not fit together, refused before any work."""
    if not FIT_LAWS[args.law].plateau_fit and args.fit != "loop":
        raise UsageError(f"--law {args.law} is fitted by the loop's simulation error: add --fit loop")
    if args.experiment is not None and not EXPERIMENTS[args.experiment].plateaus and args.fit == "plateaus":
        raise UsageError("the circle has no constant-velocity plateaus: identify from it with --fit loop")
    if args.fit == "loop" and args.mass_kg is not None:
        raise UsageError("--mass-kg applies to the plateau fit: the loop fit simulates the table's own axis masses")

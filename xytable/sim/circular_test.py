"""The circular test's simulated passes: the table run ccw and cw, evaluated as ISO 230-4 asks."""

from __future__ import annotations

import dataclasses
import datetime
import math
from typing import Any

from xytable.analysis.circular import evaluate_paths
from xytable.control.nn_weights import load_weights
from xytable.paths import Circle
from xytable.physics.params import Params
from xytable.sim.run import run


def simulate(
    *, compensator: str, radius_m: float, feed_m_s: float, params: Any = None, weights: Any = None,
    friction: Any = "karnopp", variation: Any = None, nominal_friction: Any = None,
) -> dict[str, Any]:  # fmt: skip
    """Run the table ccw and cw on the circle, each with a one-revolution run-in and a 45-degree run-out."""
    period = 2 * math.pi * radius_m / feed_m_s
    paths = []
    for clockwise in (False, True):
        traj = Circle(radius_m=radius_m, frequency_hz=1.0 / period, clockwise=clockwise)
        r = run(
            traj,
            compensator=compensator,
            duration_s=period * (2 + 45 / 360),
            params=params,
            weights=weights,
            friction=friction,
            variation=variation,
            nominal_friction=nominal_friction,
            metrics=False,
        )
        sel = (r.trace.t >= period) & (r.trace.t <= 2 * period)  # the evaluated 360 degrees
        paths.append((r.trace.t[sel], r.trace.pos[sel]))
    p = params or Params()
    report = evaluate_paths(paths, nominal_radius_m=radius_m, reference_centre=(0.0, 0.0), pitch_m=p.table.screw_lead_m)
    uses_nn = weights is not None or bool({"nn", "nn-online"} & set(compensator.split("+")))
    report["conditions"].update(
        {
            "feed_m_s": feed_m_s,
            "compensator": compensator,
            "friction": _friction_name(friction),
            "nominal_friction": None if nominal_friction is None else _nominal_record(nominal_friction),
            "sensors": p.controller.sensors,
            "weights_digest": (weights or load_weights()).digest if uses_nn else None,
            "run_in_deg": 360.0,
            "run_out_deg": 45.0,
            "source": "simulation",
            "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        }
    )
    return report


def _friction_name(friction: Any) -> str:
    if isinstance(friction, str):
        return friction
    if isinstance(friction, tuple | list):
        names = [_friction_name(f) for f in friction]
        return names[0] if len(set(names)) == 1 else "/".join(names)
    return getattr(friction, "name", type(friction).__name__)


def _nominal_record(nominal: Any) -> Any:
    """The friction the compensators were told, per axis, as the report's conditions record it."""
    pair = nominal if isinstance(nominal, tuple | list) else (nominal, nominal)
    return {axis: dataclasses.asdict(p) for axis, p in zip("xy", pair, strict=True)}

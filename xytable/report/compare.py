"""``xytable compare``: compensators side by side on one path, against the sensors' own floor.

The floor is the same path with the same sensors on a plant with no friction
at all: what the quantized loop does on its own, which no compensator can
beat.  A compensator's gap closure is (none - it) / (none - floor), for G,
the spike and the settling error.  Every run goes through the batch runner,
on all cores.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from xytable.analysis.metrics import deviation_per_revolution
from xytable.batch import RunSpec, run_batch
from xytable.paths import Path, make_path
from xytable.physics.params import Params
from xytable.physics.variation import Variation
from xytable.sim.laws import nominal_for
from xytable.sim.run import RunResult

ORACLES = ("model",)  # compensators that know the plant's own friction
LEARNING = ("feedforward-adaptive", "nn-online", "reversal-pulse-learn", "repetitive")
FLOOR = "floor"
COLUMNS = {  # row key: metric key of the run
    "G_m": "circular_deviation_m",
    "spike_m": "max_reversal_spike_m",
    "max_contour_m": "max_contour_error_m",
    "rms_contour_m": "rms_contour_error_m",
    "settle_m": "step_settling_error_m",
}
CLOSED = ("G_m", "spike_m", "settle_m")  # the metrics a gap closure is given for
NEAR_FLOOR = 0.1  # a gap under 10% of the floor is too small to divide by


@dataclass(frozen=True)
class Setting:
    """What every row shares: the path, the sensors, the plant."""

    path: str = "circle"
    path_params: dict[str, Any] = field(default_factory=dict)
    sensors: str = "paper"
    friction: Any = "karnopp"
    variation: Variation | None = None
    params: Params = field(default_factory=Params)
    duration_s: float | None = None
    engine: str = "auto"
    nominal_friction: Any = None  # the identified law the model-based compensators believe (--nominal)

    def path_object(self) -> Path:
        return make_path(self.path, **self.path_params)

    def run_params(self) -> Params:
        p = self.params.with_changes(controller={"sensors": self.sensors})
        return p.with_changes(controller_y={"sensors": self.sensors}) if p.controller_y is not None else p


def is_oracle(name: str, nominal: Any = None) -> bool:
    """A compensator that knows the plant's own friction: ``model``, unless it was given a nominal law."""
    return nominal is None and any(part in ORACLES for part in name.split("+"))


def specs(compensators: Sequence[str], s: Setting) -> list[RunSpec]:
    """One run per compensator, then the floor: ``none`` on the frictionless plant."""
    params = s.run_params()
    common = {"path": s.path, "params": params, "duration_s": s.duration_s, "engine": s.engine,
              "path_params": dict(s.path_params)}  # fmt: skip
    out = [RunSpec(compensator=c, friction=s.friction, variation=s.variation,
                   nominal_friction=nominal_for(c, s.nominal_friction), **common) for c in compensators]  # fmt: skip
    out.append(RunSpec(compensator="none", friction="frictionless", **common))
    return out


def row_of(name: str, result: RunResult, nominal: Any = None) -> dict[str, Any]:
    m = result.metrics
    row: dict[str, Any] = {"compensator": name, "oracle": is_oracle(name, nominal_for(name, nominal))}
    for key, metric in COLUMNS.items():
        value = m.get(metric)
        row[key] = None if value is None else float(value)
    if "circle" in result.path.metrics and name != FLOOR:
        row["G_per_revolution_m"] = deviation_per_revolution(
            result.trace.t, result.trace.pos, period_s=result.path.period_s
        )
    return row


def closure(none: float | None, value: float | None, floor: float | None) -> float | None:
    """(none - value) / (none - floor); None where the gap is too small to divide by."""
    if none is None or value is None or floor is None or abs(none - floor) <= NEAR_FLOOR * abs(floor):
        return None
    return (none - value) / (none - floor)


def compare(compensators: Sequence[str], setting: Setting, *, workers: int | None = None) -> dict[str, Any]:
    """Rows for each compensator and the floor, with gap closures and the targets' verdicts."""
    if "none" not in compensators:
        compensators = ["none", *compensators]
    results = run_batch(specs(compensators, setting), workers=workers)
    rows = [row_of(c, r, setting.nominal_friction) for c, r in zip([*compensators, FLOOR], results, strict=True)]
    by = {r["compensator"]: r for r in rows}
    for r in rows:
        for key in CLOSED:
            r[f"closure_{key}"] = closure(by["none"][key], r[key], by[FLOOR][key])
    path = setting.path_object()
    return {
        "setting": {
            "path": path.describe(),
            "sensors": setting.sensors,
            "friction": results[0].friction,
            "variation": None if setting.variation is None else dataclasses.asdict(setting.variation),
            "duration_s": results[0].duration_s,
            "nominal_friction": None
            if setting.nominal_friction is None
            else [dataclasses.asdict(p) for p in setting.nominal_friction],
        },
        "rows": rows,
        "targets": targets(rows, setting, path),
        "_results": dict(zip([*compensators, FLOOR], results, strict=True)),
    }


def _best(rows: Sequence[dict], key: str) -> dict | None:
    """The non-oracle compensator with the smallest ``key``, other than none and the floor."""
    candidates = [r for r in rows if not r["oracle"] and r["compensator"] not in ("none", FLOOR) and r[key] is not None]
    return min(candidates, key=lambda r: r[key]) if candidates else None


def _closure_target(rows: Sequence[dict], key: str, need: float) -> dict[str, Any]:
    by = {r["compensator"]: r for r in rows}
    best = _best(rows, key)
    if best is None:
        return {"holds": None, "why": "no compensator besides none and oracles"}
    none, floor = by["none"][key], by[FLOOR][key]
    c = closure(none, best[key], floor)
    if c is None:  # none already within 10% of the floor: the best must stay within 10% of it
        ok = best[key] <= (1 + NEAR_FLOOR) * floor
        return {"holds": ok, "best": best["compensator"], "value_m": best[key], "floor_m": floor,
                "rule": "within 10% of the floor (none is already)"}  # fmt: skip
    return {"holds": c >= need, "best": best["compensator"], "closure": c, "need": need,
            "rule": f"closes >= {need:.0%} of the gap to the floor"}  # fmt: skip


def _cut_target(rows: Sequence[dict], key: str, need: float) -> dict[str, Any]:
    by = {r["compensator"]: r for r in rows}
    best = _best(rows, key)
    if best is None:
        return {"holds": None, "why": "no compensator besides none and oracles"}
    cut = 1 - best[key] / by["none"][key]
    return {"holds": cut >= need, "best": best["compensator"], "cut": cut, "need": need,
            "rule": f"cuts it by >= {need:.0%} against none"}  # fmt: skip


def targets(rows: Sequence[dict], setting: Setting, path: Path) -> dict[str, dict[str, Any]]:
    """The issue's targets that apply to this path and these sensors, each with whether it holds."""
    out: dict[str, dict[str, Any]] = {}
    if "circle" in path.metrics:
        default = path == make_path("circle", clockwise=path.clockwise)
        if setting.sensors == "paper":
            out["G"] = _closure_target(rows, "G_m", 0.9)
            out["spike"] = _closure_target(rows, "spike_m", 0.8)
        elif setting.sensors == "encoder":
            need = 0.9 if default else 0.8
            out["G"] = _cut_target(rows, "G_m", need)
            out["spike"] = _cut_target(rows, "spike_m", need)
        if setting.sensors == "encoder" and default:
            learning = _learning_target(rows, setting)
            if learning is not None:
                out["nn-online"] = learning
    if "steps" in path.metrics:
        out["settle"] = _cut_target(rows, "settle_m", 0.5)
    return out


def _plant_kind(setting: Setting) -> str | None:
    """``karnopp`` (the paper's plant), ``lugre`` or ``drift``: the plants the learning target names."""
    laws = setting.friction if isinstance(setting.friction, tuple | list) else (setting.friction,)
    names = {law if isinstance(law, str) else law.name for law in laws}
    v = setting.variation
    if v is not None and v.drift_pct != 0.0 and names == {"karnopp"}:
        return "drift"
    if v is not None:
        return None
    return "karnopp" if names == {"karnopp"} else "lugre" if names == {"lugre"} else None


def _learning_target(rows: Sequence[dict], setting: Setting) -> dict[str, Any] | None:
    """nn-online from scratch against the offline network: within 1.2x of its G in at most 20 revolutions,
    and still there at the end, on the paper's plant; better than it at the end on LuGre and drift."""
    by = {r["compensator"]: r for r in rows}
    kind, online, offline = _plant_kind(setting), by.get("nn-online"), by.get("nn")
    if kind is None or online is None or offline is None or not online.get("G_per_revolution_m"):
        return None
    g, ref = online["G_per_revolution_m"], offline["G_m"]
    if kind == "karnopp":
        reached = next((i for i, x in enumerate(g[:20], start=1) if x <= 1.2 * ref), None)
        if reached is None and len(g) < 20:
            return {"holds": None, "why": f"nn-online ran {len(g)} revolutions, not within 1.2x of nn yet: the "
                    "target allows 20 (--duration 40 on the default circle)"}  # fmt: skip
        holds = reached is not None and g[-1] <= 1.2 * ref
        rule = "from scratch, within 1.2x of nn's G in <= 20 revolutions"
        when = f"from revolution {reached}" if reached is not None else "never within 1.2x in 20 revolutions"
    else:
        holds, reached = g[-1] < ref, None
        rule, when = "from scratch, ends better than nn", f"after {len(g)} revolutions"
    how = f"nn-online {g[-1] * 1e6:.1f} µm at the end ({when}), nn {ref * 1e6:.1f} µm"
    return {"holds": holds, "best": "nn-online", "rule": rule, "how": how, "reached_revolution": reached,
            "final_m": g[-1], "offline_m": ref}  # fmt: skip


def _um(value: float | None) -> str:
    return "-" if value is None else f"{value * 1e6:.1f}"


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{value:.0%}"


def markdown(doc: dict[str, Any]) -> str:
    head = ("| compensator | G [µm] | spike [µm] | max contour [µm] | settle [µm] | closure G | closure spike "
            "| closure settle |")  # fmt: skip
    lines = [head, "|" + "---|" * 8]
    for r in doc["rows"]:
        name = f"{r['compensator']} (oracle)" if r["oracle"] else r["compensator"]
        cells = [_um(r["G_m"]), _um(r["spike_m"]), _um(r["max_contour_m"]), _um(r["settle_m"])]
        cells += [_pct(r[f"closure_{k}"]) for k in CLOSED]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def target_lines(doc: dict[str, Any]) -> list[str]:
    """One line per target: what it asks, whether it holds, and by how much."""
    out = []
    for metric, t in doc["targets"].items():
        if t["holds"] is None:
            out.append(f"target {metric}: not judged ({t['why']})")
            continue
        verdict = "holds" if t["holds"] else "does NOT hold"
        if "how" in t:
            how = t["how"]
        elif "closure" in t:
            how = f"{t['best']} closes {t['closure']:.0%} of the gap"
        elif "cut" in t:
            how = f"{t['best']} cuts it {t['cut']:.0%}"
        else:
            how = f"{t['best']} at {t['value_m'] * 1e6:.1f} µm against a floor of {t['floor_m'] * 1e6:.1f} µm"
        out.append(f"target {metric} ({t['rule']}): {verdict}: {how}")
    return out


def public(doc: dict[str, Any]) -> dict[str, Any]:
    """The document without the runs themselves, for JSON."""
    return {k: v for k, v in doc.items() if not k.startswith("_")}

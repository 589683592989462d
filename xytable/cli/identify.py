"""``xytable identify``: the slip law per axis and direction, from the Stribeck experiment or a user's log."""

from __future__ import annotations

import argparse
import datetime
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from xytable.analysis import identify
from xytable.analysis.ballbar_export import read_rows
from xytable.analysis.csv_log import numeric_columns
from xytable.cli.common import Formatter, UsageError, add_out_option, claim_out, finite_float
from xytable.cli.identify_loop import FIT_LAWS, axis_document, check_args, fit_logged, loop_log, start_laws
from xytable.cli.plant_options import (
    add_plant_options,
    gains_from,
    given_plant_options,
    given_servo_options,
    plant_from,
)
from xytable.core.atomic import atomic_path
from xytable.core.files import LOG_MAX_BYTES, read_bytes
from xytable.core.version import __version__
from xytable.report.output import check_output_file, staged_output
from xytable.sim.experiment import EXPERIMENTS


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "identify", help="friction from constant-velocity plateaus: the experiment, or your own log",
        formatter_class=Formatter,
        description="Writes identified.json (the slip law per axis and direction, 95%% intervals, the residual "
        "and where the data came from), stribeck.png and, for the experiment, log.csv.  The log's header is "
        "t (s), x (m) and force (N), or x_x, x_y, force_x, force_y for two axes; current_* (A) with --kt.",
    )  # fmt: skip
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--experiment", choices=tuple(EXPERIMENTS),
                     help="run the experiment on the simulated table: the plateaus, or a circle of 0.14 m at "
                     "0.8 Hz (0.70 m/s: a closed-loop log with no plateaus, for --fit loop)")  # fmt: skip
    src.add_argument("--from-csv", type=Path, help="a log: plateaus out and back (t, x, force), or for --fit loop "
                     "any closed-loop log of both axes (t, x_x, x_y, ref_x, ref_y)")  # fmt: skip
    p.add_argument(
        "--fit",
        choices=("plateaus", "loop"),
        default=None,
        help="plateaus: the slip law through steady (v, F) points; loop: the loop simulated on the log's "
        "reference, its friction fitted to the logged positions (default: plateaus, loop for the circle)",
    )
    p.add_argument(
        "--law",
        choices=tuple(FIT_LAWS),
        default=next(iter(FIT_LAWS)),
        help="the law fitted: lugre (with its presliding stiffness and damping) needs --fit loop",
    )
    p.add_argument(
        "--mass-kg", type=masses_kg,
        help="the moving mass in kg, M for every axis or MX,MY, to take the inertia out of settling plateaus "
        "(default: the table's for the experiment; fitted for a log)",
    )  # fmt: skip
    p.add_argument("--kt", type=finite_float("kt"), help="N per A, to read current_* columns as forces")
    p.add_argument(
        "--export-reference", type=Path,
        help="write the experiment's reference to this CSV (t, x, v in s, m, m/s), to run it on a real machine",
    )  # fmt: skip
    add_plant_options(p, beliefs=False)  # identify runs no compensator
    add_out_option(p, "out/identify")
    p.set_defaults(func=cmd_identify)


def masses_kg(text: str) -> dict[str, float]:
    """``M`` or ``MX,MY`` as {"x": ..., "y": ...}, each a positive finite number."""
    parse = finite_float("mass-kg")
    parts = [parse(v) for v in text.split(",")]
    if len(parts) not in (1, 2):
        raise argparse.ArgumentTypeError(f"--mass-kg takes M or MX,MY, got {text!r}")
    return {"x": parts[0], "y": parts[-1]}


def _columns(path: Path) -> dict[str, np.ndarray]:
    """A log's columns by header name; problems name the line and column."""
    rows = read_rows(path)
    header = [h.strip() for h in rows[0]]
    return dict(zip(header, _numbers(path, rows, header).T, strict=True))


def _log_columns(path: Path, kt: float | None) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """t and, per axis found, (x, force) from a log; problems name the line and column."""
    col = _columns(path)
    header = list(col)
    if "t" not in col:
        raise UsageError(f"{path}: line 1: missing column 't' (header is {','.join(header)})")
    axes = {}
    for suffix, name in (("", "x"), ("_x", "x"), ("_y", "y")):
        if f"x{suffix}" not in col:
            continue
        force = col.get(f"force{suffix}")
        if force is not None and kt is not None:
            raise UsageError(f"{path}: --kt applies to current columns, and force{suffix} is a force")
        if force is None and f"current{suffix}" in col:
            if kt is None:
                raise UsageError(f"{path}: column current{suffix} is a current: give --kt (N per A)")
            force = kt * col[f"current{suffix}"]
        if force is None:
            raise UsageError(f"{path}: line 1: x{suffix} has no force{suffix} or current{suffix} column")
        axes[name] = (col[f"x{suffix}"], force)
    if not axes:
        raise UsageError(f"{path}: line 1: no position column x, x_x or x_y (header is {','.join(header)})")
    return col["t"], axes


def _numbers(path: Path, rows: list[list[str]], header: list[str]) -> np.ndarray:
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise UsageError(f"{path}: line {line}: {len(row)} fields, the header has {len(header)}")
    return numeric_columns(path, rows, tuple(header))


def cmd_identify(args: argparse.Namespace) -> int:
    claim_out(args)
    plateaus = args.experiment is None or EXPERIMENTS[args.experiment].plateaus
    args.fit = args.fit or ("plateaus" if plateaus else "loop")
    check_args(args)
    if args.experiment is not None and args.kt is not None:
        raise UsageError("--kt applies to a log's current columns (--from-csv)")
    if args.export_reference is not None:
        if args.experiment is None:
            raise UsageError("--export-reference applies to --experiment")
        check_output_file(args.export_reference, option="--export-reference")
    if args.from_csv is not None:
        t, axes, masses, source, log, reference, loop = _from_log(args)
    else:
        t, axes, masses, source, log, reference, loop = _experiment(args)
    for name, (x, force) in axes.items():
        identify.check_log(t, {f"x_{name}": x, f"force_{name}": force}, source.get("log", "the experiment"))
    if args.fit == "loop":
        results = _fit_loop(args, axes, t, masses, loop)
    else:
        results = {name: identify.identify_axis(t, x, f, masses[name]) for name, (x, f) in axes.items()}
    doc = _document(results, source, args)
    with staged_output(args.out, replace=args.force) as tmp:
        (tmp / "identified.json").write_text(json.dumps(doc, indent=2) + "\n")
        from xytable.report.identify_figures import stribeck_figure

        stribeck_figure(results, tmp / "stribeck.png")
        if log is not None:
            np.savetxt(tmp / "log.csv", log, delimiter=",", header="t,x_x,x_y,force_x,force_y,ref_x,ref_y",
                       comments="")  # fmt: skip

    if args.export_reference is not None:
        with atomic_path(args.export_reference, output=True) as tmp_ref:
            np.savetxt(tmp_ref, reference, delimiter=",", header="t,x,v", comments="")
        print(f"wrote {args.export_reference}")
    for name, axis in doc["axes"].items():
        print(f"{name.upper()}: " + ", ".join(f"{k} {v:.4g}" for k, v in axis[doc["law"]].items()))
    print(f"wrote {args.out}")
    return 0


def _experiment(args: argparse.Namespace) -> tuple[Any, ...]:
    """The experiment run on the simulated table: its log, and for the loop fit the path and servo it ran."""
    plant = plant_from(args)
    path, params, tr = EXPERIMENTS[args.experiment].run(plant.params, plant.friction)
    axes = {name: (tr.pos_meas[:, i], tr.force[:, i]) for i, name in enumerate("xy")}
    masses = args.mass_kg or dict(zip("xy", plant.params.axis_mass_kg, strict=True))
    source = {"experiment": path.describe(), "sensors": plant.params.controller.sensors,
              "friction": [law.name for law in plant.friction]}  # fmt: skip
    log = np.column_stack([tr.t, tr.pos_meas, tr.force, tr.ref])
    return tr.t, axes, masses, source, log, np.column_stack([tr.t, tr.ref[:, 0], tr.ref_vel[:, 0]]), (path, params)


def _from_log(args: argparse.Namespace) -> tuple[Any, ...]:
    """A user's log: the plateau fit takes no plant option; the loop fit takes the servo's (the log's loop)."""
    given = given_plant_options(args)
    servo = set(given_servo_options(args)) if args.fit == "loop" else set()
    wrong = [g for g in given if g not in servo]
    if wrong:
        raise UsageError(
            f"{wrong[0]} does not apply to a log (--from-csv): it is the simulated table's"
            + (" friction; the log's loop takes only the servo options" if args.fit == "loop" else "")
        )
    source = {
        "log": str(args.from_csv),
        "sha256": hashlib.sha256(read_bytes(args.from_csv, what="the log", max_bytes=LOG_MAX_BYTES)).hexdigest(),
    }
    if args.fit != "loop":
        t, axes = _log_columns(args.from_csv, args.kt)
        return t, axes, {a: args.mass_kg[a] if args.mass_kg else None for a in axes}, source, None, None, None
    from xytable.paths.logged import Logged

    params = gains_from(args)
    t, x, ref = loop_log(args.from_csv, _columns(args.from_csv), params)
    identify.check_log(t, {"x_x": x[:, 0], "x_y": x[:, 1], "ref_x": ref[:, 0], "ref_y": ref[:, 1]}, str(args.from_csv))
    axes = {name: (x[:, i], np.zeros(len(t))) for i, name in enumerate("xy")}
    masses = args.mass_kg or dict(zip("xy", params.axis_mass_kg, strict=True))
    path = Logged(x_m=ref, sample_s=params.controller.sample_s)
    return t, axes, masses, {**source, "sensors": params.controller.sensors}, None, None, (path, params)


def _fit_loop(args: argparse.Namespace, axes: dict[str, Any], t: np.ndarray, masses: dict[str, float],
              loop: tuple[Any, Any]) -> dict[str, Any]:  # fmt: skip
    """Per axis, the loop fit's result as identified.json holds it, started from the plateaus where there are."""
    path, params = loop
    points = {name: identify.plateaus(t, x, f) for name, (x, f) in axes.items()} if args.experiment == "stribeck" \
        else {name: [] for name in axes}  # fmt: skip
    start = start_laws(args.law, points, masses)
    x_log = np.column_stack([axes["x"][0], axes["y"][0]])
    fitted = fit_logged(path, x_log, params, args.law, start)
    v_max = float(np.max(np.abs(path.sample(np.arange(len(t)) * params.controller.sample_s)[1])))
    return {name: axis_document(fitted[name], points[name], masses[name], v_max) for name in axes}


def _document(results: dict[str, dict[str, Any]], source: dict[str, Any], args: argparse.Namespace) -> dict[str, Any]:
    axes = {}
    for name, res in results.items():
        if args.fit == "loop":  # already in the document's form
            axes[name] = res
            continue
        axes[name] = {"karnopp": identify.karnopp_params(res), "positive": res["positive"],
                      "negative": res["negative"], "points": res["points"]}  # fmt: skip
    return {"law": args.law, "method": args.fit, "axes": axes, "provenance": {**source, "xytable": __version__,
            "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")}}  # fmt: skip

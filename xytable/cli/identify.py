"""``xytable identify``: the slip law per axis and direction, from the Stribeck experiment or a user's log."""

from __future__ import annotations

import argparse
import datetime
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from xytable.analysis import drive_log, identify
from xytable.cli.common import Formatter, UsageError, add_out_option, claim_out, finite_float
from xytable.cli.identify_log import (
    LOOP_ROLES,
    add_log_options,
    check_log_args,
    locate,
    pieces_of,
    plateau_logs,
    spec_from,
    summary,
    write_plateaus,
)
from xytable.cli.identify_loop import (
    FIT_LAWS,
    at_sample,
    axis_document,
    check_args,
    fit_logged,
    loop_log,
    start_laws,
)
from xytable.cli.plant_options import (
    add_plant_options,
    gains_from,
    given_plant_options,
    given_servo_options,
    plant_from,
)
from xytable.core.atomic import atomic_path
from xytable.core.provenance import SCHEMA_VERSION, provenance
from xytable.core.validate import InputError
from xytable.physics.continuous import FIT_SPEEDS_M_S, simscape_terms
from xytable.physics.params import FrictionParams
from xytable.physics.sensors import ENCODER, PAPER
from xytable.report.output import check_output_file, staged_output
from xytable.sim.experiment import EXPERIMENTS


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "identify",
        help="friction from constant-velocity plateaus: the experiment, or your own log",
        formatter_class=Formatter,
        description="Writes identified.json (the slip law per axis and direction, 95% intervals, the residual "
        "and where the data came from), plateaus.csv (every plateau: its file and lines, speed, force), "
        "stribeck.png and, for the experiment, log.csv.  A log's columns are t, x (or v) and force (or current), "
        "with _x and _y for two axes, in SI unless --units says otherwise; --columns maps your header's names, "
        "and the names xytable writes (log.csv's and trace.csv's: t_s, x_pos_meas_m, x_force_n, x_ref_m, ...) are "
        "read as they are.  "
        "The experiment runs with an encoder unless --sensors says otherwise.",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--experiment",
        choices=tuple(EXPERIMENTS),
        help="run the experiment on the simulated table, with an encoder unless --sensors is given: "
        "the plateaus, or a circle of 0.14 m at 0.8 Hz (0.70 m/s: a closed-loop log with no "
        "plateaus, for --fit loop)",
    )
    src.add_argument(
        "--from-csv",
        type=Path,
        nargs="+",
        metavar="LOG",
        help="one log or several of one machine, fitted together: constant-velocity plateaus (t, x or v, "
        "force or current: staircases, out and back, or both), or for --fit loop one closed-loop log of "
        "both axes (t, x_x, x_y, ref_x, ref_y)",
    )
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
        "--mass-kg",
        type=masses_kg,
        help="the moving mass in kg, M for every axis or MX,MY, to take the inertia out of the plateaus "
        "(default: the table's for the experiment; for a log, bounded by the ramps' impulses)",
    )
    p.add_argument("--kt", type=finite_float("kt"), help="N per A, to read a current column (in A) as a force")
    p.add_argument(
        "--export-reference",
        type=Path,
        help=f"write the experiment's reference to this CSV ({REFERENCE_HEADER}), to run it on a real machine",
    )
    add_log_options(p)
    add_plant_options(p, beliefs=False, drive=False)  # identify runs no compensator, on the rigid table
    add_out_option(p, "out/identify")
    p.set_defaults(func=cmd_identify)


# trace.csv's names for the same quantities (the converter's position, the applied force, the reference), which
# identify --from-csv reads before the names without units it wrote before (t,x_x,x_y,force_x,force_y,ref_x,ref_y)
EXPERIMENT_LOG_HEADER = "t_s,x_pos_meas_m,y_pos_meas_m,x_force_n,y_force_n,x_ref_m,y_ref_m"
REFERENCE_HEADER = "t_s,x_ref_m,x_ref_vel_m_s"  # --export-reference: X's reference, to run on a machine


MAX_MASS_KG = 1e5  # 100 t: past any machine axis' moving mass


def masses_kg(text: str) -> dict[str, float]:
    """``M`` or ``MX,MY`` as {"x": ..., "y": ...}, each a positive finite number."""
    parse = finite_float("mass-kg")
    parts = [parse(v) for v in text.split(",")]
    if len(parts) not in (1, 2):
        raise argparse.ArgumentTypeError(f"--mass-kg takes M or MX,MY, got {text!r}")
    if max(parts) > MAX_MASS_KG:  # the fit's impulses, M dv, would overflow long before
        raise argparse.ArgumentTypeError(f"--mass-kg {text}: at most {MAX_MASS_KG:g} kg, an axis' moving mass")
    return {"x": parts[0], "y": parts[-1]}


def _export_reference(path: Path, reference: np.ndarray | None) -> None:
    if reference is None:  # not reached: --export-reference is refused above without --experiment
        raise RuntimeError("--export-reference: the experiment gave no reference")
    path.parent.mkdir(parents=True, exist_ok=True)  # as --out's own parents are made
    with atomic_path(path, output=True) as tmp_ref:
        np.savetxt(tmp_ref, reference, delimiter=",", header=REFERENCE_HEADER, comments="")


def cmd_identify(args: argparse.Namespace) -> int:
    claim_out(args)
    plateaus = args.experiment is None or EXPERIMENTS[args.experiment].plateaus
    args.fit = args.fit or ("plateaus" if plateaus else "loop")
    check_args(args)
    check_log_args(args)
    if args.export_reference is not None:
        if args.experiment is None:
            raise UsageError("--export-reference applies to --experiment")
        check_output_file(args.export_reference, option="--export-reference")
    if args.from_csv is not None:
        src = _loop_log(args) if args.fit == "loop" else _plateau_logs(args)
    else:
        src = _experiment(args)
    if args.fit == "loop":
        results = _fit_loop(args, src)
    else:
        results = {name: _identified(args, src, name) for name in src.pieces}
    doc = _document(results, src, args)
    with staged_output(args.out, replace=args.force) as tmp:
        (tmp / "identified.json").write_text(json.dumps(doc, indent=2) + "\n")
        if args.fit == "plateaus":
            write_plateaus(tmp / "plateaus.csv", results)
        from xytable.report.identify_figures import stribeck_figure

        stribeck_figure(results, tmp / "stribeck.png")
        if src.log is not None:
            np.savetxt(tmp / "log.csv", src.log, delimiter=",", header=EXPERIMENT_LOG_HEADER, comments="")
        if args.export_reference is not None:  # inside the staging: if it fails, --out is not put in place
            _export_reference(Path(args.export_reference), src.reference)
    if args.export_reference is not None:
        print(f"wrote {args.export_reference}")
    for line in summary(doc):
        print(line)
    print(f"wrote {args.out}")
    return 0


@dataclass
class Source:
    """What is identified: per axis the gap-free pieces (t, x, force), the masses, and where they came from."""

    pieces: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]]
    masses: dict[str, float | None]
    source: dict[str, Any]
    log: np.ndarray | None = None  # the experiment's, written as log.csv
    reference: np.ndarray | None = None
    loop: tuple[Any, Any] | None = None  # the loop fit's path and servo
    locate: Any = None  # fills each point's file and lines
    laws: tuple[Any, ...] = ()  # the experiment's true friction
    sample_s: float | None = None  # the experiment's, or the logs'


def _identified(args: argparse.Namespace, src: Source, name: str) -> dict[str, Any]:
    """One axis' plateau fit; with the paper's sensors in the experiment, a refusal names them as the cause."""
    try:
        res = identify.identify_pieces(src.pieces[name], src.masses[name])
    except InputError as exc:
        if args.experiment is None or src.source.get("sensors") != PAPER.name:
            raise
        raise InputError(f"{name.upper()}: {exc}.  {paper_sensor_cause(src, name)}") from None
    if src.locate is not None:
        src.locate(res["points"], name)
    return res


def paper_sensor_cause(src: Source, name: str) -> str:
    """The measured reason the paper's sensors fail the experiment: the plateaus' forces against the true law."""
    t, x, f = src.pieces[name][0]
    law = src.laws["xy".index(name)]
    points, _ = identify.find_plateaus([(t, x, f)])
    moving = [p for p in points if abs(p["v_m_s"]) > 0]
    if not moving or law.steady_state is None:
        return "The cause is the paper's sensors (a 1 cm/s velocity code): identify with --sensors encoder"
    v = np.array([p["v_m_s"] for p in moving])
    err = np.abs(np.array([p["force_n"] for p in moving]) - law.steady_state(v, law.params))
    worst = int(np.argmax(err))
    return (
        f"The cause is the paper's sensors: their 1 cm/s velocity code makes the axis stick and slip, so the "
        f"plateaus' mean forces are off the true law by up to {err[worst]:.2g} N ({abs(v[worst]) * 1e3:.3g} mm/s; "
        f"median {np.median(err):.2g} N over {len(moving)} plateaus): identify with --sensors encoder"
    )


def _experiment(args: argparse.Namespace) -> Source:
    """The experiment on the simulated table (with an encoder unless --sensors says otherwise): its log, and for
    the loop fit the path and servo it ran."""
    plant = plant_from(args)
    params = plant.params
    if "--sensors" not in given_plant_options(args):  # the paper's converters defeat either fit (README)
        params = params.with_changes(controller={"sensors": ENCODER.name})
        if params.controller_y is not None:
            params = params.with_changes(controller_y={"sensors": ENCODER.name})
    path, ran, tr = EXPERIMENTS[args.experiment].run(params, plant.friction)
    masses = args.mass_kg or dict(zip("xy", params.axis_mass_kg, strict=True))
    source = {
        "experiment": path.describe(),
        "sensors": params.controller.sensors,
        "friction": [law.name for law in plant.friction],
    }
    return Source(
        pieces={name: [(tr.t_s, tr.pos_meas_m[:, i], tr.force_n[:, i])] for i, name in enumerate("xy")},
        masses=masses,
        source=source,
        log=np.column_stack([tr.t_s, tr.pos_meas_m, tr.force_n, tr.ref_m]),
        reference=np.column_stack([tr.t_s, tr.ref_m[:, 0], tr.ref_vel_m_s[:, 0]]),
        loop=(path, ran),
        laws=tuple(plant.friction),
        sample_s=params.controller.sample_s,
    )


def _no_plant_options(args: argparse.Namespace) -> None:
    """A log's plateau fit takes no plant option; its loop fit takes the servo's (the log's loop)."""
    servo = set(given_servo_options(args)) if args.fit == "loop" else set()
    wrong = [g for g in given_plant_options(args) if g not in servo]
    if wrong:
        raise UsageError(
            f"{wrong[0]} does not apply to a log (--from-csv): it is the simulated table's"
            + (" friction; the log's loop takes only the servo options" if args.fit == "loop" else "")
        )


def _plateau_logs(args: argparse.Namespace) -> Source:
    _no_plant_options(args)
    logs, where = plateau_logs(args)
    source = {"logs": [log.report for log in logs]}
    return Source(
        pieces={name: pieces_of(logs, name, w) for name, w in where.items()},
        masses={a: args.mass_kg[a] if args.mass_kg else None for a in where},
        source=source,
        locate=lambda points, name: locate(points, logs, where[name]),
        sample_s=logs[0].sample_s,
    )


def _loop_log(args: argparse.Namespace) -> Source:
    """One closed-loop log of both axes, simulated at its own sample."""
    _no_plant_options(args)
    if len(args.from_csv) > 1:
        raise UsageError(f"--fit loop reads one log; {len(args.from_csv)} were given")
    from xytable.paths.logged import Logged

    log = drive_log.read_logs(args.from_csv, spec_from(args), LOOP_ROLES)[0]
    for role in log.report["columns"]:
        if role.split("_")[0] in ("x", "ref", "v"):
            drive_log.check_speed(log, role)
    params = gains_from(args)
    if not math.isclose(log.sample_s, params.controller.sample_s, rel_tol=1e-6):
        params = at_sample(params, log.sample_s, log.path)
    t, x, ref = loop_log(log, params)
    identify.check_log(t, {"x_x": x[:, 0], "x_y": x[:, 1], "ref_x": ref[:, 0], "ref_y": ref[:, 1]}, log.path)
    masses = args.mass_kg or dict(zip("xy", params.axis_mass_kg, strict=True))
    path = Logged(x_m=ref, sample_s=params.controller.sample_s)
    return Source(
        pieces={name: [(t, x[:, i], np.zeros(len(t)))] for i, name in enumerate("xy")},
        masses=masses,
        source={"logs": [log.report], "sensors": params.controller.sensors},
        loop=(path, params),
        sample_s=params.controller.sample_s,
    )


def _fit_loop(args: argparse.Namespace, src: Source) -> dict[str, Any]:
    """Per axis, the loop fit's result as identified.json holds it, started from the plateaus where there are."""
    path, params = src.loop  # type: ignore[misc]
    masses = {a: m if m is not None else 0.0 for a, m in src.masses.items()}
    points = {}
    for name, pieces in src.pieces.items():
        points[name] = identify.find_plateaus(pieces)[0] if args.experiment == "stribeck" else []
        identify.correct_inertia(points[name], (masses[name], masses[name]))
    start = start_laws(args.law, points)
    x_log = np.column_stack([src.pieces["x"][0][1], src.pieces["y"][0][1]])
    fitted = fit_logged(path, x_log, params, args.law, start)
    n = len(src.pieces["x"][0][0])
    v_max = float(np.max(np.abs(path.sample(np.arange(n) * params.controller.sample_s)[1])))
    return {name: axis_document(fitted[name], points[name], masses[name], v_max) for name in src.pieces}


def _simscape(karnopp: dict[str, float], points: list[dict[str, Any]]) -> dict[str, Any]:
    """The identified law in the Simscape block's terms, fitted over the speeds the plateaus span."""
    speeds = [abs(p["v_m_s"]) for p in points if abs(p["v_m_s"]) > 0]
    span = (min(speeds), max(speeds)) if len(speeds) >= 2 and min(speeds) < max(speeds) else FIT_SPEEDS_M_S
    try:
        return simscape_terms(FrictionParams(**karnopp), span)
    except InputError as exc:  # a fit no Karnopp law holds (a level at zero, say): the block has none either
        return {"note": f"not in the block's terms: {exc}"}


def _document(results: dict[str, dict[str, Any]], src: Source, args: argparse.Namespace) -> dict[str, Any]:
    axes = {}
    for name, res in results.items():
        if args.fit == "loop":  # already in the document's form
            axes[name] = res
            continue
        karnopp = identify.karnopp_params(res)
        axes[name] = {
            "karnopp": karnopp,
            "simscape": _simscape(karnopp, res["points"]),
            "positive": res["positive"],
            "negative": res["negative"],
            "mass": res["mass"],
            "notes": res["notes"],
            "points": res["points"],
            "unsettled": res["unsettled"],
        }
    made = {
        **provenance(sample_s=src.sample_s),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }
    return {
        "schema_version": SCHEMA_VERSION,
        "law": args.law,
        "method": args.fit,
        "axes": axes,
        "provenance": {**src.source, **made},
    }

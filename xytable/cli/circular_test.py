"""``xytable circular-test``: ISO 230-4, simulated both ways or read from a measured CSV."""

from __future__ import annotations

import argparse
import datetime
import json
import math
from pathlib import Path

from xytable.analysis import ballbar_export, circular, conditions, csv_log
from xytable.analysis.table_file import read_table
from xytable.cli.common import (
    Formatter,
    UsageError,
    add_out_option,
    claim_out,
    compensator_names,
    finite_float,
    weights_for,
)
from xytable.cli.plant_options import add_plant_options, given_plant_options, model_params, nominal_from, plant_from
from xytable.cli.scenario_options import add_ensemble_options, add_weights_option
from xytable.core.budget import check_runs
from xytable.core.provenance import stamp, stamped
from xytable.core.validate import InputError
from xytable.paths import Circle
from xytable.report.output import staged_output
from xytable.sim.ensemble import check_repeats
from xytable.sim.laws import nominal_for
from xytable.sim.laws import weights_for as weights_for_law
from xytable.sim.scenario import Scenario, ScenarioError

DEFAULT_FEED_M_S = 2 * math.pi * Circle().radius_m * Circle().frequency_hz  # the default circle's, 0.314 m/s


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "circular-test", help="ISO 230-4 circular test: simulated cw+ccw, or a measured CSV", formatter_class=Formatter
    )
    p.add_argument("--compensator", default="none", help="a compensator, or a comma list to overlay (none,nn)")
    add_weights_option(p)
    p.add_argument("--radius", type=finite_float("radius"), help=f"nominal radius in m (default {Circle().radius_m})")
    p.add_argument(
        "--feed",
        type=finite_float("feed"),
        help=f"m/s: the simulated test's (default: the default circle's, {DEFAULT_FEED_M_S:.3f}), or a ballbar "
        "export's, which has no time (without it, no servo mismatch)",
    )
    p.add_argument(
        "--from-csv",
        type=Path,
        help="a measured path, header t_s,x_m,y_m (or t,x,y) in s and m; or a ballbar export, angle_deg,radius_mm or "
        "angle_deg,deviation_um (one pass, or two where the angle turns back)",
    )
    p.add_argument("--direction", choices=("ccw", "cw"), help="an export's direction (default: from its angle)")
    p.add_argument("--centre", help="X,Y of the centre in m, with --from-csv (default: least squares)")
    p.add_argument(
        "--plant",
        choices=("mujoco", "analytic", "compliant", "compliant-analytic"),
        default="mujoco",
        help="the rigid MJCF table, or the one with a compliant feed drive (--drive, --feedback, ...); or "
        "either's analytic twin (equal to it to the bit, and faster)",
    )
    add_plant_options(p)
    add_ensemble_options(p)
    g = p.add_argument_group("test conditions (printed on the sheet; ISO 230-4 asks for them)")
    g.add_argument("--machine", help="the machine's name or serial number")
    g.add_argument("--operator", help="who ran the test")
    g.add_argument(
        "--machine-temp",
        type=finite_float("--machine-temp", positive=False),
        metavar="C",
        help="the machine's temperature in °C; with --expansion, D is also given at 20 °C",
    )
    g.add_argument(
        "--air-temp", type=finite_float("--air-temp", positive=False), metavar="C", help="the air's temperature in °C"
    )
    g.add_argument(
        "--expansion",
        type=finite_float("--expansion", positive=False),
        metavar="UM_PER_M_C",
        help="the machine's scale expansion coefficient in µm/m/°C (steel 11.5)",
    )
    add_out_option(p, "out/circular-test")
    p.set_defaults(func=cmd_circular_test)


def _test_conditions(args: argparse.Namespace) -> dict:
    given = {
        "machine": args.machine,
        "operator": args.operator,
        "machine_temp_c": args.machine_temp,
        "air_temp_c": args.air_temp,
        "expansion_um_per_m_c": args.expansion,
    }
    try:
        return conditions.checked(given)
    except InputError as exc:
        names = {"machine_temp_c": "--machine-temp", "air_temp_c": "--air-temp", "expansion_um_per_m_c": "--expansion"}
        text = str(exc)
        for key, option in names.items():
            text = text.replace(key, option)
        raise UsageError(text if text.startswith("--") else f"--{text}") from None


def _record(report: dict, test: dict) -> None:
    """The test conditions into the report, and D at 20 °C where they allow it."""
    report["conditions"]["test"] = test
    d20 = conditions.at_reference(report["mean_radial_deviation_m"], report["conditions"]["nominal_radius_m"], test)
    report["mean_radial_deviation_20c_m"] = d20


MAX_CENTRE_M = 1e3  # a machine's working zone is metres; further, the fit of a 0.1 m circle is noise


def _centre(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        cx, cy = (float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"--centre must be X,Y in m, got {text!r}") from None
    if not (math.isfinite(cx) and math.isfinite(cy)):
        raise UsageError(f"--centre must be finite, got {text!r}")
    if max(abs(cx), abs(cy)) > MAX_CENTRE_M:
        raise UsageError(f"--centre {text}: a centre within {MAX_CENTRE_M:g} m of the log's origin, in m")
    return cx, cy


def _measured(args: argparse.Namespace) -> dict[str, dict]:
    if args.radius is None:
        raise UsageError("--from-csv needs --radius, the nominal radius in m")
    given = [o for o in ("weights",) if getattr(args, o) is not None] + [
        o.lstrip("-") for o in given_plant_options(args)
    ]
    if args.plant != "mujoco":
        given.insert(0, "plant")
    if given or args.compensator != "none":
        raise UsageError(f"--{(given or ['compensator'])[0]} does not apply to a measured path (--from-csv)")
    if args.repeats != 1:
        raise UsageError(
            f"--repeats {args.repeats}: a measured path is one run (--from-csv); repeat the test "
            "on the machine and read each pass"
        )
    table = read_table(args.from_csv, what="the path")
    centre = _centre(args.centre)
    if ballbar_export.is_export(table):  # radius against angle, about the bar's pivot
        passes = ballbar_export.read_export(
            args.from_csv, table, radius_m=args.radius, feed_m_s=args.feed, direction=args.direction
        )
        rep = circular.evaluate_paths(
            passes, nominal_radius_m=args.radius, centre=centre, reference_centre=(0, 0), timed=args.feed is not None
        )
    else:
        if args.feed is not None or args.direction is not None:
            raise UsageError(
                f"--{'feed' if args.feed is not None else 'direction'} applies to a ballbar export (angle and "
                f"radius); {args.from_csv} is a timed path ({table.shown_header()}), whose time and direction "
                "are in the data"
            )
        t, xy = csv_log.read_path_csv(args.from_csv, table)
        rep = circular.evaluate_paths(circular.split_directions(t, xy), nominal_radius_m=args.radius, centre=centre)
    rep["conditions"].update(
        {
            "source": str(args.from_csv),
            "compensator": None,
            "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        }
    )
    return {"measured": rep}


def _simulated(args: argparse.Namespace) -> dict[str, dict]:
    if args.centre is not None:
        raise UsageError("--centre applies to a measured path only (--from-csv)")
    if args.direction is not None:
        raise UsageError("--direction applies to a ballbar export (--from-csv); the simulated test runs both")
    names = compensator_names(args.compensator)
    weights = weights_for(args, names)
    check_runs(
        len(names) * check_repeats(args.repeats) * 2,
        what="the test (compensators x repeats x 2 directions)",
        max_runs=args.max_runs,
    )
    if model_params(args) != "plant":
        raise UsageError("--model-params does not apply to circular-test: its model compensator uses the plant's")
    plant = _plant(args)
    nominal = nominal_from(args, names, any_of=True)
    drive = {"drive": plant.drive, "feedback": plant.feedback, "motor_share": plant.motor_share}
    drive |= {"friction_motor": plant.friction_motor} if plant.friction_motor else {}
    radius, feed = args.radius or Circle().radius_m, args.feed or DEFAULT_FEED_M_S
    from xytable.sim.circular_test import simulate_repeats  # the engines: once the command line has been read

    frequency_hz = feed / (2.0 * math.pi * radius)
    if not 1e-300 < frequency_hz < math.inf:  # an underflow (denormal) or overflow of the two: no circle to run
        raise UsageError(
            f"--radius {radius:g}, --feed {feed:g}: the circle's frequency feed / (2 pi radius) is {frequency_hz:g} Hz"
        )
    try:  # each pass's Scenario is made, and checked, before any pass runs
        return {
            name: simulate_repeats(
                compensator=name,
                radius_m=radius,
                feed_m_s=feed,
                weights=weights_for_law(name, weights),
                params=plant.params,
                friction=plant.friction,
                variation=plant.variation,
                nominal_friction=nominal_for(name, nominal),
                repeats=check_repeats(args.repeats),
                seed=args.seed,
                run_all=_on_all_cores,
                plant=args.plant,
                **drive,
            )
            for name in names
        }
    except ScenarioError as exc:  # the circle's keys are made from --radius and --feed: blame those
        raise _blamed_on_circle(exc, args, radius, feed) from None


def _plant(args: argparse.Namespace) -> Scenario:
    """The plant and servo the options describe, on the table ``--plant`` names."""
    return plant_from(args, base=Scenario(plant=args.plant))


def _blamed_on_circle(exc: ScenarioError, args: argparse.Namespace, radius: float, feed: float) -> Exception:
    blame = {"path.radius_m": ["radius"], "path.frequency_hz": ["radius", "feed"], "run.duration_s": ["feed"]}
    if exc.key not in blame:
        return exc
    given = [o for o in blame[exc.key] if getattr(args, o) is not None] or blame[exc.key]
    shown = {"radius": radius, "feed": feed}
    return UsageError(", ".join(f"--{o} {shown[o]:g}" for o in given) + f": {exc.reason}")


def _on_all_cores(calls: list[dict]) -> list:
    """Every pass of every repeat through the batch runner."""
    from xytable.batch import run_batch

    return run_batch([Scenario.from_names(**c) for c in calls])


def cmd_circular_test(args: argparse.Namespace) -> int:
    test = _test_conditions(args)
    thermal = [
        o
        for o, k in (
            ("--machine-temp", "machine_temp_c"),
            ("--air-temp", "air_temp_c"),
            ("--expansion", "expansion_um_per_m_c"),
        )
        if k in test
    ]
    if thermal and args.from_csv is None:
        raise UsageError(
            f"{thermal[0]} applies to a measured path (--from-csv): the simulated table has no "
            "thermal growth to correct"
        )
    claim_out(args)
    reports = _measured(args) if args.from_csv is not None else _simulated(args)
    for rep in reports.values():
        _record(rep, test)
    main_report = circular.strip_private(next(iter(reports.values())))
    if len(reports) > 1:
        main_report["compared"] = {k: circular.strip_private(v) for k, v in reports.items()}
    out = Path(args.out)
    # a measured path was not sampled by xytable; the simulated passes are runs of several scenarios (no one digest)
    sample_s = None if args.from_csv is not None else _plant(args).params.controller.sample_s
    made = stamp(sample_s=sample_s)
    from xytable.report import circular_markdown  # matplotlib: only for a report that will be written
    from xytable.report.iso_report import write_html
    from xytable.report.polar_plot import fig_polar

    with staged_output(out, replace=args.force) as tmp_dir:
        (tmp_dir / "report.json").write_text(json.dumps(stamped(main_report, made), indent=2) + "\n")
        (tmp_dir / "report.md").write_text(circular_markdown.markdown(reports))
        fig_polar(reports, tmp_dir / "polar.png")
        write_html(reports, tmp_dir / "polar.png", tmp_dir / "report.html")
    print((out / "report.md").read_text())
    print(f"wrote {out}")
    return 0

"""``xytable identify --from-csv``'s logs: the options that say how a drive wrote them, and the pieces per axis."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from xytable.analysis import drive_log, identify, log_units
from xytable.cli.common import UsageError, finite_float
from xytable.core.files import SCENARIO_MAX_BYTES, parse_toml, read_text

AXES = (("", "x"), ("_x", "x"), ("_y", "y"))  # a role's suffix, and the axis it is
PLATEAU_ROLES = ("t", *(f"{r}{s}" for s, _ in AXES for r in ("x", "v", "force", "current")))
LOOP_ROLES = ("t", "x_x", "x_y", "ref_x", "ref_y")
KNOWN = set(PLATEAU_ROLES) | set(LOOP_ROLES) | set(drive_log.ROLES)
CONSTANTS = (
    ("counts-per-m", "counts per metre of a position in counts"),
    ("counts-per-rev", "counts per revolution (with --lead-m)"),
    ("lead-m", "the screw's travel per revolution, in m: for rev, rpm, a torque or %%"),
    ("rated-torque-n-m", "the motor's rated torque in N*m: for a torque in %% (with --lead-m)"),
)


def add_log_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("the log's own names, units and machine (--from-csv)")
    g.add_argument(
        "--columns",
        type=pairs("columns"),
        metavar="ROLE=NAME,...",
        help="the header's names of the roles t, x, v, force, current (each with _x/_y for two axes) "
        "and ref_x, ref_y: t=Time,x=PosAct,force=TorqueAct",
    )
    g.add_argument(
        "--units",
        type=pairs("units"),
        metavar="ROLE=UNIT,...",
        help="each role's unit (x=mm applies to x_x and x_y too): s or ms; m, mm, um, counts or rev; "
        "m/s, mm/s or rpm; N, A, N*m or %%.  Default: the file's units row, else SI",
    )
    for name, text in CONSTANTS:
        g.add_argument(f"--{name}", type=finite_float(name), help=text)
    g.add_argument(
        "--log-format",
        type=Path,
        metavar="FILE.toml",
        help="a TOML file whose [log] table holds columns, units and the constants (the options win)",
    )


def pairs(option: str) -> Any:
    def parse(text: str) -> dict[str, str]:
        out = {}
        for item in text.split(","):
            role, eq, value = item.partition("=")
            role = role.strip()
            if not eq or not role or not value.strip():
                raise argparse.ArgumentTypeError(f"--{option} takes ROLE=VALUE pairs, got {item!r}")
            if role not in KNOWN:
                raise argparse.ArgumentTypeError(
                    f"--{option}: unknown role {role!r} (roles: {', '.join(sorted(KNOWN))})"
                )
            out[role] = value.strip()
        return out

    return parse


def _format_file(path: Path) -> dict[str, Any]:
    text = read_text(path, what="--log-format", max_bytes=SCENARIO_MAX_BYTES)
    table = parse_toml(text, what=str(path)).get("log")
    if not isinstance(table, dict):
        raise UsageError(f"{path}: no [log] table")
    known = {"columns", "units", *(n.replace("-", "_") for n, _ in CONSTANTS), "kt"}
    unknown = [k for k in table if k not in known]
    if unknown:
        raise UsageError(f"{path}: [log] {unknown[0]} is not one of {', '.join(sorted(known))}")
    for key in ("columns", "units"):
        value = table.get(key, {})
        if not isinstance(value, dict) or not all(isinstance(v, str) for v in value.values()):
            raise UsageError(f"{path}: [log] {key} must be a table of strings")
        bad = [r for r in value if r not in KNOWN]
        if bad:
            raise UsageError(f"{path}: [log] {key}: unknown role {bad[0]!r}")
    return table


def spec_from(args: argparse.Namespace) -> drive_log.LogSpec:
    """The logs' description from the options, over a --log-format file's [log] table."""
    table = _format_file(args.log_format) if args.log_format is not None else {}
    const: dict[str, float | None] = {}
    for name, _ in CONSTANTS:
        key = name.replace("-", "_")
        value = getattr(args, key)
        const[key] = value if value is not None else table.get(key)
    kt = args.kt if args.kt is not None else table.get("kt")
    for key, value in [*const.items(), ("kt", kt)]:
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < 1e308
        ):
            # named as the user gave it: the option, else the file's key
            where = (
                f"--{key.replace('_', '-')}" if getattr(args, key) is not None else f"{args.log_format}: [log] {key}"
            )
            raise UsageError(f"{where} must be a positive finite number, got {value!r}")
    machine = log_units.Machine(**const, kt_n_per_a=kt)
    units = {**table.get("units", {}), **(args.units or {})}
    for role, unit in units.items():
        log_units.parse(unit, f"--units {role}={unit}")  # an unknown unit, before any file is read
    return drive_log.LogSpec(columns={**table.get("columns", {}), **(args.columns or {})}, units=units, machine=machine)


def plateau_logs(args: argparse.Namespace) -> tuple[list[drive_log.Log], dict[str, list[tuple[int, slice]]]]:
    """The logs, and per axis found the (log index, rows) of each gap-free piece; problems name the line."""
    logs = drive_log.read_logs(args.from_csv, spec_from(args), PLATEAU_ROLES)
    axes: dict[str, list[tuple[int, slice]]] = {}
    for k, log in enumerate(logs):
        found = []
        both = [r for r in ("x", "v") if r in log.data and f"{r}_x" in log.data]
        if both:
            raise UsageError(
                f"{log.path}: line {log.report['header_line']}: columns {both[0]} and {both[0]}_x are "
                "both X's: give one"
            )
        for suffix, name in AXES:
            pos, vel = f"x{suffix}", f"v{suffix}"
            if pos not in log.data and vel not in log.data:
                continue
            if pos not in log.data:  # a velocity-and-torque trace: the position is its integral
                v, t = log.data[vel], log.data["t"]
                log.data[pos] = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
                log.report["speed_from"] = vel
            elif vel in log.data:
                check_agree(log, pos, vel)
                log.report["speed_from"] = pos
            if f"force{suffix}" not in log.data:
                if f"current{suffix}" not in log.data:
                    raise UsageError(
                        f"{log.path}: line {log.report['header_line']}: {pos} has no force{suffix} "
                        f"or current{suffix} column"
                    )
                log.data[f"force{suffix}"] = log.data[f"current{suffix}"]
            drive_log.check_speed(log, vel if log.report.get("speed_from") == vel else pos)  # the column given
            identify.check_log(
                log.data["t"], {pos: log.data[pos], f"force{suffix}": log.data[f"force{suffix}"]}, log.path
            )
            found.append(name)
            axes.setdefault(name, []).extend((k, s) for s in log.pieces)
        if not found:
            raise UsageError(
                f"{log.path}: line {log.report['header_line']}: no position column x, x_x or x_y, or "
                "velocity v, v_x or v_y (name yours with --columns)"
            )
    counts = {name: len({k for k, _ in pieces}) for name, pieces in axes.items()}
    short = [name for name, c in counts.items() if c < len(logs)]
    if short:
        raise UsageError(
            f"axis {short[0]} is in {counts[short[0]]} of the {len(logs)} logs: give logs of the same axes"
        )
    return logs, axes


AGREE = (0.8, 1.25)  # a velocity column and the position's slope agree within this ratio, or a unit is wrong


def check_agree(log: drive_log.Log, pos: str, vel: str) -> None:
    """Refuse a velocity column that is not the position's slope (a unit off by 1000, a sign): the fit reads
    the position, and a column that disagrees says the log is not what the options describe."""
    t, x, v = log.data["t"], log.data[pos], log.data[vel]
    k = max(1, round(0.02 / log.sample_s))  # 20 ms windows: a code's noise averages out
    if len(t) <= 2 * k:
        return
    slope = (x[k:] - x[:-k]) / (t[k:] - t[:-k])
    c = np.concatenate([[0.0], np.cumsum(v)])
    mean_v = (c[k + 1 :] - c[1:-k]) / k
    moving = np.abs(mean_v) >= 0.2 * np.percentile(np.abs(mean_v), 95)
    if not np.any(moving & (mean_v != 0)):
        return
    ratio = float(np.median(slope[moving] / mean_v[moving]))
    if not AGREE[0] <= ratio <= AGREE[1]:
        raise UsageError(
            f"{log.path}: the position's slope is {ratio:.3g} times the velocity column "
            f"{log.report['columns'][vel]!r}: their units (--units x=..., v=...) or signs "
            "disagree"
        )


def pieces_of(
    logs: list[drive_log.Log], axis: str, where: list[tuple[int, slice]]
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The (t, x, force) of each piece of ``axis``, each log read by its own names (x, or x_x)."""
    out = []
    for k, s in where:
        d = logs[k].data
        suffix = f"_{axis}" if f"x_{axis}" in d else ""
        out.append((d["t"][s], d[f"x{suffix}"][s], d[f"force{suffix}"][s]))
    return out


def locate(points: list[dict[str, Any]], logs: list[drive_log.Log], where: list[tuple[int, slice]]) -> None:
    """Each point's file and first and last line, for the table of plateaus."""
    for p in points:
        k, s = where[p["piece"]]
        p["file"] = logs[k].path
        p["lines"] = [int(logs[k].lines[s.start + p["rows"][0]]), int(logs[k].lines[s.start + p["rows"][1]])]


def check_log_args(args: argparse.Namespace) -> None:
    """The log's options, refused for the experiment (which has no log to describe)."""
    if args.experiment is None:
        return
    if args.kt is not None:
        raise UsageError("--kt applies to a log's current columns (--from-csv)")
    for name in ("columns", "units", "log_format", *(n.replace("-", "_") for n, _ in CONSTANTS)):
        if getattr(args, name) is not None:
            raise UsageError(f"--{name.replace('_', '-')} describes a log: it applies to --from-csv")


PLATEAU_COLUMNS = (
    "axis",
    "file",
    "first_line",
    "last_line",
    "t0_s",
    "duration_s",
    "v_m_s",
    "force_n",
    "friction_n",
    "friction_se_n",
    "a_m_s2",
    "a_se_m_s2",
    "steady",
)


def write_plateaus(path: Path, results: dict[str, dict[str, Any]]) -> None:
    """One table of every axis' plateaus, in the order found."""
    import csv

    with open(path, "w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(PLATEAU_COLUMNS)
        for name, res in results.items():
            for p in res["points"]:
                lines = p.get("lines", [p["rows"][0] + 1, p["rows"][1] + 1])
                out.writerow(
                    [name, p.get("file", ""), *lines, *(f"{p[k]:.9g}" for k in PLATEAU_COLUMNS[4:12]), int(p["steady"])]
                )


UNITS = (("_n_s_per_m", "N s/m"), ("_n_per_m", "N/m"), ("_m_s", "m/s"), ("_n", "N"), ("_m", "m"), ("_s", "s"))
PINNED_PCT = 10.0  # a value whose 95% half-interval is wider than this share of it is not pinned down


def _interval(axis: dict[str, Any], key: str) -> float | None:
    """The 95% half-interval of the law's ``key`` (static_pos_n): the loop fit's, or its direction's plateau fit's."""
    if "fit" in axis and key in axis["fit"].get("ci95", {}):
        return float(axis["fit"]["ci95"][key])
    for word, side in (("_pos", "positive"), ("_neg", "negative")):
        if word in key and side in axis:
            return axis[side].get("ci95", {}).get(key.replace(word, "", 1))
    return None


def law_lines(name: str, axis: dict[str, Any], law: str) -> list[str]:
    """One line per value of the fitted law: value, 95% interval and unit, and whether the log pinned it down."""
    lines, loose = [f"{name.upper()} ({law}; value ± 95% interval):"], []
    for key, value in axis[law].items():
        unit = next((u for suffix, u in UNITS if key.endswith(suffix)), "")
        ci = _interval(axis, key)
        shown = f"{value:.4g} ± {ci:.2g}" if ci is not None else f"{value:.4g} (no interval)"
        note = ""
        if ci is not None and ci > PINNED_PCT / 100 * abs(value):
            loose.append(key)
            note = f"   not pinned down: ±{100 * ci / abs(value):.0f}%" if value else "   not pinned down"
        lines.append(f"   {key:24s} {shown} {unit}{note}")
    if loose:
        lines += [
            f"   {len(loose)} value(s) not pinned down by this log: a 95% interval over {PINNED_PCT:g}% of the value;",
            "   plateaus past about 3 x_cr (where the slip law's exponential has died out) would pin them",
        ]
    return lines


def summary(doc: dict[str, Any]) -> list[str]:
    """What the terminal shows: per axis the law with its intervals and units, and what it was fitted to."""
    lines = []
    sensors = doc["provenance"].get("sensors")
    if sensors is not None:
        lines.append(f"sensors: {sensors}")
    for name, axis in doc["axes"].items():
        lines += law_lines(name, axis, doc["law"])
        if "mass" in axis:
            pts = axis["points"]
            steady = [abs(p["v_m_s"]) for p in pts if p["steady"]]
            m = axis["mass"]
            lo, hi = m["range_kg"]
            bound = f", between {lo:.3g} and {hi:.3g} kg" if lo != hi else ""
            lines.append(
                f"   {len(pts)} plateaus ({len(steady)} steady, {min(steady) * 1e3:.3g} to "
                f"{max(steady) * 1e3:.3g} mm/s); mass {m['mass_kg']:.3g} kg ({m['from']}{bound})"
            )
            if axis["unsettled"]:
                lines.append(f"   {len(axis['unsettled'])} runs never settled to a constant velocity")
        for note in axis.get("notes", []):
            lines.append(f"   note: {note}")
    for log in doc["provenance"].get("logs", []):
        notes = [
            f"{len(log['duplicated_rows'])} duplicated rows dropped (line {log['duplicated_rows'][0]}...)"
            if log.get("duplicated_rows")
            else "",
            f"{len(log['gaps'])} gaps (line {log['gaps'][0]['line']}...)" if log["gaps"] else "",
            f"jitter {log['jitter_pct']:.2g}% of the sample" if log["jitter_pct"] > 1 else "",
        ]
        notes = [n for n in notes if n]
        lines.append(
            f"{log['log']}: {log['rows']} rows at {log['sample_s'] * 1e6:.4g} us"
            + (f"; {'; '.join(notes)}" if notes else "")
        )
    return lines

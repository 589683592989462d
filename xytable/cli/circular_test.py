"""``xytable circular-test``: ISO 230-4, simulated both ways or read from a measured CSV."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from xytable.analysis import circular
from xytable.cli.common import (
    Formatter,
    UsageError,
    add_out_option,
    add_weights_option,
    claim_out,
    compensator_names,
    finite_float,
    weights_for,
)  # fmt: skip
from xytable.paths import Circle
from xytable.report.output import staged_output
from xytable.report.polar_plot import fig_polar
from xytable.sim.circular_test import simulate

DEFAULT_FEED_M_S = 2 * math.pi * Circle().radius_m * Circle().frequency_hz  # the default circle's, 0.314 m/s


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "circular-test", help="ISO 230-4 circular test: simulated cw+ccw, or a measured CSV", formatter_class=Formatter
    )
    p.add_argument("--compensator", default="none", help="a compensator, or a comma list to overlay (none,nn)")
    add_weights_option(p)
    p.add_argument("--radius", type=finite_float("radius"), help=f"nominal radius in m (default {Circle().radius_m})")
    p.add_argument(
        "--feed", type=finite_float("feed"), help=f"m/s (default: the default circle's, {DEFAULT_FEED_M_S:.3f})"
    )
    p.add_argument("--from-csv", type=Path, help="measured path: header t,x,y in s and m")
    p.add_argument("--centre", help="X,Y of the centre in m, with --from-csv (default: least squares)")
    add_out_option(p, "out/circular-test")
    p.set_defaults(func=cmd_circular_test)


def _centre(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        cx, cy = (float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"--centre must be X,Y in m, got {text!r}") from None
    if not (math.isfinite(cx) and math.isfinite(cy)):
        raise UsageError(f"--centre must be finite, got {text!r}")
    return cx, cy


def _measured(args: argparse.Namespace) -> dict[str, dict]:
    if args.radius is None:
        raise UsageError("--from-csv needs --radius, the nominal radius in m")
    given = [o for o in ("feed", "weights") if getattr(args, o) is not None]
    if given or args.compensator != "none":
        raise UsageError(f"--{(given or ['compensator'])[0]} does not apply to a measured path (--from-csv)")
    t, xy = circular.read_path_csv(args.from_csv)
    centre = _centre(args.centre)
    rep = circular.evaluate_paths(circular.split_directions(t, xy), nominal_radius_m=args.radius, centre=centre)
    rep["conditions"].update({"source": str(args.from_csv), "compensator": None})
    return {"measured": rep}


def _simulated(args: argparse.Namespace) -> dict[str, dict]:
    if args.centre is not None:
        raise UsageError("--centre applies to a measured path only (--from-csv)")
    names = compensator_names(args.compensator)
    weights = weights_for(args, names)
    radius, feed = args.radius or Circle().radius_m, args.feed or DEFAULT_FEED_M_S
    return {
        name: simulate(compensator=name, radius_m=radius, feed_m_s=feed, weights=weights if name == "nn" else None)
        for name in names
    }


def cmd_circular_test(args: argparse.Namespace) -> int:
    claim_out(args)
    reports = _measured(args) if args.from_csv is not None else _simulated(args)
    main_report = circular.strip_private(next(iter(reports.values())))
    if len(reports) > 1:
        main_report["compared"] = {k: circular.strip_private(v) for k, v in reports.items()}
    out = Path(args.out)
    with staged_output(out, replace=args.force) as tmp_dir:
        (tmp_dir / "report.json").write_text(json.dumps(main_report, indent=2) + "\n")
        (tmp_dir / "report.md").write_text(circular.markdown(reports))
        fig_polar(reports, tmp_dir / "polar.png")
    print((out / "report.md").read_text())
    print(f"wrote {out}")
    return 0

"""``xytable sweep SPEC.toml``: a scenario file with a ``[sweep]`` table, run over a grid or at random.

    [sweep]                      # a grid: every combination of these lists
    "path.feed_m_s" = [0.05, 0.1, 0.2, 0.3]
    "compensator.name" = ["none", "nn"]
    [sweep.random]               # and/or seeded random samples:
    n = 16                       #   [lo, hi] is a uniform range, else a choice
    seed = 0
    "plant.scale" = [0.8, 1.2]

``--sweep key=v1,v2`` adds an axis or replaces one; a plain scenario file
works too, with the axes given only by ``--sweep``.  Writes results.parquet,
results.csv, a figure per metric, and sweep.json; each run is cached under
``DIR/cache`` so a sweep that is stopped (even by SIGKILL) and started again
runs only what is missing.
"""

from __future__ import annotations

import argparse
import difflib
import functools
import itertools
import json
import math
import random
import shutil
import sys
from pathlib import Path
from typing import Any

from xytable.cli.common import Formatter, UsageError, add_out_option, claim_out, positive_int
from xytable.cli.scenario_options import add_ensemble_options, read_file
from xytable.core.budget import check_runs, check_workers
from xytable.core.files import parse_toml
from xytable.core.provenance import stamp, stamped
from xytable.core.validate import InputError
from xytable.report.output import MARKER, remove_stale_staging, staged_output
from xytable.sim.ensemble import check_repeats, check_seed
from xytable.sim.scenario import Scenario, ScenarioError
from xytable.sim.scenario_file import line_of, overlay
from xytable.sim.scenario_key import convert
from xytable.sim.scenario_keys import KEYS
from xytable.sim.stream import MAX_STREAM_SAMPLES
from xytable.sweep.runner import BACKENDS, Point, content_key, ray_start, run_points


@functools.cache
def _base() -> Scenario:
    """What a point's keys change: a run command's defaults."""
    return Scenario(max_samples=MAX_STREAM_SAMPLES)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a scenario over a grid or random samples of its keys: one table",
        formatter_class=Formatter,
        description=__doc__,
    )
    p.add_argument("spec", type=Path, metavar="SPEC.toml", help="a scenario file, with or without a [sweep] table")
    p.add_argument(
        "--sweep",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="an axis of the grid, a dotted scenario key: path.radius_m=0.05,0.1 (repeatable)",
    )
    p.add_argument("--backend", default="local", choices=BACKENDS, help="local cores, or Ray tasks")
    p.add_argument("--address", help="a Ray cluster's address (default: start Ray on this machine)")
    p.add_argument("--workers", type=positive_int("workers"), help="parallel runs (default: one per core)")
    add_ensemble_options(p, file=True)  # the table holds each point's means and 95% intervals
    add_out_option(p, "out/sweep", help="output directory, and its cache/: a sweep's own directory is resumed")
    p.set_defaults(func=cmd_sweep)


def _value(dotted: str, text: str) -> Any:
    kind = KEYS[dotted].kind
    try:
        if kind == "float":
            return float(text)
        if kind == "int":
            return int(text)
        if kind == "bool":
            return {"true": True, "false": False}[text.lower()]
    except (ValueError, KeyError):
        raise UsageError(f"--sweep {dotted}: {text!r} is not a {kind}") from None
    return text


def _flat(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A [sweep] table's axes by dotted key (``"path.radius_m" = [...]``, or nested tables)."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        dotted = f"{prefix}{k}"
        if isinstance(v, dict) and dotted not in KEYS:
            out |= _flat(v, f"{dotted}.")
        else:
            out[dotted] = v
    return out


def axes_of(spec: dict[str, Any], given: list[str], file: Path, text: str) -> tuple[dict[str, list], dict[str, Any]]:
    """The grid's axes (file, then --sweep) and the random part ({} if none), names and types checked."""
    grid: dict[str, list] = {}
    rand: dict[str, Any] = {}
    for dotted, values in spec.items():
        if dotted.startswith("random."):
            rand[dotted[len("random.") :]] = values
            continue
        grid[dotted] = _check_axis(dotted, values, file, text)
    for item in given:
        dotted, sep, rest = item.partition("=")
        if not sep or not rest.strip() or not dotted.strip():
            raise UsageError(f"--sweep {item!r}: write KEY=V1,V2,...")
        _known(dotted, "--sweep")
        items = [v.strip() for v in rest.split(",")]
        if "" in items:  # a doubled or trailing comma: a value left out, not a value to drop unsaid
            raise UsageError(f"--sweep {item!r}: item {items.index('') + 1} is empty")
        grid[dotted] = _check_axis(dotted, [_value(dotted, v) for v in items], file, "")
    if rand and not set(rand) - {"n", "seed"}:  # a count of samples of nothing: the grid alone would run
        raise UsageError(f"{file}: [sweep.random] gives no key to draw ({', '.join(rand)} only)")
    n, seed = rand.pop("n", 0), rand.pop("seed", 0)
    if rand and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise UsageError(f"{file}: sweep.random.n must be a positive number of samples, got {n!r}")
    try:
        check_seed(seed)
    except InputError as exc:
        raise UsageError(f"{file}:{line_of(text, 'sweep.random.seed') or '?'}: sweep.random.seed: {exc}") from None
    for dotted, values in rand.items():
        _check_axis(dotted, values, file, text, where=f"sweep.random.{dotted}")
    return grid, ({"n": n, "seed": seed, "keys": rand} if rand else {})


def _known(dotted: str, where: str) -> None:
    if dotted.startswith("outputs."):  # where and how a run is written: the same for every point
        raise UsageError(f"{where}: {dotted} says where the outputs go, not what a run is: it cannot be an axis")
    if dotted not in KEYS:
        close = difflib.get_close_matches(dotted, list(KEYS), n=1, cutoff=0.6)
        raise UsageError(f"{where}: {dotted}: unknown key" + (f"; did you mean {close[0]}?" if close else ""))


def _check_axis(dotted: str, values: Any, file: Path, text: str, where: str | None = None) -> list:
    """A list of values, each of the key's type; an unknown key is refused with the closest one."""
    where = where or f"sweep.{dotted}"
    line = line_of(text, where) if text else None
    at = f"{file}:{line or '?'}"
    _known(dotted, at)
    if not isinstance(values, list) or not values:
        raise UsageError(f"{at}: {where} must be a non-empty list of values")
    for v in values:
        try:
            convert(KEYS[dotted], v)
        except InputError as exc:
            raise UsageError(f"{at}: {where} {exc}") from None
        _check_name(dotted, v, f"{at}: {where}")
    return values


def _check_name(dotted: str, value: Any, where: str) -> None:
    """A law's or a path's name that no catalogue (nor a module) holds is bad input whatever the other axes
    are: refused before any point runs (an unknown sensor is refused by its choices in the same way)."""
    if KEYS[dotted].kind != "str" or KEYS[dotted].choices:
        return
    try:
        _base().replace(**{dotted: value})
    except ScenarioError as exc:
        if exc.key == dotted and exc.reason.startswith("unknown "):
            raise UsageError(f"{where}: {exc.reason}") from None
    except InputError:
        pass  # a value that depends on the other axes, or the file's: the point says so


def check_size(grid: dict[str, list], rand: dict[str, Any], values: dict[str, Any], max_runs: int) -> None:
    """Refuse, before a point is made, a sweep of more runs than ``max_runs``: its points times their repeats
    (a grid's repeats axis summed over; a random one at its largest), and repeats out of range."""
    on_grid, at_random = grid.get("run.repeats", []), rand.get("keys", {}).get("run.repeats", [])
    for where, v in [*(("sweep", v) for v in on_grid), *(("sweep.random", v) for v in at_random)]:
        try:
            check_repeats(v)
        except InputError as exc:
            raise UsageError(f"{where}.run.repeats: {exc}") from None
    sizes = [len(v) for k, v in grid.items() if k != "run.repeats"] + ([rand["n"]] if rand else [])
    repeats = (sum(on_grid) if on_grid else values.get("run.repeats", 1)) * max(at_random or [1])
    what = f"the sweep ({' x '.join(map(str, sizes)) or 1} points x {repeats} repeats in all)"
    check_runs(math.prod(sizes) * repeats, what=what, max_runs=max_runs)


def combinations(grid: dict[str, list], rand: dict[str, Any]) -> list[dict[str, Any]]:
    points = [dict(zip(grid, combo, strict=True)) for combo in itertools.product(*grid.values())] or [{}]
    if not rand:
        return points
    rng = random.Random(rand["seed"])
    draws = []
    for _ in range(rand["n"]):
        draw = {}
        for dotted, choices in rand["keys"].items():
            numeric = len(choices) == 2 and all(isinstance(c, int | float) and not isinstance(c, bool) for c in choices)
            draw[dotted] = rng.uniform(*choices) if numeric else rng.choice(choices)
        draws.append(draw)
    return [{**p, **d} for p in points for d in draws]


def point_of(i: int, values: dict[str, Any], base: dict[str, Any]) -> Point:
    """The run of one point: the file's values with the point's on top, checked as a Scenario."""
    try:
        s = _base().replace(**overlay(base, values))
        return Point(i, values, s.digest(), s, scenario=s.to_dict())
    except InputError as exc:  # a point that cannot run is a row with its reason
        return Point(i, values, content_key({"values": values, "base": base, "error": str(exc)}), None, str(exc))


def _stamp(spec: Path, values: dict[str, Any]) -> dict[str, Any]:
    """What the sweep's outputs say wrote them: the spec's own scenario, the points' base, where it builds alone
    (one that only its axes complete has no digest; each point's is in its cache entry)."""
    try:
        s = _base().replace(**values)
    except InputError:
        return stamp(scenario_file=spec)
    return stamp(scenario_digest=s.digest(), scenario_file=spec, sample_s=s.params.controller.sample_s)


def _write(
    args: argparse.Namespace, points: list, keys: list[str], rows: list, counts: dict, out: Path, values: dict[str, Any]
) -> list[str]:
    from xytable.report.sweep_figures import figures
    from xytable.sweep import table

    made = _stamp(args.spec, values)
    frame = table.frame([p.values for p in points], keys, rows)
    names = table.write(frame, out, made)
    names += figures(frame, keys, out)
    summary = stamped({"spec": str(args.spec), "backend": args.backend, "keys": keys, **counts}, made)
    (out / "sweep.json").write_text(json.dumps(summary, indent=2) + "\n")
    return names


def cmd_sweep(args: argparse.Namespace) -> int:
    if args.address is not None and args.backend != "ray":
        raise UsageError(f"--address {args.address} is a Ray cluster's: give --backend ray with it")
    values, text = read_file(args.spec, extra=("sweep",))
    table = parse_toml(text, what=str(args.spec)).get("sweep", {})
    if not isinstance(table, dict):
        raise UsageError(f"{args.spec}:{line_of(text, 'sweep')}: sweep must be a table")
    grid, rand = axes_of(_flat(table), args.sweep, args.spec, text)
    values |= {f"run.{k}": getattr(args, k) for k in ("repeats", "seed") if getattr(args, k) is not None}
    for key, check in (("run.repeats", check_repeats), ("run.seed", check_seed)):  # the ensemble, before any run
        if key in values:
            try:
                check(values[key])
            except InputError as exc:
                line = line_of(text, key)
                raise UsageError(f"{args.spec}:{line}: {key}: {exc}" if line else f"{key}: {exc}") from None
    if not grid and not rand:
        raise UsageError(f"{args.spec}: nothing to sweep: add a [sweep] table or --sweep KEY=V1,V2")
    check_size(grid, rand, values, args.max_runs)
    combos = combinations(grid, rand)
    points = [point_of(i, c, values) for i, c in enumerate(combos)]
    if all(p.error for p in points):  # nothing would run: bad input, said before anything is written
        raise UsageError(
            f"{args.spec}: every one of the {len(points)} points is refused; the first, "
            f"{points[0].values}: {points[0].error}"
        )
    keys = [*grid, *rand.get("keys", {})]
    if args.workers is not None and args.backend == "local":  # a Ray cluster's cores are its own
        check_workers(args.workers)
    if args.backend == "ray":  # connect before anything is written: a wrong --address leaves nothing behind
        ray_start(args.workers, args.address)
    # the cache lives in DIR/cache from the first run, so that a sweep killed even by SIGKILL resumes; a sweep's
    # own directory is resumed, another's refused unless --force, which starts afresh and replaces it at the end
    resume = (args.out / "cache").is_dir() and not args.force
    if resume:  # the run taken over may have been killed while it staged its tables
        remove_stale_staging(args.out)
    else:
        claim_out(args)
    fresh = args.force and args.out.exists()
    if not fresh:  # a sweep's own directory from its first run on, so that a killed one is resumed and replaced
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / MARKER).write_text("a sweep's cache, written by xytable\n")
    with staged_output(args.out, replace=True) as tmp:  # the tables and figures are all new
        cache = tmp / "cache" if fresh else args.out / "cache"
        rows, counts = run_points(
            points, cache_dir=cache, backend=args.backend, workers=args.workers, address=args.address
        )
        names = _write(args, points, keys, rows, counts, tmp, values)
        if not fresh:
            shutil.move(cache, tmp / "cache")
    print(
        f"{counts['points']} runs: {counts['cached']} from the cache, {counts['ran']} run now, "
        f"{counts['failed_total']} failed"
    )
    print(f"wrote {', '.join(str(args.out / n) for n in [*names, 'sweep.json'])}")
    if counts["failed_total"] == counts["points"]:  # the table says why each failed; the status says none ran
        print(
            f"xytable: every one of the {counts['points']} runs failed (the table's status column says why)",
            file=sys.stderr,
        )
        return 1
    return 0

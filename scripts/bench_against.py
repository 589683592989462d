"""The step's cost at a git revision against the working tree's, interleaved in one run.

    .venv/bin/python scripts/bench_against.py REV [--rounds 7] [--duration 5]

Each round runs one fresh process per tree, in alternating order, and each
process times the same calls as ``xytable bench`` (bare ``mj_step``, the
compiled and the Python engine on MuJoCo, the compiled twin) and reports
them against its own bare ``mj_step``.  So both trees share the machine's
noise, and a regression shows in the commit that makes it.  Each tree has
its own compile cache (warmed before the first round).  It prints the median
ratio per method for each tree, and the working tree's change.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# Public API only (the same in every revision since the engines were named): one process, one measurement.
# The twin runs 10x longer than the others, to time a comparable wall time (it is ten times as fast).
PROBE = r"""
import json, sys, time
import mujoco
from xytable.engine.plants import AnalyticPlant, MujocoPlant
from xytable.physics.params import Params
from xytable.sim.run import run
duration = float(sys.argv[1])
params = Params()
def timed(fn, steps):
    fn()
    best = []
    for _ in range(3):
        t0 = time.perf_counter(); fn(); best.append(time.perf_counter() - t0)
    return sorted(best)[1] / steps * 1e6
fast, python = MujocoPlant(params, engine="fast"), MujocoPlant(params, engine="python")
twin = AnalyticPlant(params, engine="fast")
m, d = fast.model, fast.data
steps = round(duration / m.opt.timestep)
def bare():
    mujoco.mj_resetData(m, d); mujoco.mj_step(m, d, steps)
out = {"bare_mj_step": timed(bare, steps)}
cases = (("mujoco_fast_nn", fast, "nn", duration), ("mujoco_fast_none", fast, "none", duration),
         ("analytic_fast_nn", twin, "nn", 10 * duration), ("mujoco_python_nn", python, "nn", duration / 5))
for name, plant, comp, sim in cases:
    call = lambda p=plant, c=comp, s=sim: run("circle", compensator=c, plant=p, duration_s=s, metrics=False)
    out[name] = timed(call, round(sim / m.opt.timestep))
print(json.dumps(out))
"""


def export(rev: str, into: Path) -> Path:
    """The tree of ``rev`` (git archive), without touching the work tree or the repository's worktrees."""
    archive = into / "rev.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(archive), rev], check=True)
    tree = into / "rev"
    tree.mkdir()
    with tarfile.open(archive) as tar:
        tar.extractall(tree, filter="data")
    return tree


def probe(tree: Path, cache: Path, duration_s: float) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(tree), "XYTABLE_CACHE_DIR": str(cache), "MUJOCO_GL": "osmesa"}
    done = subprocess.run(
        [sys.executable, "-c", PROBE, str(duration_s)], cwd=tree, env=env, capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        sys.exit(f"bench_against: the probe failed in {tree}:\n{done.stderr[-2000:]}")
    us = json.loads(done.stdout.strip().splitlines()[-1])
    return {k: v / us["bare_mj_step"] for k, v in us.items() if k != "bare_mj_step"} | {"bare_us": us["bare_mj_step"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev", help="the git revision to compare the working tree with (e.g. HEAD, fa45c15)")
    ap.add_argument("--rounds", type=int, default=7, help="interleaved rounds; the median is reported")
    ap.add_argument("--duration", type=float, default=5.0, help="simulated s per timed run")
    args = ap.parse_args()
    if args.rounds < 1 or not 0.1 <= args.duration <= 600:
        sys.exit(2)
    with tempfile.TemporaryDirectory(prefix="xytable-against-") as tmp:
        trees = {args.rev: export(args.rev, Path(tmp)), "working tree": ROOT}
        caches = {name: Path(tmp) / f"cache-{i}" for i, name in enumerate(trees)}
        for name, tree in trees.items():  # warm: compile each tree's engine once, untimed
            probe(tree, caches[name], 0.1)
        ratios: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
        for r in range(args.rounds):
            for name in list(trees) if r % 2 == 0 else list(trees)[::-1]:
                ratios[name].append(probe(trees[name], caches[name], args.duration))
                print(f"round {r + 1}/{args.rounds}: {name} done", file=sys.stderr)
    methods = list(ratios[args.rev][0])
    print(f"median of {args.rounds} interleaved rounds, x bare mj_step of the same process")
    print(f"{'method':<20} {args.rev:>14} {'working tree':>14} {'change':>9}")
    for m in methods:
        a, b = (statistics.median(x[m] for x in ratios[name]) for name in trees)
        print(f"{m:<20} {a:14.3f} {b:14.3f} {100 * (b / a - 1):+8.1f}%")


if __name__ == "__main__":
    main()

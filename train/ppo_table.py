"""The PPO table of docs/gymnasium.md: G on the default circle after each training budget, with the seed
spread at the longest.  Each row is ``ppo_policy.py`` with those options; the results go to
docs/ppo_table.json (one object per run) and the table is printed as Markdown.

    python train/ppo_table.py                  # about 30 min on 2 cores
    python train/ppo_table.py --seeds 0,1,2,3  # more seeds at the longest budget
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import ppo_policy  # beside this script, not a package

OUT = Path(__file__).resolve().parent.parent / "docs" / "ppo_table.json"
LONGEST = ["--total-steps", "10000000"]
ROWS = [  # the longest budget gets every seed; the others one, and the table says so
    LONGEST,
    ["--total-steps", "4000000"],
    ["--total-steps", "2000000", "--norm-obs", "false"],
    ["--total-steps", "2000000", "--norm-obs", "false", "--reward", "contour"],
]


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", default="0,1,2", help="seeds at the longest budget (default: 0,1,2)")
    args = p.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    runs = []
    for row in ROWS:
        for seed in seeds if row is LONGEST else seeds[:1]:
            start = time.perf_counter()
            out = ppo_policy.main([*row, "--seed", str(seed), "--verbose", "0"])
            runs.append({"options": " ".join(row), **out, "wall_s": round(time.perf_counter() - start, 1)})
            OUT.write_text(json.dumps(runs, indent=2) + "\n")  # each run kept as it ends
    print(table(runs))


def table(runs: list[dict]) -> str:
    lines = ["| `python train/ppo_policy.py ...` | seeds | G [µm] |", "|---|---|---|"]
    for options in dict.fromkeys(r["options"] for r in runs):
        g = [r["g_ppo_m"] * 1e6 for r in runs if r["options"] == options]
        seeds = ", ".join(str(r["seed"]) for r in runs if r["options"] == options)
        shown = f"{g[0]:.1f}" if len(g) == 1 else f"{statistics.mean(g):.1f} (range {min(g):.1f}-{max(g):.1f})"
        lines.append(f"| `{options}` | {seeds} | {shown} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()

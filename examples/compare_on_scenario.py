"""Write a scenario file, then compare two compensators on it over seeded repeats: G's mean and interval.

python examples/compare_on_scenario.py --out out/example-compare [--quick]
"""

import argparse
from pathlib import Path

import xytable
from xytable.batch import run_ensemble

SCENARIO = """\
[path]
name = "circle"
radius_m = 0.05
frequency_hz = 1.0

[plant]
friction = "lugre"    # a plant the network was not trained on
model = "analytic"    # the twin: the MJCF table's dynamics, compiled
"""


def main(argv: list[str] | None = None) -> dict[str, dict[str, float]]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("out/example-compare"), help="a new or empty directory")
    p.add_argument("--quick", action="store_true", help="2 repeats instead of 8, for a test")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    file = args.out / "scenario.toml"
    file.write_text(SCENARIO)
    base = xytable.Scenario.from_toml(file.read_text(), file=str(file))
    repeats = 2 if args.quick else 8
    table = {}
    for name in ("none", "nn"):
        ens = run_ensemble(base.replace(**{"compensator.name": name}), repeats, seed=0)
        g = ens.summary()["circular_deviation_m"]
        table[name] = g
        print(
            f"{name:>4}: G {g['mean'] * 1e6:6.1f} µm, 95% interval {g['lo'] * 1e6:.1f} to {g['hi'] * 1e6:.1f} µm "
            f"({g['n']} repeats)"
        )
    return table


if __name__ == "__main__":
    main()

"""Record a log of a machine whose friction is not Table 1's (a Stribeck staircase), identify its friction
from the log's plateaus, and compensate with the result: feedforward told the identified law, against
feedforward told Table 1.

    python examples/identify_and_compensate.py --out out/example-identify [--quick]
"""

import argparse
from pathlib import Path

import xytable
from xytable.analysis.identify import load_identified
from xytable.cli import main as xytable_cli

MACHINE = {"static_pos_n": 3.2, "static_neg_n": 4.1, "drop_neg_n": 2.6, "stribeck_neg_m_s": 0.12}  # unknown to it


def main(argv: list[str] | None = None) -> dict[str, float]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("out/example-identify"), help="a new directory")
    p.add_argument("--quick", action="store_true", help="the twin plant, for a test")
    args = p.parse_args(argv)
    machine = [f"--friction-param={k}={v}" for k, v in MACHINE.items()]
    # 1. the log: the machine runs the Stribeck experiment (an encoder); 2. its plateaus give the law
    status = xytable_cli(["identify", "--experiment", "stribeck", *machine, "--out", str(args.out / "machine")])
    status = status or xytable_cli(
        [
            "identify",
            "--from-csv",
            str(args.out / "machine" / "log.csv"),
            "--mass-kg",
            "16.9,14.9",
            "--out",
            str(args.out / "id"),
        ]
    )
    if status:
        raise SystemExit(status)
    identified = args.out / "id" / "identified.json"
    laws = tuple(xytable.FrictionParams(**load_identified(str(identified), axis)) for axis in "xy")
    # 3. compensate on the machine: its friction is the plant's; the compensator believes what it is told
    plant = xytable.FRICTION_LAWS.get("karnopp").with_params(**MACHINE)
    params = xytable.Params().with_changes(controller={"sensors": "encoder"})
    common = {"friction": plant, "params": params, "plant": "analytic" if args.quick else "mujoco"}
    g = {
        "none": xytable.run("circle", compensator="none", **common),
        "feedforward, Table 1": xytable.run("circle", compensator="feedforward", **common),
        "feedforward, identified": xytable.run("circle", compensator="feedforward", nominal_friction=laws, **common),
    }
    for name, r in g.items():
        print(f"{name:>24}: G {r.metrics['circular_deviation_m'] * 1e6:7.1f} µm")
    return {name: r.metrics["circular_deviation_m"] for name, r in g.items()}


if __name__ == "__main__":
    main()

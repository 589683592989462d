"""Run a circle, load its trace.parquet with pandas, and plot the radial error about the circle's centre.

python examples/plot_trace.py --out out/example-trace [--quick]
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import xytable


def main(argv: list[str] | None = None) -> Path:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("out/example-trace"), help="a new directory")
    p.add_argument("--quick", action="store_true", help="the twin plant, for a test")
    args = p.parse_args(argv)
    plant = "analytic" if args.quick else "mujoco"
    result = xytable.run("circle", compensator="nn", plant=plant)
    xytable.save_run(result, args.out, figures=False, formats=("parquet",))

    frame = pd.read_parquet(args.out / "trace.parquet")  # one column per axis and field, units in the names
    steady = frame[frame["t_s"] >= result.run_in.s]  # after the loop's run-in, as the metrics are
    radius_m = np.hypot(steady["x_pos_m"], steady["y_pos_m"])
    radius_um = (radius_m - radius_m.mean()) * 1e6  # the loop's lag shrinks the circle by 11 mm: about its mean
    fig, ax = plt.subplots(figsize=(6, 3), layout="constrained")
    ax.plot(steady["t_s"], radius_um, lw=0.8)
    ax.set(xlabel="t [s]", ylabel="radius - its mean [µm]", title="the network on the paper's circle")
    fig.savefig(args.out / "radial_error.png", dpi=120)
    plt.close(fig)
    print(f"{len(frame)} samples; radial error {radius_um.min():.0f} to {radius_um.max():.0f} µm")
    print(f"wrote {args.out / 'radial_error.png'}")
    return args.out


if __name__ == "__main__":
    main()

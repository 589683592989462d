"""A run's outputs on disk: trace.npz, metrics.json and its figures, all or nothing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from xytable.report.output import staged_output
from xytable.sim.run import RunResult


def metrics_document(result: RunResult) -> dict:
    return {**result.describe(), **result.metrics}


def save_run(result: RunResult, out_dir: Path | str, *, figures: bool = True) -> Path:
    """Write trace.npz, metrics.json and figures to ``out_dir``, all or nothing."""
    out = Path(out_dir)
    with staged_output(out) as tmp_dir:
        np.savez_compressed(tmp_dir / "trace.npz", **result.trace.as_dict())
        (tmp_dir / "metrics.json").write_text(json.dumps(metrics_document(result), indent=2) + "\n")
        if figures:
            from xytable.report.plots import run_figures  # matplotlib loads only when figures are drawn

            run_figures([result], tmp_dir)
    return out

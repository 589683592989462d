"""Memory in ``xytable bench``: bytes a run holds and peaks at per sample, and a streamed hour's peak.

Each figure is measured in a fresh Python process (``ru_maxrss``, the peak
resident set), after a 1 s warm-up run has loaded MuJoCo and the compiled
engine, so that the growth is the run's own.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from typing import Any

from xytable.engine.trace import BYTES_PER_SAMPLE
from xytable.physics.params import ControllerParams
from xytable.sim import stream

SAMPLE_S = ControllerParams().sample_s

STREAM_PEAK_TARGET_MB = 1024.0  # a 1-hour streamed run's whole-process peak
HELD_TARGET_B = float(BYTES_PER_SAMPLE)  # what a finished in-memory run should hold per sample: its trace

_CHILD = """
import json, resource, sys
import xytable

def status(key):  # kB lines of /proc/self/status
    return next(int(l.split()[1]) * 1024 for l in open("/proc/self/status") if l.startswith(key + ":"))

xytable.run("circle", duration_s=1.0, metrics=False)  # a run with metrics needs its run-in
process_peak_b = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # loading MuJoCo and the engine
open("/proc/self/clear_refs", "w").write("5")  # reset the peak (VmHWM): what follows is the run's own
base = status("VmRSS")
duration, metrics, record_to = float(sys.argv[1]), sys.argv[2] == "1", sys.argv[3] or None
r = xytable.run("circle", duration_s=duration, metrics=metrics, record_to=record_to)
peak = status("VmHWM")
held = sum(a.nbytes for a in r.trace.as_dict().values()) if record_to is None else 0
print(json.dumps({"base_b": base, "peak_b": peak, "held_b": held, "samples": len(r.trace.t_s),
                  "process_peak_b": max(process_peak_b, peak)}))
"""


_CLI_CHILD = """
import json, sys
from xytable.cli import main
status = main(["run", "circle", "--duration", sys.argv[1], "--out", sys.argv[2], "--quiet"])
peak = next(int(l.split()[1]) * 1024 for l in open("/proc/self/status") if l.startswith("VmHWM:"))
print(json.dumps({"status": status, "peak_b": peak}))
"""


def cli_marginal(duration_s: float) -> float:
    """The CLI's marginal peak in bytes a recorded sample: ``xytable run circle`` with its metrics, figures
    and trace.npz, as users run it, at ``duration_s`` against a quarter of it (at least 8 s, past the circle's
    run-in), each in a fresh process."""
    short = max(8.0, duration_s / 4)
    durations = (short, max(duration_s, 2 * short))
    peaks = []
    for d in durations:
        with tempfile.TemporaryDirectory(prefix="xytable-bench-") as tmp:
            proc = subprocess.run(
                [sys.executable, "-c", _CLI_CHILD, f"{d:g}", f"{tmp}/out"], capture_output=True, text=True, check=True
            )
        peaks.append(json.loads(proc.stdout.strip().splitlines()[-1])["peak_b"])
    return (peaks[1] - peaks[0]) / ((durations[1] - durations[0]) / SAMPLE_S)


def _child(duration_s: float, *, metrics: bool, record_to: str = "") -> dict[str, Any]:
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(duration_s), "1" if metrics else "0", record_to],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


def memory_bench(*, duration_s: float = 120.0, hour_s: float = 3600.0, cli_s: float = 160.0) -> dict[str, Any]:
    """Per-sample figures from ``duration_s`` in-memory runs; the CLI's marginal peak from ``xytable run`` of
    ``cli_s`` against a quarter of it; the peak of a streamed ``hour_s`` run."""
    out: dict[str, Any] = {"in_memory_duration_s": duration_s}
    for metrics in (False, True):
        r = _child(duration_s, metrics=metrics)
        key = "with_metrics" if metrics else "without_metrics"
        out[f"peak_b_per_sample_{key}"] = (r["peak_b"] - r["base_b"]) / r["samples"]
        out["held_b_per_sample"] = r["held_b"] / r["samples"]  # the trace's arrays: record and reference
    out["cli_peak_b_per_sample"], out["cli_durations_s"] = cli_marginal(cli_s), [max(8.0, cli_s / 4), cli_s]
    with tempfile.TemporaryDirectory(prefix="xytable-bench-") as tmp:
        r = _child(hour_s, metrics=True, record_to=f"{tmp}/trace")
    out |= {
        "stream_duration_s": hour_s,
        "stream_peak_mb": r["process_peak_b"] / 2**20,  # the whole process, loading included
        "stream_run_peak_mb": r["peak_b"] / 2**20,
        "stream_base_mb": r["base_b"] / 2**20,
        "stream_disk_b_per_sample": stream.BYTES_PER_SAMPLE,
        "stream_peak_target_mb": STREAM_PEAK_TARGET_MB,
        "held_target_b": HELD_TARGET_B,
    }
    return out


def format_memory(m: dict[str, Any]) -> str:
    return (
        f"memory: an in-memory run holds {m['held_b_per_sample']:.0f} B a sample (target <= {m['held_target_b']:g}) "
        f"and peaks at {m['peak_b_per_sample_without_metrics']:.0f} B a sample, "
        f"{m['peak_b_per_sample_with_metrics']:.0f} with its metrics ({m['in_memory_duration_s']:g} s runs), "
        f"and xytable run (metrics, figures, trace.npz) at {m['cli_peak_b_per_sample']:.0f} B a sample more; "
        f"a streamed {m['stream_duration_s']:g} s run peaks at {m['stream_run_peak_mb']:.0f} MB "
        f"({m['stream_base_mb']:.0f} MB before it), the whole process at {m['stream_peak_mb']:.0f} MB "
        f"(target <= {m['stream_peak_target_mb']:g} MB), with "
        f"{m['stream_disk_b_per_sample']} B a sample on disk"
    )

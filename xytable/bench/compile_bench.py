"""What compiling costs, in CPU seconds: the step on a cold machine, and a user's law, cold and warm.

Each figure comes from a fresh interpreter over a cache directory of its
own (``XYTABLE_CACHE_DIR``), as a new machine or a user's next process
meets it: the built-in first run (the step, Karnopp's and the network's
entries) on an empty cache; then, over that cache, a law of the user's own
defined in a file, first compiled (its entry alone: the step is loaded),
then loaded in a third process.  CPU time, not wall time: the machine's
other load does not count.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

USER_LAW = """from dataclasses import dataclass
from xytable import CompensatorLaw, offsets
from xytable.core.signals import V_MEAS
@dataclass(frozen=True)
class Viscous:
    gain_n_s_per_m: float = 0.4
(GAIN,) = offsets(Viscous, "gain_n_s_per_m")
def viscous(ctx, p, s, sig):
    return ctx[p + GAIN] * ctx[sig + V_MEAS]
LAW = CompensatorLaw(name="viscous", kernel=viscous, params=Viscous(), reads=("v_meas",))
"""

PROBE = """
import json, sys, time
t0 = time.process_time()
import xytable
from xytable.engine import compiled, table
t1 = time.process_time()
xytable.run("circle", compensator=sys.argv[1], duration_s=0.05, metrics=False, engine="fast")
step = compiled.compiled()
print(json.dumps({"import_s": t1 - t0, "total_s": time.process_time() - t0, "step_s": step.cpu_s,
                  "step_cached": step.cached, "entries": [b._asdict() for b in table.builds]}))
"""


def _probe(cache: Path, compensator: str, cwd: Path) -> dict[str, Any]:
    env = {**os.environ, "XYTABLE_CACHE_DIR": str(cache)}
    done = subprocess.run(
        [sys.executable, "-c", PROBE, compensator],
        env=env,
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    out: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    return out


def compile_cost() -> dict[str, Any]:
    """CPU seconds: the built-in first run cold, the step warm, a user's law's entry cold and warm."""
    with tempfile.TemporaryDirectory(prefix="xytable-compile-bench-") as tmp:
        cache, work = Path(tmp) / "cache", Path(tmp)
        (work / "mylaw.py").write_text(USER_LAW)
        cold = _probe(cache, "nn", work)
        law_cold = _probe(cache, "mylaw.py:LAW", work)
        law_warm = _probe(cache, "mylaw.py:LAW", work)

    def entry(run: dict[str, Any]) -> dict[str, Any]:
        return next(e for e in run["entries"] if e["kernel"].endswith("viscous"))

    return {
        "builtin_first_run_cold_cpu_s": cold["total_s"],
        "step_cold_cpu_s": cold["step_s"],
        "step_warm_cpu_s": law_cold["step_s"],
        "builtin_entries_cold": cold["entries"],
        "user_law_cold_cpu_s": entry(law_cold)["cpu_s"],
        "user_law_warm_cpu_s": entry(law_warm)["cpu_s"],
        "user_law_warm_cached": entry(law_warm)["cached"],
        "import_cpu_s": law_warm["import_s"],
    }


def format_compile(c: dict[str, Any]) -> str:
    entries = ", ".join(f"{e['kernel'].rpartition('.')[2]} {e['cpu_s']:.2f} s" for e in c["builtin_entries_cold"])
    return (
        f"compile, CPU s: the built-in first run on an empty cache {c['builtin_first_run_cold_cpu_s']:.1f} "
        f"(the step {c['step_cold_cpu_s']:.1f}; entries: {entries}); the step loaded {c['step_warm_cpu_s']:.2f}; "
        f"a user's law, its entry alone: {c['user_law_cold_cpu_s']:.2f} cold, {c['user_law_warm_cpu_s']:.3f} warm "
        f"({'loaded from disk' if c['user_law_warm_cached'] else 'NOT loaded from disk'})"
    )

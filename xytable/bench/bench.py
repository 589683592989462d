"""``xytable bench``: the loop's cost against MuJoCo's own, and against what a user would write.

Every method is timed in this one process, in interleaved rounds (each
round times every method once), and reported as the median round.  Ratios
are to ``bare_mj_step`` of the same rounds, so a shared, noisy machine moves
numerator and denominator together.  Nothing here is a pass/fail test: the
targets are printed beside the measurements.
"""

from __future__ import annotations

import math
import platform
import statistics
import time
from collections import deque
from collections.abc import Callable
from functools import partial
from typing import Any

import mujoco
import numpy as np

from xytable.batch import default_workers, run_batch, run_ensemble
from xytable.bench import peers
from xytable.bench.compliant_bench import compliant_methods, compliant_summary, format_compliant
from xytable.bench.csv_bench import format_csv
from xytable.bench.env_bench import env_methods, env_summary, format_env
from xytable.control.compensators import COMPENSATORS
from xytable.control.nn_weights import load_weights
from xytable.core.progress import track
from xytable.engine.errors import DivergenceError
from xytable.engine.plants import AnalyticPlant, MujocoPlant
from xytable.paths import PATHS, Circle
from xytable.physics.params import Params
from xytable.sim.run import run
from xytable.sim.run_in import shortest_duration_s
from xytable.sim.scenario import Scenario

# ratio_to_bare at most
TARGETS = {
    "mujoco_fast_nn": 1.15,
    "mujoco_python_nn": 5.5,
    "analytic_fast_nn": 0.15,
    "mujoco_fast_lugre": 1.4,
    "mujoco_fast_nn_online": 1.5,
}
BATCH_TARGET = 1.8  # speed-up on 2 cores at least


# The velocity estimators timed in the step, each with its disturbance state; the last with Table 1's
# friction in its model too (the Karnopp kernel once a sample).
ESTIMATOR_ROWS = {
    "observer": {"velocity_estimator": "observer", "estimator_disturbance": True},
    "kalman": {"velocity_estimator": "kalman", "estimator_disturbance": True},
    "kalman_friction": {"velocity_estimator": "kalman", "estimator_disturbance": True, "estimator_friction": True},
}


def machine() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), cpu)
    except OSError:
        pass
    import numba

    return {
        "cpu": cpu,
        "cores": default_workers(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "numba": numba.__version__,
        "numpy": np.__version__,
        "platform": platform.platform(),
    }


def timer(fn: Callable[[], Any]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _methods(duration_s: float, peer_s: float, ivp_s: float) -> dict[str, tuple[float, Callable[[], Any]]]:
    """name -> (simulated seconds, the call to time)."""
    params = Params()
    weights = load_weights()
    model_plant = MujocoPlant(params, engine="fast")
    m, d = model_plant.model, model_plant.data
    steps = round(duration_s / m.opt.timestep)

    def bare() -> None:
        mujoco.mj_resetData(m, d)
        mujoco.mj_step(m, d, steps)

    circle = partial(run, "circle", duration_s=duration_s, metrics=False)
    out: dict[str, tuple[float, Callable[[], Any]]] = {"bare_mj_step": (duration_s, bare)}
    for engine in ("python", "fast"):
        plant = MujocoPlant(params, engine=engine)
        for comp in ("nn", "none", "model"):
            out[f"mujoco_{engine}_{comp}"] = (duration_s, partial(circle, compensator=comp, plant=plant))
        # the LuGre plant under the network: a stateful law with an exponential per physics step
        out[f"mujoco_{engine}_lugre"] = (duration_s, partial(circle, compensator="nn", friction="lugre", plant=plant))
    # the velocity estimators in the step: what they add to the loop without one (mujoco_fast_none)
    for est, servo in ESTIMATOR_ROWS.items():
        est_params = params.with_changes(controller=servo)
        est_plant = MujocoPlant(est_params, engine="fast")
        out[f"mujoco_fast_none_{est}"] = (
            duration_s,
            partial(circle, compensator="none", plant=est_plant, params=est_params),
        )
    # the heaviest compensator: the network learning every sample (36 weights, forward and backward)
    fast = MujocoPlant(params, engine="fast")
    out["mujoco_fast_nn_online"] = (duration_s, partial(circle, compensator="nn-online", plant=fast))
    for engine in ("python", "fast"):
        twin = AnalyticPlant(params, engine=engine)
        out[f"analytic_{engine}_nn"] = (duration_s, partial(circle, compensator="nn", plant=twin))
    # the batched environment's own baseline: the compiled twin without compensation, in one whole run
    out["analytic_fast_none"] = (duration_s, partial(circle, compensator="none", plant=twin))
    out.update(env_methods(min(duration_s, 2.0)))
    out.update(compliant_methods(duration_s))
    out["peer_numpy_euler"] = (peer_s, lambda: peers.numpy_euler(params, weights, peer_s))
    try:
        import scipy  # noqa: F401

        out["peer_solve_ivp"] = (ivp_s, lambda: peers.solve_ivp_per_sample(params, weights, ivp_s))
    except ImportError:
        pass
    return out


def max_deviation(a: dict[str, Any], b: dict[str, Any], duration_s: float = 4.0) -> float:
    """Largest position difference (m) between two ways of running every path with each compensator."""
    worst = 0.0
    for scenario in (p.name for p in PATHS.builtin()):  # the package's own, whatever else is installed
        for comp in (c.name for c in COMPENSATORS.builtin()):
            out: list[np.ndarray | str] = []
            for kw in (a, b):
                try:
                    out.append(run(scenario, compensator=comp, duration_s=duration_s, metrics=False, **kw).trace.pos_m)
                except DivergenceError as exc:  # nn-online's limit cycle on the steps: both must stop alike
                    out.append(str(exc))
            if isinstance(out[0], str) or isinstance(out[1], str):
                worst = worst if out[0] == out[1] else math.inf
            else:
                worst = max(worst, float(np.max(np.abs(out[0] - out[1]))))
    return worst


def peer_deviation(methods: dict[str, tuple[float, Callable[[], Any]]]) -> dict[str, float]:
    """How far the peers' paths are from xytable's (m): independent code, and a different stick law for solve_ivp."""
    out: dict[str, float] = {}
    for name in ("peer_numpy_euler", "peer_solve_ivp"):
        if name in methods:
            sim_s, fn = methods[name]
            ours = run("circle", compensator="nn", duration_s=sim_s, metrics=False).trace.pos_m
            out[name] = float(np.max(np.abs(fn() - ours)))
    return out


def batch_scaling(
    *, runs: int, duration_s: float, rounds: int, plant: str = "mujoco", metrics: bool = True
) -> dict[str, Any]:
    """``runs`` runs serially and on every core; the metrics are Python (numpy) and hold the GIL in part.
    With metrics, a run is at least as long as the circle's metrics need (one settled revolution)."""
    workers = default_workers()
    names = tuple(c.name for c in COMPENSATORS.builtin())
    if metrics:
        duration_s = max(duration_s, shortest_duration_s(Circle(), Params()))
    specs = [
        Scenario.from_names(
            "circle", compensator=names[i % len(names)], duration_s=duration_s, plant=plant, metrics=metrics
        )
        for i in range(runs)
    ]
    run_batch(specs[:workers], workers=workers)  # warm: fork the pool machinery once
    serial, parallel = [], []
    for _ in range(rounds):
        serial.append(timer(lambda: run_batch(specs, workers=1)))
        parallel.append(timer(lambda: run_batch(specs, workers=workers)))
    s, p = statistics.median(serial), statistics.median(parallel)
    return {
        "plant": plant,
        "metrics": metrics,
        "runs": runs,
        "duration_s": duration_s,
        "workers": workers,
        "serial_s": s,
        "parallel_s": p,
        "speedup": s / p,
    }


def ensemble_cost(*, repeats: int, rounds: int) -> dict[str, Any]:
    """The wall time of an ensemble of ``repeats`` against one run of the same scenario: the default circle,
    MuJoCo, with metrics, as ``compare`` runs it with the paper's sensors."""
    spec = Scenario.from_names("circle", compensator="feedforward-adaptive")
    run_ensemble(spec, repeats)  # warm
    one, many = [], []
    for _ in range(rounds):
        one.append(timer(lambda: run(spec)))
        many.append(timer(lambda: run_ensemble(spec, repeats)))
    o, m = statistics.median(one), statistics.median(many)
    return {"repeats": repeats, "workers": default_workers(), "one_run_s": o, "ensemble_s": m, "ratio": m / o}


def parallel_ceiling(*, runs: int, duration_s: float, rounds: int) -> dict[str, Any]:
    """What the cores give GIL-free compiled compute with nothing else in the way: the compiled twin's
    integrator alone, on contexts packed and records touched beforehand, serially and on every core."""
    from concurrent.futures import ThreadPoolExecutor

    from xytable.engine import compiled, layout
    from xytable.sim.laws import compensator_laws, plant_friction
    from xytable.sim.run import servo_setup

    params = Params()
    plant = AnalyticPlant(params, engine="fast")
    friction = plant_friction("karnopp", params)
    laws = compensator_laws("nn", friction, None)
    n = round(duration_s / params.controller.sample_s)
    setups = [servo_setup(plant, Circle(), n, friction, laws) for _ in range(runs)]
    for setup in setups:
        setup.rec[:] = 0.0  # touch every page now, not in the timed loop
    integrate, masses = compiled.served(setups[0]).twin, params.axis_mass_kg
    for setup in setups[1:]:
        compiled.served(setup)  # each context gets this process's law tables

    def one(setup: Any) -> None:
        setup.ctx[layout.CALL_STEP] = -1.0
        integrate(
            setup.ctx,
            setup.inp.reshape(-1),
            setup.rec.reshape(-1),
            layout.run_offsets(setup.ctx),
            n,
            1,
            *Circle().start_m,
            *masses,
            params.table.gear_rad_per_m,
            params.controller.sample_s,
        )

    workers = default_workers()
    serial, parallel = [], []
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for _ in range(rounds):
            serial.append(timer(lambda: deque(map(one, setups), maxlen=0)))
            parallel.append(timer(lambda: list(pool.map(one, setups))))
    return {
        "runs": runs,
        "duration_s": duration_s,
        "workers": workers,
        "speedup": statistics.median(serial) / statistics.median(parallel),
    }


def bench(
    *, duration_s: float = 10.0, rounds: int = 5, peer_s: float = 2.0, ivp_s: float = 0.25, batch_runs: int = 8
) -> dict[str, Any]:
    """Run every method ``rounds`` times, interleaved; returns the report (see the module docstring)."""
    methods = _methods(duration_s, peer_s, ivp_s)
    for _, fn in methods.values():  # warm-up: compile or load the fast engine, touch the memory
        fn()
    times: dict[str, list[float]] = {k: [] for k in methods}
    for _ in track(range(rounds), total=rounds, desc="bench rounds", unit="round"):
        for name, (_, fn) in methods.items():
            times[name].append(timer(fn))
    dt = Params().controller.sample_s
    report: dict[str, Any] = {"machine": machine(), "rounds": rounds, "methods": {}}
    us = {k: statistics.median(v) / round(methods[k][0] / dt) * 1e6 for k, v in times.items()}
    for name, (sim_s, _) in methods.items():
        report["methods"][name] = {
            "us_per_step": us[name],
            "realtime_factor": sim_s / statistics.median(times[name]),
            "ratio_to_bare": us[name] / us["bare_mj_step"],
            "simulated_s": sim_s,
        }
    report["env"] = env_summary(report["methods"])
    report["compliant"] = compliant_summary(report["methods"])
    ratio = {k: v["ratio_to_bare"] for k, v in report["methods"].items()}
    report["estimator_extra_to_bare"] = {
        est: ratio[f"mujoco_fast_none_{est}"] - ratio["mujoco_fast_none"] for est in ESTIMATOR_ROWS
    }
    deviation_s = min(4.0, duration_s)  # every path and compensator on both engines: the Python one dominates
    report["fast_vs_python_max_deviation_m"] = max_deviation({"engine": "fast"}, {"engine": "python"}, deviation_s)
    report["analytic_fast_vs_mujoco_max_deviation_m"] = max_deviation(
        {"plant": AnalyticPlant(Params(), engine="fast")}, {"plant": MujocoPlant(Params(), engine="fast")}, deviation_s
    )
    report["peer_max_deviation_m"] = peer_deviation(methods)
    report["targets"] = {
        k: {"ratio_to_bare_max": v, "met": report["methods"][k]["ratio_to_bare"] <= v} for k, v in TARGETS.items()
    }
    batches = {"batch": ("mujoco", True), "batch_twin": ("analytic", False), "batch_twin_metrics": ("analytic", True)}
    for key, (plant, metrics) in batches.items():
        report[key] = batch_scaling(
            runs=batch_runs, duration_s=duration_s, rounds=max(1, rounds // 2), plant=plant, metrics=metrics
        )
        report[key]["target_speedup_min"] = BATCH_TARGET if key != "batch_twin_metrics" else None
    report["parallel_ceiling"] = parallel_ceiling(runs=batch_runs, duration_s=duration_s, rounds=max(3, rounds))
    report["ensemble"] = ensemble_cost(repeats=8, rounds=max(1, rounds // 2))
    return report


def format_report(report: dict[str, Any]) -> str:
    mach = report["machine"]
    lines = [
        f"{mach['cpu']}, {mach['cores']} cores; Python {mach['python']}, MuJoCo {mach['mujoco']}, "
        f"numba {mach['numba']}; median of {report['rounds']} interleaved rounds",
        "",
        f"{'method':<22} {'us/step':>9} {'x realtime':>11} {'x bare':>8}",
    ]
    for name, r in report["methods"].items():
        target = TARGETS.get(name)
        note = f"  (target <= {target}x: {'met' if r['ratio_to_bare'] <= target else 'NOT met'})" if target else ""
        lines.append(f"{name:<22} {r['us_per_step']:9.2f} {r['realtime_factor']:11.1f} {r['ratio_to_bare']:8.2f}{note}")
    if "video" in report:
        v = report["video"]
        video_target = f" (target <= {v['target_wall_s']:g} s)" if v["target_wall_s"] else ""
        lines.append(
            f"video: {v['clip_s']:g} s clip at {v['fps']:g} fps, {v['size']}: {v['wall_s']:.1f} s wall, "
            f"{v['ms_per_frame']:.1f} ms per frame{video_target}"
        )
    if "estimator_extra_to_bare" in report:
        lines.append(
            "velocity estimators, what each adds to mujoco_fast_none, x bare: "
            + ", ".join(f"{k} {v:+.3f}" for k, v in report["estimator_extra_to_bare"].items())
        )
    if "env" in report:
        lines += ["", *format_env(report["env"])]
    if "compliant" in report:
        lines += ["", *format_compliant(report["compliant"])]
    if "csv_read" in report:
        lines += ["", format_csv(report["csv_read"])]
    if "compile" in report:
        from xytable.bench.compile_bench import format_compile

        lines += ["", format_compile(report["compile"])]
    if "sweep" in report:
        from xytable.bench.sweep_bench import format_sweep

        lines += ["", format_sweep(report["sweep"])]
    if "memory" in report:
        from xytable.bench.memory_bench import format_memory

        lines += ["", format_memory(report["memory"])]
    lines += [
        "",
        f"fast vs python, max position deviation: {report['fast_vs_python_max_deviation_m']:.3g} m",
        f"compiled twin vs compiled MuJoCo: {report['analytic_fast_vs_mujoco_max_deviation_m']:.3g} m",
        "peers vs xytable, max position deviation: "
        + ", ".join(f"{k} {v:.3g} m" for k, v in report["peer_max_deviation_m"].items()),
    ]
    c = report["parallel_ceiling"]
    lines.append(
        f"parallel ceiling: the compiled twin's loop alone, {c['runs']} runs of {c['duration_s']:g} s on "
        f"{c['workers']} workers: x{c['speedup']:.2f}"
    )
    e = report["ensemble"]
    lines.append(
        f"ensemble: {e['repeats']} repeats of the default circle on {e['workers']} workers: {e['ensemble_s']:.2f} s "
        f"against {e['one_run_s']:.2f} s for one run, x{e['ratio']:.2f}"
    )
    for key in ("batch", "batch_twin", "batch_twin_metrics"):
        b = report[key]
        speed_target = f" (target >= {b['target_speedup_min']})" if b["target_speedup_min"] else ""
        lines.append(
            f"{key}: {b['runs']} runs of {b['duration_s']:g} s on {b['plant']}, "
            f"metrics {'on' if b['metrics'] else 'off'}, {b['workers']} workers: {b['serial_s']:.2f} s serial, "
            f"{b['parallel_s']:.2f} s parallel, "
            f"x{b['speedup']:.2f}{speed_target}"
        )
    return "\n".join(lines)

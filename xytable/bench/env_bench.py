"""The Gymnasium environments and the step-wise API in ``xytable bench``: steps per second, and the ratio to
the fast engine running the same samples in one call.  The batched environment's samples are all its tables';
on the compliant twin (8 physics steps a sample, four bodies) its rate is also a ratio to the rigid batched
environment's, timed in the same run."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

# each method and its action_repeat; an env step is that many samples (of every table in the batched env)
REPEATS = {
    "gym_env_step": 1,
    "gym_env_step_x10": 10,
    "simulation_step": 1,
    "vector_env_64": 1,
    "vector_env_64_x10": 10,
    "vector_env_64_compliant": 1,
}
ENV_METHODS = tuple(REPEATS)
RIGID_OF = {"vector_env_64_compliant": "vector_env_64"}  # the rigid batched env of the same tables and repeat
VECTOR_TABLES = 64


def env_methods(duration_s: float) -> dict[str, tuple[float, Callable[[], Any]]]:
    """name -> (simulated seconds, the call to time): an episode of the circle with a zero action."""
    from xytable.envs import XYTableEnv, XYTableVectorEnv
    from xytable.sim.scenario import Scenario
    from xytable.sim.simulation import Simulation

    def circle(plant: str) -> Scenario:
        return Scenario.from_names("circle", duration_s=duration_s, engine="fast", plant=plant, metrics=False)

    def episode(repeat: int) -> Callable[[], Any]:
        env = XYTableEnv(circle("mujoco"), action_repeat=repeat)
        action = np.zeros(2)

        def go() -> None:
            env.reset(seed=0)
            done = False
            while not done:
                _, _, terminated, truncated, _ = env.step(action)
                done = terminated or truncated

        return go

    def stepped() -> None:
        with Simulation("circle", duration_s=duration_s, engine="fast") as sim:
            force = (0.0, 0.0)
            while not sim.done:
                sim.step(force)

    def batched(repeat: int, plant: str = "analytic") -> Callable[[], Any]:
        envs = XYTableVectorEnv(VECTOR_TABLES, scenario=circle(plant), action_repeat=repeat)
        actions = np.zeros((VECTOR_TABLES, 2))

        def go() -> None:
            envs.reset(seed=0)
            for _ in range(envs.episode.episode_steps):  # every table truncates at the last
                envs.step(actions)

        return go

    total_s = VECTOR_TABLES * duration_s
    return {
        "gym_env_step": (duration_s, episode(1)),
        "gym_env_step_x10": (duration_s, episode(10)),
        "simulation_step": (duration_s, stepped),
        "vector_env_64": (total_s, batched(1)),
        "vector_env_64_x10": (total_s, batched(10)),
        "vector_env_64_compliant": (total_s, batched(1, "compliant-analytic")),
    }


def env_summary(methods: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Env steps per second (an env step is ``action_repeat`` samples) and the ratio to the fast engine's."""
    fast = 1e6 / methods["mujoco_fast_none"]["us_per_step"]  # samples per second in one whole run
    twin = 1e6 / methods["analytic_fast_none"]["us_per_step"]  # the same on the compiled twin
    out: dict[str, Any] = {"fast_engine_steps_per_s": fast, "fast_twin_steps_per_s": twin}
    for name, repeat in REPEATS.items():
        samples_per_s = 1e6 / methods[name]["us_per_step"]
        out[name] = {
            "action_repeat": repeat,
            "env_steps_per_s": samples_per_s / repeat,
            "samples_per_s": samples_per_s,
            "ratio_to_fast_engine": samples_per_s / fast,
        }
        if name.startswith("vector"):  # it runs the twin: its own engine's rate is the fair baseline too
            out[name]["ratio_to_fast_twin"] = samples_per_s / twin
        if name in RIGID_OF:  # the same tables on the rigid twin, in the same run: the load is the same
            rigid_us = methods[RIGID_OF[name]]["us_per_step"]
            out[name]["ratio_to_rigid_vector_env"] = rigid_us / methods[name]["us_per_step"]
    return out


def format_env(summary: dict[str, Any]) -> list[str]:
    lines = [
        f"step-wise (a 250 µs sample per step unless repeated), against the fast engine's "
        f"{summary['fast_engine_steps_per_s']:,.0f} samples/s in one call:"
    ]
    for name in ENV_METHODS:
        s = summary[name]
        twin = (
            f", {s['ratio_to_fast_twin']:.3f} of the compiled twin's ({summary['fast_twin_steps_per_s']:,.0f})"
            if "ratio_to_fast_twin" in s
            else ""
        )
        if "ratio_to_rigid_vector_env" in s:
            twin = f", {s['ratio_to_rigid_vector_env']:.3f} of {RIGID_OF[name]}'s (the rigid twin's)"
        lines.append(
            f"  {name:<23} {s['env_steps_per_s']:10,.0f} steps/s (action_repeat {s['action_repeat']}): "
            f"{s['ratio_to_fast_engine']:.3f} of the fast engine's sample rate{twin}"
        )
    lines.append(f"  (the batched env's steps are counted per table: {VECTOR_TABLES} a call)")
    return lines

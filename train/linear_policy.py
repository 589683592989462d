"""A linear policy for the Gymnasium environment, fitted by least squares: the env's loop, end to end.

Reads top to bottom: configuration, one episode without compensation, the
fit, one episode with the policy, the report.

The policy is Coulomb friction compensation, linear in a feature of each
axis' observed velocity: a = F_c sign(v_meas).  F_c is fitted to the
command the servo itself needed in the episode without compensation (after
the run-in): there, the PI loop's output is the inertia force plus the
friction it had to overcome (:func:`fit` separates the two).  Applied as the action, the
compensation flips with the velocity at each reversal, where the integrator
would take tens of ms to follow, so the circle's quadrant glitches shrink.  This shows that the
environment's loop works; it is not a benchmark.

    python train/linear_policy.py                 # the paper's circle
    python train/linear_policy.py --radius_m=0.02 --frequency_hz=1
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from xytable.envs import XYTableEnv
from xytable.paths import Circle
from xytable.physics.params import Params
from xytable.sim.run_in import default_duration_s
from xytable.sim.scenario import Scenario


@dataclass
class Config:
    radius_m: float = 0.1
    frequency_hz: float = 0.5
    duration_s: float = 0.0  # 0: the loop's run-in (3.1 s on this circle, xytable.sim.run_in) and two revolutions
    sensors: str = "paper"
    friction: str = "karnopp"
    seed: int = 0


def episode(env: XYTableEnv, policy: np.ndarray | None, seed: int) -> tuple[np.ndarray, float]:
    """Run one episode; returns the observations (n, 10) and G (m) of the circle it traced."""
    obs, _ = env.reset(seed=seed)
    rows = [obs]
    done = False
    while not done:
        action = np.zeros(2) if policy is None else act(policy, obs)
        obs, _reward, terminated, truncated, info = env.step(action)
        if terminated:
            raise RuntimeError(f"the episode diverged: {info.get('error')}")
        rows.append(obs)
        done = truncated
    g = env.sim.result().metrics["circular_deviation_m"]  # type: ignore[union-attr]
    return np.array(rows), float(g)


def fit(observations: np.ndarray, from_sample: int) -> np.ndarray:
    """Each axis' Coulomb level: least squares of its command on sign(v_meas), v_meas, v_ref, x_ref and 1,
    after the run-in.

    Friction follows the axis' own velocity, which on a circle lags the reference's, so its sign is the
    measured velocity's.  M a has a part along x_ref (the reference's own acceleration, -w^2 x) and one
    along v_ref (the lag): those regressors take the inertia, so that the sign's coefficient is the friction
    that jumps at a reversal.  The policy keeps that one.
    """
    data = observations[from_sample:]
    levels = np.zeros(2)
    for axis in (0, 1):
        v_meas, v_ref, x_ref = data[:, 2 + axis], data[:, 6 + axis], data[:, 4 + axis]
        x = np.stack([np.sign(v_meas), v_meas, v_ref, x_ref, np.ones_like(v_ref)], axis=1)
        coef, *_ = np.linalg.lstsq(x, data[:, 8 + axis], rcond=None)
        levels[axis] = coef[0]
    return levels


def act(levels: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """The Coulomb compensation a = F_c sign(v_meas) per axis."""
    return levels * np.sign(obs[2:4])


def main(argv: list[str] | None = None) -> dict[str, float]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in dataclasses.fields(Config):
        p.add_argument(f"--{f.name}", type=type(f.default), default=f.default, help=f"(default: {f.default})")
    cfg = Config(**vars(p.parse_args(argv)))
    path = {"radius_m": cfg.radius_m, "frequency_hz": cfg.frequency_hz}
    duration = cfg.duration_s or default_duration_s(Circle(**path), Params())
    servo = {"controller.sensors": cfg.sensors}
    s = Scenario.from_names("circle", **path, duration_s=duration, friction=cfg.friction, metrics=False, **servo)
    env = XYTableEnv(s)
    observations, g_none = episode(env, None, cfg.seed)
    run_in = math.ceil(1.0 / cfg.frequency_hz / env.params.controller.sample_s)
    policy = fit(observations, run_in)
    _, g_policy = episode(env, policy, cfg.seed)
    env.close()
    for axis, name in enumerate("XY"):
        print(f"{name}: a = {policy[axis]:.3f} N sign(v_meas)")
    print(f"G without compensation {g_none * 1e6:.1f} µm, with the fitted policy {g_policy * 1e6:.1f} µm")
    levels = {"coulomb_x_n": float(policy[0]), "coulomb_y_n": float(policy[1])}
    return {"g_none_m": g_none, "g_policy_m": g_policy, **levels}


if __name__ == "__main__":
    main()

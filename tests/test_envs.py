"""The step-wise API and the Gymnasium environment: the same engine as a whole run, bit for bit."""

import json
import sys
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import xytable
from xytable.envs import ENV_ID, OBSERVATION, XYTableEnv
from xytable.sim.result import evaluate
from xytable.sim.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]


def _same(a, b):
    da, db = a.trace.as_dict(), b.trace.as_dict()
    return all(np.array_equal(da[k], db[k], equal_nan=True) for k in da)


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
@pytest.mark.parametrize("engine", ["fast", "python"])
@pytest.mark.parametrize(("path", "compensator", "friction"), [("circle", "nn", "karnopp"), ("steps", "none", "lugre")])
def test_stepping_sample_by_sample_gives_the_whole_runs_trace(plant, engine, path, compensator, friction):
    kw = {"compensator": compensator, "friction": friction, "duration_s": 0.6, "engine": engine, "plant": plant}
    whole = xytable.run(path, metrics=False, **kw)
    whole.metrics = evaluate(whole)  # a step-wise run reports what a short run has; run() refuses it
    with Simulation(path, **kw) as sim:
        sim.step((0.0, 0.0))
        chunks = [1, 7, 400, 13]
        i = 0
        while not sim.done:
            sim.step_samples(chunks[i % len(chunks)])
            i += 1
        stepped = sim.result()
    assert sim.engine == engine and stepped.trace.t.shape == whole.trace.t.shape
    assert _same(whole, stepped)
    assert stepped.metrics["rms_tracking_error_m"] == whole.metrics["rms_tracking_error_m"]


def test_the_action_is_added_to_the_compensators_output_from_the_next_sample():
    with Simulation("steps", compensator="none", duration_s=0.1, engine="fast") as sim:
        sim.step_samples(10)
        s = sim.step((3.0, -2.0))
        assert np.array_equal(s.action_n, [3.0, -2.0])
        sim.step_samples(5)
        tr = sim.result(metrics=False).trace
    assert np.all(tr.u_c[:10] == 0.0)
    assert np.all(tr.u_c[10:] == [3.0, -2.0])
    assert np.array_equal(tr.force[11], tr.u_r[10] + tr.u_c[10])  # applied one sample later (the hold delay)


def test_state_reports_the_last_sample():
    with Simulation("circle", duration_s=0.05) as sim:
        with pytest.raises(RuntimeError, match="no sample has run yet"):
            _ = sim.state
        s = sim.step_samples(20)
        tr = sim.result(metrics=False).trace
    assert s.sample == 19 and s.t_s == tr.t[19]
    assert np.array_equal(s.pos_meas_m, tr.pos_meas[19]) and np.array_equal(s.ref_vel_m_s, tr.ref_vel[19])
    assert np.allclose(s.command_n, np.clip(tr.u_r[19] + tr.u_c[19], -xytable.Params().force_limit_n, None))


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda s: s.step_samples(0), "whole number of at least 1"),
        (lambda s: s.step_samples(True), "whole number of at least 1"),
        (lambda s: s.step((1.0, 2.0, 3.0)), r"shape \(2,\)"),
        (lambda s: s.step((np.nan, 0.0)), "finite"),
    ],
)
def test_bad_steps_are_refused_by_name(call, message):
    with Simulation("circle", duration_s=0.01) as sim, pytest.raises(ValueError, match=message):
        call(sim)


def test_a_finished_run_and_mujocos_own_friction_on_the_twin_are_refused():
    with Simulation("circle", duration_s=0.001) as sim:
        sim.step_samples(100)
        with pytest.raises(RuntimeError, match="the run is over"):
            sim.step()
    with pytest.raises(ValueError, match="runs on the mujoco plant only"):
        Simulation("circle", plant="analytic", friction="frictionloss")


def test_check_env_passes():
    env = gymnasium.make(ENV_ID, duration_s=0.05, friction_scale_range=(0.8, 1.2), friction_spread_pct=5.0)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*(normalized|infinity).*")  # SI units, on purpose
        check_env(env.unwrapped, skip_render_check=True)
    env.close()
    assert len(OBSERVATION) == env.observation_space.shape[0]


def _episode(env, seed, actions):
    obs, info = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(out), np.array(rewards), info


def test_seeded_episodes_are_bit_identical_and_seeds_randomise_the_friction():
    kw = {"duration_s": 0.2, "friction_scale_range": (0.7, 1.3), "friction_spread_pct": 10.0}
    actions = np.random.default_rng(0).uniform(-5, 5, (300, 2))
    a, b = XYTableEnv(**kw), XYTableEnv(**kw)
    oa, ra, ia = _episode(a, 7, actions)
    ob, rb, ib = _episode(b, 7, actions)
    assert np.array_equal(oa, ob) and np.array_equal(ra, rb) and data_equivalence(ia, ib, exact=True)
    _, rc, ic = _episode(a, 8, actions)
    assert ic["friction_scale"] != ia["friction_scale"] and not np.array_equal(rc, ra)
    assert 0.7 <= ia["friction_scale"] <= 1.3


def test_action_repeat_holds_the_action_over_k_samples():
    one, four = XYTableEnv(duration_s=0.05), XYTableEnv(duration_s=0.05, action_repeat=4)
    o1, _, _ = _episode(one, 0, [np.array([1.0, -1.0])] * 200)  # 200 samples: the reset's, then 199
    o4, r4, _ = _episode(four, 0, [np.array([1.0, -1.0])] * 60)
    assert len(o4) == 51 and len(r4) == 50  # 49 steps of 4 samples and a last one of 3: truncated
    assert np.array_equal(o4[1:50], o1[4::4])
    assert np.array_equal(o4[50], o1[-1])


def test_the_reward_is_minus_the_contour_error_in_um():
    env = XYTableEnv(duration_s=0.5)
    _episode(env, 0, [np.zeros(2)] * 2000)
    tr = env.sim.result(metrics=False).trace
    radial = np.abs(np.hypot(tr.pos[:, 0], tr.pos[:, 1]) - 0.1)
    env2 = XYTableEnv(duration_s=0.5)
    env2.reset(seed=0)
    _, r, *_ = env2.step(np.zeros(2))
    assert r == pytest.approx(-radial[1] * 1e6, rel=1e-12)


def test_a_vector_env_runs_several_tables():
    envs = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="sync", duration_s=0.02)
    obs, _ = envs.reset(seed=[1, 2, 3])
    assert obs.shape == (3, len(OBSERVATION))
    for _ in range(20):
        obs, reward, terminated, _, _ = envs.step(np.zeros((3, 2)))
    assert reward.shape == (3,) and not terminated.any()
    envs.close()


def test_a_diverging_episode_terminates_with_its_reason():
    env = XYTableEnv(
        duration_s=1.0, params=xytable.Params().with_changes(controller={"kv_rad_s": 1650.0, "kp_per_s": 40.0})
    )
    env.reset(seed=0)
    for _ in range(4000):
        _, r, terminated, truncated, info = env.step(np.zeros(2))
        if terminated or truncated:
            break
    assert terminated and "limit cycle" in info["error"] and r == -env.params.table.travel_m * 1e6
    with pytest.raises(ValueError, match="unstable with kp 3200"):
        XYTableEnv(params=xytable.Params().with_changes(controller={"kp_per_s": 3200.0}))


def test_bad_env_arguments_are_refused_by_name():
    with pytest.raises(ValueError, match="action_repeat"):
        XYTableEnv(action_repeat=0)
    with pytest.raises(ValueError, match="friction_scale_range"):
        XYTableEnv(friction_scale_range=(1.2, 0.8))
    with pytest.raises(ValueError, match="unknown path"):
        XYTableEnv("spiral")


@pytest.mark.parametrize(
    "argv",
    [[], ["--radius_m=0.02", "--frequency_hz=1", "--duration_s=4.5"]],
    ids=["paper-circle", "small-fast-circle"],
)
def test_the_linear_policy_example_reduces_g(argv):
    sys.path.insert(0, str(ROOT / "train"))
    try:
        import linear_policy
    finally:
        sys.path.pop(0)
    out = linear_policy.main(argv)
    assert out["g_policy_m"] < 0.6 * out["g_none_m"]
    assert 1.0 < out["coulomb_x_n"] < 3.8  # between the Coulomb level Fc and the static level Fs


def _ppo_policy():
    pytest.importorskip("stable_baselines3")
    sys.path.insert(0, str(ROOT / "train"))
    try:
        import ppo_policy
    finally:
        sys.path.pop(0)
    return ppo_policy


def test_the_ppo_options_have_help_dashes_and_read_the_old_spellings(capsys):
    ppo = _ppo_policy()
    p = ppo.parser()
    options = [a for a in p._actions if a.option_strings and a.dest != "help"]
    assert all(a.help and a.option_strings[0] == "--" + a.dest.replace("_", "-") for a in options)
    assert ppo.dashed(["--total_steps=5", "--num_envs", "3", "--seed=1"]) == [
        "--total-steps=5",
        "--num-envs",
        "3",
        "--seed=1",
    ]
    assert "--total_steps is spelt --total-steps" in capsys.readouterr().err
    for bad in (["--threads", "0"], ["--reward", "g"], ["--norm-obs", "maybe"], ["--verbose", "3"]):
        with pytest.raises(SystemExit) as exc:
            ppo.main(bad)
        assert exc.value.code == 2
        assert bad[0] in capsys.readouterr().err


def test_the_ppo_example_trains_on_the_batched_env_and_evaluates_g(tmp_path, capsys):
    checkpoints = tmp_path / "ckpt"
    argv = [
        "--total-steps=1024",
        "--num-envs=8",
        "--n-steps=64",
        "--checkpoint-every=512",
        f"--checkpoint-dir={checkpoints}",
    ]
    out = _ppo_policy().main(argv)  # a smoke run: a few updates
    printed = capsys.readouterr()
    assert json.loads(printed.out.strip().splitlines()[-1])["g_none_um"] == round(out["g_none_m"] * 1e6, 2)
    assert "total_timesteps" in printed.err  # stable-baselines3's statistics, on stderr
    assert sorted(p.name for p in checkpoints.iterdir()) == [
        "ppo_1024_steps.zip",
        "ppo_512_steps.zip",
        "ppo_vecnormalize_1024_steps.pkl",
        "ppo_vecnormalize_512_steps.pkl",
    ]
    assert out["total_steps"] == 1024 and out["threads"] == 1
    assert 250e-6 < out["g_none_m"] < 400e-6 and out["g_feedforward_m"] < 0.5 * out["g_none_m"]  # the paper's circle
    assert 0 < out["g_ppo_m"] < 5e-3

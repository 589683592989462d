"""The batched environment against Gymnasium's own vector environment over the serial one, bit for bit; the
serial environment's Gymnasium conventions (rendering, info, time limit, dtype, normalisation); bad input."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.vector import AutoresetMode

import xytable
from xytable.envs import ENV_ID, MAX_EPISODE_STEPS, XYTableEnv, XYTableVectorEnv

DIVERGING = xytable.Params().with_changes(controller={"kv_rad_s": 1650.0, "kp_per_s": 20.0})  # a limit cycle at 0.09 s


def _pair(n, mode, **kw):
    vec = gymnasium.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kw)
    sync = gymnasium.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, plant="analytic", **kw
    )
    return vec, sync


def lockstep(vec, sync, steps: int, draw) -> tuple[int, int]:
    """Step ``vec`` and ``sync`` ``steps`` times on the same actions (``draw()``), asserting every output equal
    to the bit; the number of endings and of limit-cycle errors seen."""
    ends, errors = 0, 0
    for _ in range(steps):
        actions = draw()
        a, b = vec.step(actions), sync.step(actions)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated", "info"), a, b, strict=True):
            assert data_equivalence(x, y, exact=True), name
        ends += int(a[2].sum() + a[3].sum())
        info = a[4].get("final_info", a[4])
        errors += sum("limit cycle" in e for e in info.get("error", []) if e is not None)
    return ends, errors


@pytest.mark.parametrize(
    ("mode", "kw", "steps"),
    [
        (
            AutoresetMode.NEXT_STEP,
            {"duration_s": 0.05, "friction_scale_range": (0.7, 1.3), "friction_spread_pct": 10.0},
            450,
        ),
        (AutoresetMode.SAME_STEP, {"duration_s": 0.05, "action_repeat": 7, "friction_scale_range": (0.7, 1.3)}, 80),
        (AutoresetMode.NEXT_STEP, {"duration_s": 0.06, "warmup_s": 0.03, "action_repeat": 3, "reward": "ideal"}, 120),
        (AutoresetMode.SAME_STEP, {"duration_s": 0.06, "warmup_s": 0.03, "action_repeat": 3}, 120),
        (AutoresetMode.NEXT_STEP, {"duration_s": 0.05, "action_repeat": 7, "dtype": "float32", "normalize": True}, 80),
        (
            AutoresetMode.NEXT_STEP,
            {"duration_s": 0.05, "path": "steps", "friction": "lugre", "compensator": "feedforward"},
            450,
        ),
        (AutoresetMode.NEXT_STEP, {"duration_s": 0.3, "params": DIVERGING}, 400),
        (AutoresetMode.SAME_STEP, {"duration_s": 0.3, "params": DIVERGING}, 400),
    ],
    ids=[
        "next-step",
        "same-step-x7",
        "warmup",
        "warmup-same",
        "float32-normalised",
        "steps-lugre-feedforward",
        "diverging",
        "diverging-same",
    ],
)
def test_the_batched_env_is_gymnasiums_sync_vector_env_bit_for_bit(mode, kw, steps):
    vec, sync = _pair(3, mode, **kw)
    assert isinstance(vec.unwrapped, XYTableVectorEnv) and vec.metadata["autoreset_mode"] == mode
    first = vec.reset(seed=5), sync.reset(seed=5)
    assert data_equivalence(*first, exact=True)
    rng = np.random.default_rng(0)
    draw = vec.action_space.sample if kw.get("normalize") else lambda: rng.uniform(-5, 5, (3, 2))
    ends, errors = lockstep(vec, sync, steps, draw)
    assert ends >= 3  # every table ended at least once: the autoresets were compared too
    assert errors == (3 if "params" in kw else 0)  # each diverging table, once, with its reason
    vec.close()
    sync.close()


def test_seeds_per_table_and_the_serial_env_agree():
    vec = XYTableVectorEnv(3, duration_s=0.02, friction_scale_range=(0.5, 1.5))
    obs, info = vec.reset(seed=[11, None, 13])
    for j, seed in ((0, 11), (2, 13)):
        one = XYTableEnv(duration_s=0.02, friction_scale_range=(0.5, 1.5), plant="analytic")
        o, i = one.reset(seed=seed)
        assert np.array_equal(o, obs[j]) and i["friction_scale"] == info["friction_scale"][j]
    assert len(set(info["friction_scale"])) == 3


def test_gymnasiums_vector_wrappers_run_on_it():
    from gymnasium.wrappers.vector import NormalizeObservation, RecordEpisodeStatistics

    envs = RecordEpisodeStatistics(NormalizeObservation(XYTableVectorEnv(4, duration_s=0.01)))
    envs.reset(seed=0)
    for _ in range(60):
        _, _, _, _, info = envs.step(np.zeros((4, 2)))
        if "episode" in info:
            break
    assert info["episode"]["l"].tolist() == [39] * 4  # 40 samples: the reset's, then 39 steps
    envs.close()


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_a_time_limit_truncates_as_gymnasiums_time_limit_does(mode):
    assert gymnasium.spec(ENV_ID).max_episode_steps == MAX_EPISODE_STEPS  # no episode reaches it: none is cut
    vec, sync = _pair(2, mode, duration_s=0.05, max_episode_steps=30)
    assert data_equivalence(vec.reset(seed=1), sync.reset(seed=1), exact=True)
    truncations = 0
    for _ in range(100):
        a, b = vec.step(np.ones((2, 2))), sync.step(np.ones((2, 2)))
        assert data_equivalence(a, b, exact=True)
        truncations += int(a[3].sum())
    assert truncations == 2 * (100 // 31 if mode == AutoresetMode.NEXT_STEP else 100 // 30)
    with pytest.raises(ValueError, match="max_episode_steps must be a positive whole number, got 0"):
        XYTableVectorEnv(2, duration_s=0.01, max_episode_steps=0)


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"num_envs": 0}, "num_envs must be a whole number in 1..4096, got 0"),
        ({"num_envs": -3}, "got -3"),
        ({"num_envs": 5000}, "got 5000"),
        ({"num_envs": 2.5}, "got 2.5"),
        ({"num_envs": True}, "got True"),
        ({"render_mode": "human"}, "render_mode 'human'"),
        ({"plant": "mujoco"}, r"runs the twins \(analytic, compliant-analytic\): .*plant=.analytic."),
        ({"autoreset_mode": "Sometimes"}, "autoreset_mode must be one of"),
        ({"autoreset_mode": AutoresetMode.DISABLED}, "autoreset_mode must be one of"),
        ({"dtype": "int8"}, "dtype must be one of float64, float32, got 'int8'"),
        ({"normalize": "yes"}, "normalize must be True or False"),
        ({"spiral": 1}, "unknown argument 'spiral'"),
        ({"action_repeat": 0}, "action_repeat must be a positive integer"),
        ({"workers": 0}, "workers must be a whole number in 1.."),
    ],
)
def test_bad_batched_env_arguments_are_refused_by_name(kw, message):
    kw = {"num_envs": 2, "duration_s": 0.01, **kw}
    with pytest.raises(ValueError, match=message):
        XYTableVectorEnv(**kw)


def test_bad_actions_are_refused_by_table():
    envs = XYTableVectorEnv(3, duration_s=0.01)
    with pytest.raises(RuntimeError, match="reset"):
        envs.step(np.zeros((3, 2)))
    envs.reset(seed=0)
    bad = np.zeros((3, 2))
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"finite forces, got \[0.0, nan\] \(table 2\)"):
        envs.step(bad)
    with pytest.raises(ValueError, match=r"shape \(3, 2\)"):
        envs.step(np.zeros((2, 2)))


def test_the_serial_env_renders_rgb_array_frames_for_record_video(tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = gymnasium.make(ENV_ID, duration_s=0.01, render_mode="rgb_array", render_size=(96, 128), action_repeat=4)
    assert env.metadata["render_fps"] == 50 and env.metadata["render_slow_motion"] == 20  # 1000 steps/s, played at 50
    fast = gymnasium.make(ENV_ID, duration_s=0.01, render_mode="rgb_array", action_repeat=80)  # 50 steps/s
    assert fast.metadata["render_fps"] == 50 and fast.metadata["render_slow_motion"] == 1  # real time
    fast.close()
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (96, 128, 3) and frame.dtype == np.uint8 and frame.std() > 5  # a picture, not blank
    env.close()
    pytest.importorskip("moviepy")
    env = RecordVideo(
        gymnasium.make(ENV_ID, duration_s=0.01, render_mode="rgb_array", render_size=(96, 128)),
        str(tmp_path / "videos"),
        episode_trigger=lambda _: True,
        disable_logger=True,
    )
    env.reset(seed=0)
    done = False
    while not done:
        *_, terminated, truncated, _ = env.step(np.zeros(2))
        done = terminated or truncated
    env.close()
    (video,) = (tmp_path / "videos").iterdir()
    assert video.suffix == ".mp4"
    import imageio_ffmpeg

    frames = imageio_ffmpeg.read_frames(str(video))
    assert next(frames)["fps"] == 50  # a rate players take: 4000 steps/s in slow motion by 80, as stated
    frames.close()


def test_info_carries_the_contour_error_friction_reference_and_sample_time():
    env = XYTableEnv(duration_s=0.02)
    _, info = env.reset(seed=0)
    assert {"friction_scale", "friction_seed", "t_s", "contour_error_m", "friction_n", "ref_m"} <= set(info)
    _, reward, _, _, info = env.step(np.zeros(2))
    tr = env.sim.result(metrics=False).trace
    assert info["t_s"] == tr.t[1] and info["sample_s"] == 250e-6
    assert np.array_equal(info["friction_n"], tr.friction[1]) and np.array_equal(info["ref_m"], tr.ref[1])
    assert info["contour_error_m"] == pytest.approx(abs(np.hypot(*tr.pos[1]) - 0.1), rel=1e-12)
    assert reward == -info["contour_error_m"] * 1e6


def test_float32_and_normalised_spaces_pass_gymnasiums_checker():
    env = XYTableEnv(duration_s=0.05, dtype=np.float32, normalize=True)
    assert env.observation_space.dtype == np.float32 and env.action_space.high.tolist() == [1.0, 1.0]
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*(normalized|infinity).*")
        check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and abs(obs[4]) <= 1.0  # the reference over the travel
    raw = XYTableEnv(duration_s=0.05)
    raw.reset(seed=0)
    a, _, _, _, _ = env.step(np.array([0.5, -0.5], dtype=np.float32))
    b, _, _, _, _ = raw.step(np.array([0.5, -0.5]) * raw.params.force_limit_n)
    assert np.allclose(a[8:], b[8:] / raw.params.force_limit_n, rtol=1e-6)


def test_a_longer_episode_is_not_cut_by_the_registrations_time_limit():
    env = gymnasium.make(ENV_ID, duration_s=1.5, action_repeat=100)
    env.reset(seed=0)
    steps, truncated = 0, False
    while not truncated:
        *_, truncated, _ = env.step(np.zeros(2))
        steps += 1
    assert steps == 60 == env.unwrapped.episode.episode_steps  # 5999 samples after the reset's, 100 a step
    env.close()


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"render_mode": "human"}, "unknown render_mode 'human': choose one of rgb_array, or None"),
        ({"render_mode": "rgb_array", "render_size": (0, 10)}, "render_size must be"),
        ({"plant": "spring"}, "unknown plant 'spring'"),
        ({"plant": 3}, "plant must be a name"),
        ({"dtype": "float16"}, "dtype must be one of"),
    ],
)
def test_bad_serial_env_arguments_are_refused_by_name(kw, message):
    with pytest.raises(ValueError, match=message):
        XYTableEnv(duration_s=0.01, **kw)


def test_the_ideal_reward_is_the_error_friction_and_the_converters_add():
    def mean_error_um(**kw):
        env = XYTableEnv(duration_s=1.0, reward="ideal", **kw)
        env.reset(seed=0)
        rewards, done = [], False
        while not done:
            _, r, terminated, truncated, info = env.step(np.zeros(2))
            rewards.append(r)
            done = terminated or truncated
        return -np.mean(rewards), info["contour_error_m"]

    exact, contour = mean_error_um(friction="frictionless", sensors="encoder")
    assert exact < 0.01 and contour > 5e-3  # the ideal loop, to the encoder's count; the loop's lag is mm
    assert mean_error_um()[0] > 30.0  # Karnopp friction and the paper's converters: tens of um


def test_a_warmup_starts_the_episode_where_zero_actions_would_have_it():
    warm, cold = XYTableEnv(duration_s=0.05, warmup_s=0.01), XYTableEnv(duration_s=0.05)
    obs, _ = warm.reset(seed=0)
    cold.reset(seed=0)
    for _ in range(40):
        expected, *_ = cold.step(np.zeros(2))
    assert np.array_equal(obs, expected) and warm.episode.episode_steps == cold.episode.episode_steps - 40
    with pytest.raises(ValueError, match=r"warmup_s 0\.05 leaves no episode"):
        XYTableEnv(duration_s=0.05, warmup_s=0.05)
    with pytest.raises(ValueError, match="unknown reward 'g'"):
        XYTableEnv(duration_s=0.05, reward="g")


def test_threads_split_a_long_call_and_change_nothing(monkeypatch):
    import xytable.envs.vector as vector
    from xytable.core.budget import cores

    if cores() < 2:
        pytest.skip("one core: nothing to split over")
    monkeypatch.setattr(vector, "THREAD_MIN_SAMPLES", 1)
    one, two = XYTableVectorEnv(5, duration_s=0.02), XYTableVectorEnv(5, duration_s=0.02, workers=2)
    a, b = one.reset(seed=3), two.reset(seed=3)
    assert data_equivalence(a, b, exact=True)
    for _ in range(100):
        actions = np.random.default_rng(1).uniform(-3, 3, (5, 2))
        assert data_equivalence(one.step(actions), two.step(actions), exact=True)
    assert two._pool is not None
    two.close()
    assert two._pool is None


@pytest.mark.parametrize("plant_env", ["vector", "analytic"])
@pytest.mark.parametrize("law", ["mujoco-lugre", "frictionloss"])
def test_mujocos_own_friction_is_refused_on_the_twin_when_made(plant_env, law):
    with pytest.raises(ValueError, match=f"friction law '{law}' is computed by MuJoCo"):
        if plant_env == "vector":
            XYTableVectorEnv(2, duration_s=0.01, friction=law)
        else:
            XYTableEnv(duration_s=0.01, friction=law, plant="analytic")
    env = XYTableEnv(duration_s=0.01, friction=law)  # on MuJoCo it runs, and its friction is not known per sample
    _, info = env.reset(seed=0)
    assert np.isnan(info["friction_n"]).all()
    env.close()


def test_a_scenario_error_is_not_blamed_on_the_randomisation_and_per_axis_gains_take_the_sensors():
    with pytest.raises(ValueError) as exc:
        XYTableEnv("nope", duration_s=0.01)
    assert "unknown path 'nope'" in str(exc.value) and "friction_scale_range" not in str(exc.value)
    per_axis = xytable.Params().with_changes(controller_y={"kp_per_s": 6.3})
    env = XYTableEnv(params=per_axis, sensors="encoder", duration_s=0.01, plant="analytic")
    assert env.params.controller.sensors == env.params.controller_y.sensors == "encoder"
    assert env.params.controller_y.kp_per_s == 6.3


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda e: e.step(np.zeros((2, 3))), r"shape \(3, 2\)"),  # transposed: refused, not reshaped
        (lambda e: e.step(np.full((3, 2), "ab")), "must be forces, numbers"),
        (lambda e: e.reset(seed=np.array([1, 2, 3])), "seed must be None, a whole number"),
        (lambda e: e.reset(seed=1.5), "seed must be None"),
        (lambda e: e.reset(seed=[1, 2]), "2 seeds for 3 tables"),
    ],
)
def test_bad_steps_and_seeds_of_the_batched_env_are_refused(call, message):
    envs = XYTableVectorEnv(3, duration_s=0.01)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        call(envs)
    assert XYTableVectorEnv(2, duration_s=0.01, action_repeat=np.int64(3), max_episode_steps=np.int64(5))


def test_bad_serial_env_types_are_refused_by_name():
    with pytest.raises(ValueError, match=r"params must be an xytable\.Params"):
        XYTableEnv(params={"kp": 1})
    with pytest.raises(ValueError, match="path_params must be a dict"):
        XYTableEnv(path_params=[("radius_m", 0.1)])
    with pytest.raises(ValueError, match="render_size must be"):
        XYTableEnv(render_size=(1, 1))
    env = XYTableEnv(duration_s=0.01)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        env.step(np.zeros((1, 2)))


def test_a_warmup_that_diverges_raises_from_reset_as_the_serial_env_does():
    from xytable.engine.errors import DivergenceError

    kw = {"duration_s": 0.3, "warmup_s": 0.1, "params": DIVERGING}
    with pytest.raises(DivergenceError, match="limit cycle"):
        XYTableEnv(plant="analytic", **kw).reset(seed=0)
    with pytest.raises(DivergenceError, match="limit cycle") as exc:
        XYTableVectorEnv(2, **kw).reset(seed=0)
    assert "in table 0's reset (its warm-up, with no action)" in exc.value.__notes__


@pytest.mark.parametrize("key", ["plant", "duration_s", "friction"])
def test_path_params_may_not_set_the_envs_own_arguments(key):
    with pytest.raises(ValueError, match=f"path_params '{key}' is not a field of the path"):
        XYTableVectorEnv(2, duration_s=0.02, path_params={key: "mujoco"})

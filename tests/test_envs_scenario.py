"""The environments take a Scenario: made from one (and ``randomize``), they give what the deprecated keywords
give, step for step on the same seeds, serial and batched; the old keywords warn and still work; gym.make takes
both; ``randomize`` is refused by name; the reward kinds are declared records."""

import inspect
import re
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode

import xytable
from xytable import Params, Scenario
from xytable.envs import ENV_ID, XYTableEnv, XYTableVectorEnv
from xytable.envs.rewards import REWARDS, RewardKind, reward_kind
from xytable.envs.settings import NAMES, EnvSettings

SEEDS = {"plant.seed": (0, 2**31 - 1)}  # the spread seed the old keywords drew at each reset
ENCODER = Params().with_changes(controller={"sensors": "encoder"})
DIVERGING = Params().with_changes(controller={"kv_rad_s": 1650.0, "kp_per_s": 20.0})  # a limit cycle at 0.09 s


def _twin(path="circle", **kw):
    return Scenario.from_names(path, plant="analytic", metrics=False, **kw)


# (the deprecated keywords, the Scenario and randomize that replace them, the env-only settings)
CASES = {
    "randomised-friction": (
        {"duration_s": 0.1, "friction_scale_range": (0.7, 1.3), "friction_spread_pct": 10.0, "plant": "analytic"},
        _twin(duration_s=0.1).replace(**{"plant.spread_pct": 10.0}),
        {"plant.scale": (0.7, 1.3), **SEEDS},
        {},
    ),
    "square-encoder-lugre": (
        {
            "path": "square",
            "duration_s": 0.1,
            "sensors": "encoder",
            "friction": "lugre",
            "compensator": "feedforward",
            "friction_scale_range": (0.9, 1.1),
            "plant": "analytic",
        },
        _twin("square", duration_s=0.1, friction="lugre", compensator="feedforward", params=ENCODER),
        {"plant.scale": (0.9, 1.1), **SEEDS},
        {"action_repeat": 3},
    ),
    "steps-sensors-key-ideal-warmup": (
        {"path": "steps", "duration_s": 0.08, "sensors": "encoder", "friction_spread_pct": 5.0, "plant": "analytic"},
        _twin("steps", duration_s=0.08).replace(**{"controller.sensors": "encoder", "plant.spread_pct": 5.0}),
        {"plant.scale": (1.0, 1.0), **SEEDS},
        {"warmup_s": 0.02, "reward": "ideal", "dtype": "float32", "normalize": True},
    ),
    "small-circle-gains": (
        {
            "path_params": {"radius_m": 0.05, "frequency_hz": 1.0},
            "duration_s": 0.05,
            "params": Params().with_changes(controller={"kp_per_s": 8.0}),
            "plant": "analytic",
        },
        _twin(
            duration_s=0.05, radius_m=0.05, frequency_hz=1.0, params=Params().with_changes(controller={"kp_per_s": 8.0})
        ),
        {"plant.scale": (1.0, 1.0), **SEEDS},
        {"action_repeat": 2},
    ),
    "diverging": (
        {"duration_s": 0.3, "params": DIVERGING, "friction_scale_range": (0.9, 1.1), "plant": "analytic"},
        _twin(duration_s=0.3, params=DIVERGING),
        {"plant.scale": (0.9, 1.1), **SEEDS},
        {},
    ),
}


def _old(kw):
    with pytest.warns(DeprecationWarning, match="deprecated"):
        return XYTableEnv(**kw)


def _actions(env, rng, n):
    limit = 1.0 if env.unwrapped.episode.normalize else 5.0
    return rng.uniform(-limit, limit, (n, *env.action_space.shape))


def _same_episodes(a, b, seeds, steps):
    rng = np.random.default_rng(0)
    for seed in seeds:
        assert data_equivalence(a.reset(seed=seed), b.reset(seed=seed), exact=True)
        for action in _actions(a, rng, steps):
            x, y = a.step(action), b.step(action)
            for name, u, v in zip(("obs", "reward", "terminated", "truncated", "info"), x, y, strict=True):
                assert data_equivalence(u, v, exact=True), (seed, name)
            if x[2] or x[3]:
                break


@pytest.mark.parametrize("case", list(CASES))
def test_the_env_of_a_scenario_is_the_env_of_the_old_keywords_step_for_step(case):
    old, scenario, randomize, settings = CASES[case]
    a = _old({**old, **settings})
    b = XYTableEnv(scenario, randomize=randomize, **settings)
    _same_episodes(a, b, seeds=(3, 4), steps=500)
    drawn = [env.episode.draw(np.random.default_rng(0))[0] for env in (a, b)]
    assert drawn[0].digest() == drawn[1].digest()  # an episode's run is the same, not only its numbers


def test_the_mujoco_env_of_a_scenario_is_the_env_of_the_old_keywords():
    old = {"duration_s": 0.03, "friction_scale_range": (0.8, 1.2), "friction_spread_pct": 3.0}
    a = _old({**old, "action_repeat": 2})
    s = Scenario.from_names("circle", duration_s=0.03, metrics=False).replace(**{"plant.spread_pct": 3.0})
    b = XYTableEnv(s, randomize={"plant.scale": (0.8, 1.2), **SEEDS}, action_repeat=2)
    _same_episodes(a, b, seeds=(5,), steps=200)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize(
    "case", ["randomised-friction", "square-encoder-lugre", "steps-sensors-key-ideal-warmup", "diverging"]
)
def test_the_batched_env_of_a_scenario_is_the_batched_env_of_the_old_keywords(case, mode):
    old, scenario, randomize, settings = CASES[case]
    old = {k: v for k, v in old.items() if k != "plant"}  # the batched env's plant is the twin already
    with pytest.warns(DeprecationWarning, match="XYTableVectorEnv"):
        a = XYTableVectorEnv(3, autoreset_mode=mode, **old, **settings)
    b = XYTableVectorEnv(3, scenario=scenario, randomize=randomize, autoreset_mode=mode, **settings)
    assert data_equivalence(a.reset(seed=7), b.reset(seed=7), exact=True)
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(b.episode.episode_steps + 5):
        actions = rng.uniform(-0.5, 0.5, (3, 2)) if b.episode.normalize else rng.uniform(-5, 5, (3, 2))
        x, y = a.step(actions), b.step(actions)
        assert data_equivalence(x, y, exact=True)
        ends += int(x[2].sum() + x[3].sum())
    assert ends >= 3  # the autoresets, and the draws they make, were compared too


def test_a_scenarios_batched_env_is_gymnasiums_sync_vector_env_of_it_with_any_variation_drawn():
    """Keys other than the scale drawn per episode (drift, ripple, the spread), through SAME_STEP autoresets."""
    s = _twin(duration_s=0.03)
    randomize = {"plant.drift_pct": (-20.0, -5.0), "plant.ripple_pct": (1.0, 5.0), "plant.spread_pct": (0.0, 8.0)}
    kw = {"scenario": s, "randomize": {**randomize, **SEEDS}, "action_repeat": 3}
    vec = gymnasium.make_vec(
        ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", autoreset_mode="SameStep", **kw
    )
    sync = gymnasium.make_vec(
        ENV_ID, num_envs=3, vectorization_mode="sync", vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP}, **kw
    )
    first = vec.reset(seed=2), sync.reset(seed=2)
    assert data_equivalence(*first, exact=True)
    info = first[0][1]
    assert info["plant.seed"].dtype == np.int64 and info["plant.drift_pct"].dtype == np.float64
    assert np.all((info["plant.drift_pct"] >= -20.0) & (info["plant.drift_pct"] <= -5.0))
    rng = np.random.default_rng(2)
    for _ in range(80):
        actions = rng.uniform(-5, 5, (3, 2))
        assert data_equivalence(vec.step(actions), sync.step(actions), exact=True)
    vec.close()
    sync.close()


def test_the_draws_and_the_info_of_a_scenarios_env():
    s = _twin(duration_s=0.02)
    env = XYTableEnv(s, randomize={"plant.scale": (0.5, 1.5), "plant.seed": (10, 12)})
    _, a = env.reset(seed=1)
    _, b = env.reset(seed=1)
    _, c = env.reset(seed=2)
    as_arrays = XYTableEnv(s, randomize={"plant.scale": np.array([0.5, 1.5]), "plant.seed": np.array([10, 12])})
    assert data_equivalence(as_arrays.reset(seed=1)[1], a, exact=True)  # numpy ranges, numpy scalars: the same
    assert data_equivalence(a, b, exact=True) and a["plant.scale"] != c["plant.scale"]
    assert a["friction_scale"] == a["plant.scale"] and a["friction_seed"] == a["plant.seed"] in (10, 11, 12)
    plain = XYTableEnv(s)  # nothing drawn: the scenario's own friction every episode
    _, info = plain.reset(seed=1)
    assert (info["friction_scale"], info["friction_seed"]) == (1.0, 0) and not any(k.startswith("plant.") for k in info)
    assert XYTableEnv("square").episode.base.duration == 1.0 and XYTableEnv("square").episode.path.name == "square"
    assert XYTableVectorEnv(2, scenario="steps").episode.base.duration == 1.0


def test_the_old_keywords_warn_naming_their_replacements_and_the_new_form_does_not():
    with pytest.warns(DeprecationWarning) as record:
        XYTableEnv(duration_s=0.02, sensors="encoder", friction_scale_range=(0.9, 1.1))
    (w,) = record
    text = str(w.message)
    assert w.filename == __file__  # the warning points at the caller's line
    for said in ("duration_s -> ", "sensors -> ", "controller.sensors", "friction_scale_range -> ", "'plant.scale'"):
        assert said in text, text
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        XYTableEnv(_twin(duration_s=0.02), randomize={"plant.scale": (0.9, 1.1)}, action_repeat=2)
        XYTableEnv("circle", action_repeat=2)  # a path name and the env's own settings: the new form
        XYTableVectorEnv(2, scenario=_twin(duration_s=0.02), randomize=SEEDS, dtype="float32")
    with pytest.warns(DeprecationWarning, match="XYTableVectorEnv: the run's keywords plant, duration_s"):
        XYTableVectorEnv(2, plant="analytic", duration_s=0.02)


def test_gym_make_takes_both_kinds_of_keyword():
    old = {"duration_s": 0.02, "friction_scale_range": (0.8, 1.2), "plant": "analytic", "action_repeat": 2}
    with pytest.warns(DeprecationWarning):
        a = gymnasium.make(ENV_ID, **old)
    new = {"scenario": _twin(duration_s=0.02), "randomize": {"plant.scale": (0.8, 1.2), **SEEDS}, "action_repeat": 2}
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        b = gymnasium.make(ENV_ID, **new)
        c = gymnasium.make(ENV_ID, scenario="steps", action_repeat=4)
    assert isinstance(b.unwrapped, XYTableEnv) and c.unwrapped.episode.path.name == "steps"
    _same_episodes(a, b, seeds=(0,), steps=30)
    with pytest.warns(DeprecationWarning):
        vec_old = gymnasium.make_vec(ENV_ID, 2, vectorization_mode="vector_entry_point", duration_s=0.02)
    vec_new = gymnasium.make_vec(ENV_ID, 2, vectorization_mode="vector_entry_point", scenario=_twin(duration_s=0.02))
    assert isinstance(vec_new.unwrapped, XYTableVectorEnv) and vec_old.unwrapped.episode.n_samples == 80
    for env in (a, b, c, vec_old, vec_new):
        env.close()


@pytest.mark.parametrize(
    ("randomize", "message"),
    [
        (
            {"plant.friction_scale": (0.8, 1.2)},
            r"randomize\['plant.friction_scale'\]: unknown key; did you mean plant.scale\?",
        ),
        ({"zzz": (0, 1)}, r"randomize\['zzz'\]: unknown key; the keys drawn per episode are plant.scale, "),
        (
            {"path.radius_m": (0.05, 0.1)},
            r"randomize\['path.radius_m'\]: not drawn per episode .*set it in the Scenario",
        ),
        ({"plant.drift_shape": ("exp", "ramp")}, r"randomize\['plant.drift_shape'\]: not drawn per episode"),
        ({3: (0, 1)}, "randomize keys are dotted scenario keys"),
        ([("plant.scale", (0.8, 1.2))], "randomize must be a dict"),
        ({"plant.scale": 1.1}, r"randomize\['plant.scale'\] must be a \(lo, hi\) range, got 1.1 \(a fixed value goes"),
        ({"plant.scale": (0.8, 1.0, 1.2)}, r"randomize\['plant.scale'\] must be a \(lo, hi\) range, got \(0.8"),
        ({"plant.scale": "0.8,1.2"}, r"randomize\['plant.scale'\] must be a \(lo, hi\) range, got '0.8,1.2'"),
        ({"plant.scale": (1.2, 0.8)}, r"randomize\['plant.scale'\] must be \(lo, hi\) with lo <= hi, got \(1.2, 0.8\)"),
        ({"plant.scale": (0.8, float("nan"))}, r"randomize\['plant.scale'\] hi must be a finite number, got nan"),
        ({"plant.scale": (True, 2.0)}, r"randomize\['plant.scale'\] lo must be a finite number, got True"),
        ({"plant.seed": (0.5, 3)}, r"randomize\['plant.seed'\] lo must be an integer, got 0.5"),
        ({"plant.seed": (-1, 3)}, r"randomize\['plant.seed'\] -1: .*seed must be a non-negative integer"),
        ({"plant.scale": (38.0, 39.0)}, r"randomize\['plant.scale'\] 39: .*never break away"),
        ({"plant.spread_pct": (0.0, 40.0)}, r"randomize\['plant.spread_pct'\] 40: .*must be in \[0, 30\]"),
        ({"plant.drift_pct": (-120.0, 0.0)}, r"randomize\['plant.drift_pct'\] -120: .*above -100"),
    ],
)
def test_a_bad_randomisation_is_refused_naming_its_key(randomize, message):
    for make in (
        lambda: XYTableEnv(_twin(duration_s=0.02), randomize=randomize),
        lambda: XYTableVectorEnv(2, scenario=_twin(duration_s=0.02), randomize=randomize),
    ):
        with pytest.raises(xytable.InputError, match=message):
            make()


def test_drift_on_mujocos_own_friction_is_refused_at_its_range_not_at_a_reset():
    s = Scenario.from_names("circle", duration_s=0.02, friction="frictionloss", metrics=False)
    with pytest.raises(xytable.InputError, match=r"randomize\['plant.drift_pct'\] 5: .*MuJoCo computes"):
        XYTableEnv(s, randomize={"plant.drift_pct": (1.0, 5.0)})


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: XYTableEnv(3), "scenario must be a path name or an xytable.Scenario, got int"),
        (
            lambda: XYTableEnv(_twin(duration_s=0.02), duration_s=0.5),
            "duration_s is a setting of the run: give it in the Scenario",
        ),
        (lambda: XYTableEnv(duration_s=0.5, randomize=SEEDS), "randomize= and the deprecated duration_s do not mix"),
        (lambda: XYTableEnv("steps", path="square"), "the path is given twice"),
        (lambda: XYTableEnv(spiral=1), "unknown argument 'spiral' of XYTableEnv: it takes scenario, randomize"),
        (
            lambda: XYTableEnv(_twin(duration_s=0.02).replace(**{"run.repeats": 3})),
            "run.repeats 3: an episode is one run",
        ),
        (lambda: XYTableEnv("circle", reward="g"), "unknown reward 'g': choose one of contour, ideal"),
        (lambda: XYTableEnv("circle", reward=RewardKind("g", "mine")), "unknown reward"),
        (
            lambda: XYTableVectorEnv(2, scenario=Scenario.from_names("circle", duration_s=0.02, metrics=False)),
            "plant.model 'mujoco': the batched environment runs the twins (analytic, compliant-analytic)",
        ),
        (
            lambda: XYTableVectorEnv(2, scenario=_twin(duration_s=0.02).replace(**{"plant.model": "compliant"})),
            "plant.model 'compliant': the batched environment runs the twins (analytic, compliant-analytic): "
            "Scenario.from_names(..., plant='compliant-analytic')",
        ),
        (lambda: XYTableVectorEnv(2, scenario="circle", render_size=(48, 64)), "unknown argument 'render_size'"),
    ],
)
def test_bad_env_arguments_of_the_new_form_are_refused_by_name(make, message):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        with pytest.raises(xytable.InputError, match=re.escape(message)):
            make()


def test_a_scenario_error_names_its_key_and_a_scenario_may_bring_its_own_plant():
    with pytest.raises(xytable.InputError, match=r"run.duration_s must be a finite number, got nan"):
        XYTableEnv(Scenario.from_names("circle", duration_s=float("nan"), metrics=False))
    from xytable.engine.plants import make_plant

    twin = make_plant("analytic", Params())
    env = XYTableEnv(Scenario.from_names("circle", plant=twin, duration_s=0.02, metrics=False))
    assert env.episode.plant is twin and env.episode.base.metrics is False
    long = Scenario.from_names("circle")  # with metrics: the env steps it without them, for its whole duration
    assert XYTableEnv(long.replace(**{"plant.model": "analytic"})).episode.n_samples == round(long.duration / 250e-6)


def test_the_reward_kinds_are_declared_records_and_the_ideal_one_needs_the_ideal_loop():
    assert [k.name for k in REWARDS.values()] == ["contour", "ideal"]
    assert reward_kind("ideal").needs_ideal_loop and not reward_kind("contour").needs_ideal_loop
    assert reward_kind(REWARDS["ideal"]) is REWARDS["ideal"]
    by_name = XYTableEnv(_twin(duration_s=0.02), reward="ideal")
    by_kind = XYTableEnv(_twin(duration_s=0.02), reward=REWARDS["ideal"])
    assert by_name.episode.ideal is not None and np.array_equal(by_name.episode.ideal, by_kind.episode.ideal)
    assert XYTableEnv(_twin(duration_s=0.02)).episode.ideal is None
    envs = Path(xytable.__file__).parent / "envs"
    compared = re.compile(r'== "(paper|encoder|ideal|measured|observer|kalman)"')
    assert [p.name for p in envs.glob("*.py") if compared.search(p.read_text())] == []


def test_the_env_only_arguments_are_the_settings_with_their_defaults():
    """The serial env's signature and the batched env's keywords both take EnvSettings', with its defaults."""
    params = inspect.signature(XYTableEnv.__init__).parameters
    defaults = EnvSettings()
    for name in NAMES:
        given = params[name].default
        assert EnvSettings(**{name: given}) == defaults, name
    assert set(NAMES) <= set(params) and set(params) - set(NAMES) == {
        "self",
        "scenario",
        "randomize",
        "render_mode",
        "render_size",
        "deprecated",
    }
    vec = XYTableVectorEnv(2, scenario=_twin(duration_s=0.02), **{n: getattr(defaults, n) for n in NAMES})
    assert vec.episode.settings == defaults

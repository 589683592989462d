"""One Scenario for the API, the CLI, scenario files and sweeps; capabilities declared on the laws."""

import dataclasses
import math
import pathlib
import re

import numpy as np
import pandas as pd
import pytest

import xytable
from xytable.batch import run_batch
from xytable.cli import build_parser, main
from xytable.cli.run import scenario_of
from xytable.control.compensators import COMPENSATORS
from xytable.physics.params import Params
from xytable.sim.scenario import Scenario, ScenarioError
from xytable.sim.scenario_keys import KEYS

PACKAGE = pathlib.Path(xytable.__file__).parent

FILE = """\
[path]
name = "circle"
radius_m = 0.05
frequency_hz = 0.8

[plant]
model = "analytic"
friction = "lugre"
scale = 1.1

[controller]
kp_per_s = 8.0
kv_rad_s = 50.0

[controller_y]
kp_per_s = 7.5

[compensator]
name = "feedforward+dob"

[run]
duration_s = 5.5
"""
ARGV = [
    "circle",
    "--radius",
    "0.05",
    "--frequency",
    "0.8",
    "--plant",
    "analytic",
    "--friction",
    "lugre",
    "--friction-scale",
    "1.1",
    "--kp",
    "8",
    "--kv",
    "50",
    "--kp-y",
    "7.5",
    "--compensator",
    "feedforward+dob",
    "--duration",
    "5.5",
]


def _keywords() -> Scenario:
    params = Params().with_changes(controller={"kp_per_s": 8.0, "kv_rad_s": 50.0}, controller_y={"kp_per_s": 7.5})
    return Scenario.from_names(
        "circle",
        compensator="feedforward+dob",
        friction="lugre",
        plant="analytic",
        params=params,
        variation=xytable.Variation(scale=1.1),
        duration_s=5.5,
        radius_m=0.05,
        frequency_hz=0.8,
    )


def test_keywords_a_file_and_the_command_line_are_one_scenario_and_one_trace(tmp_path):
    (tmp_path / "s.toml").write_text(FILE)
    by_keywords = _keywords()
    by_file = Scenario.from_toml((tmp_path / "s.toml").read_text(), file="s.toml")
    by_cli = scenario_of(build_parser().parse_args(["run", *ARGV, "--out", str(tmp_path / "o")]))
    assert by_keywords.digest() == by_file.digest() == by_cli.digest()
    assert main(["run", *ARGV, "--out", str(tmp_path / "o"), "--quiet"]) == 0
    written = np.load(tmp_path / "o" / "trace.npz")
    for s in (by_keywords, by_file, by_cli):
        trace = xytable.run(s).trace
        for name in ("pos_m", "vel_meas_m_s", "u_c_n", "friction_n"):
            assert trace.as_dict()[name].tobytes() == written[name].tobytes(), name
    # the file the run records is the same scenario again
    again = Scenario.from_toml((tmp_path / "o" / "scenario.toml").read_text())
    assert again.digest() == by_file.digest()


def test_a_sweep_is_a_grid_of_replace_and_equals_the_command_line_sweep(tmp_path):
    base = Scenario.from_toml(FILE)
    grid = [base.replace(**{"path.radius_m": r, "compensator.name": c}) for r in (0.02, 0.05) for c in ("none", "nn")]
    ours = [r.metrics["circular_deviation_m"] for r in run_batch(grid, workers=1)]
    spec = tmp_path / "s.toml"
    spec.write_text(FILE + '\n[sweep]\n"path.radius_m" = [0.02, 0.05]\n"compensator.name" = ["none", "nn"]\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--quiet", "--workers", "1"]) == 0
    table = pd.read_csv(tmp_path / "o" / "results.csv")
    assert table["circular_deviation_m"].tolist() == ours  # the same runs, float for float
    assert len({s.digest() for s in grid}) == 4


def test_replace_checks_the_whole_and_names_the_key():
    s = Scenario()
    with pytest.raises(ScenarioError, match=r"path.radius_m: the circle reference reaches 0.3"):
        s.replace(**{"path.radius_m": 0.3})
    with pytest.raises(ScenarioError, match=r"path.side_m does not apply to the circle path"):
        s.replace(**{"path.side_m": 0.1})
    with pytest.raises(ScenarioError, match=r"controller: the servo loop of X is unstable"):
        s.replace(**{"controller.kv_rad_s": 5000.0})
    with pytest.raises(ScenarioError, match=r"unknown key; did you mean path.radius_m"):
        s.replace(**{"path.radius": 0.1})
    square = s.replace(**{"path.name": "square", "path.side_m": 0.05})  # a new path starts from its defaults
    assert square.path.side_m == 0.05 and square.replace(**{"path.feed_m_s": 0.1}).path.feed_m_s == 0.1


def test_the_plants_friction_has_one_source():
    """Params.friction is Karnopp's levels: with another law it is refused, not silently ignored."""
    p = Params(friction=dataclasses.replace(Params().friction, static_pos_n=4.5))
    assert Scenario.from_names(params=p).friction[0].params.static_pos_n == 4.5
    with pytest.raises(ValueError, match=r"params.friction sets Karnopp's levels, but the plant's friction is 'lugre'"):
        Scenario.from_names(params=p, friction="lugre")


def test_a_run_option_is_one_key_and_its_check():
    """--repeats is one Key; the CLI, the file and replace all come from it."""
    key = KEYS["run.repeats"]
    assert key.option == "repeats" and key.set is not None
    parser = build_parser()
    cli = scenario_of(parser.parse_args(["run", "circle", "--repeats", "3"]))
    assert cli.repeats == 3 == Scenario.from_toml("[run]\nrepeats = 3\n").repeats
    assert Scenario().replace(**{"run.repeats": 3}).repeats == 3 == Scenario.from_names(repeats=3).repeats
    for bad in (0, 1001):
        with pytest.raises(ValueError, match=f"repeats must be .*, got {bad}"):
            Scenario().replace(**{"run.repeats": bad})
    # every key with an option is on the run command, stored under the key, and readable back
    actions = {a.dest: a for a in parser._subparsers._group_actions[0].choices["run"]._actions}
    for dotted, k in KEYS.items():
        if k.option is not None and dotted != "path.name":
            assert dotted in actions and f"--{k.option}" in actions[dotted].option_strings, dotted


def test_no_name_is_matched_where_a_capability_is_declared():
    pattern = re.compile(r'== "(nn|nn-online|model|circle|steps|fast|python|karnopp|lugre)"')
    hits = [
        f"{p.relative_to(PACKAGE)}:{n}"
        for p in PACKAGE.rglob("*.py")
        for n, line in enumerate(p.read_text().splitlines(), 1)
        if pattern.search(line)
    ]
    assert hits == []
    sums = [str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py") if 'split("+")' in p.read_text()]
    assert sums == ["control/compose.py"]  # the one module that composes reads a+b
    oracles = [c.name for c in COMPENSATORS if c.oracle]
    assert oracles == ["model"] and {c.name for c in COMPENSATORS if c.takes_nominal} >= {"model", "feedforward"}


def test_a_scenario_pickles_and_is_checked_again_where_it_lands():
    import pickle

    s = _keywords()
    back = pickle.loads(pickle.dumps(s))
    assert back == s and back.digest() == s.digest()


@dataclasses.dataclass(frozen=True)
class SmoothParams:
    spare: float = 7.0  # packed after the level: the default pack would put the level at word 1
    level_n: float = 3.0


def _smooth_force(ctx, p, s, v, f_applied, x, mass_kg, dt_s):
    return ctx[p] * math.tanh(v / 1e-3)


def _level_first(params):
    return [params.level_n, params.spare]


def test_a_law_that_packs_its_own_words_declares_where_its_levels_are():
    from xytable.core.law import FrictionLaw

    with pytest.raises(ValueError, match="packs its own words: declare level_offsets"):
        FrictionLaw(name="smooth", kernel=_smooth_force, params=SmoothParams(), pack=_level_first, levels=("level_n",))
    law = FrictionLaw(
        name="smooth",
        kernel=_smooth_force,
        params=SmoothParams(),
        pack=_level_first,
        levels=("level_n",),
        level_offsets=(0,),
    )
    warm = xytable.Variation(drift_pct=-50.0, drift_tau_s=1.0, drift_t0_s=1e6)  # fully warm: half the level
    r = xytable.run(
        "circle", friction=law, variation=warm, plant="analytic", engine="python", duration_s=1.0, metrics=False
    )
    tr = r.trace
    expected = 0.5 * 3.0 * np.tanh(tr.vel / 1e-3)
    assert np.allclose(tr.friction[1:], expected[1:], rtol=1e-9, atol=1e-9)


def test_objects_the_file_cannot_name_change_the_digest_and_are_not_written_as_another_run():
    from xytable.engine.plants import make_plant

    by_name = Scenario.from_names(compensator="model", plant="analytic", duration_s=5.5)
    oracle_object = Scenario.from_names(compensator=COMPENSATORS.get("model"), plant="analytic", duration_s=5.5)
    assert by_name.digest() != oracle_object.digest()
    with pytest.raises(ValueError, match="cannot describe the compensator 'model' given as an object"):
        oracle_object.to_toml()
    other = make_plant("analytic", Params().with_changes(controller={"kp_per_s": 20.0}))
    assert Scenario.from_names(plant=other, duration_s=5.5).params.controller.kp_per_s == 20.0  # its own params
    with pytest.raises(ScenarioError, match="the plant object was made with other params"):
        Scenario.from_names(plant=other, params=Params(), duration_s=5.5)
    per_axis = Scenario.from_names(compensator=("nn", "dob"), plant="analytic", duration_s=5.5)
    assert Scenario.from_toml(per_axis.to_toml()).digest() == per_axis.digest()


def test_an_option_over_a_file_replaces_what_it_overrides(tmp_path):
    recorded = Scenario.from_toml(FILE.replace('name = "feedforward+dob"', 'name = "nn"')).to_toml()
    (tmp_path / "d.toml").write_text(recorded)  # a complete file: frequency, per-axis gains, LuGre
    args = build_parser().parse_args(
        ["run", "--config", str(tmp_path / "d.toml"), "--feed", "0.2", "--kp", "7", "--friction", "karnopp"]
    )
    s = scenario_of(args)
    assert s.path.frequency_hz == pytest.approx(0.2 / (2 * math.pi * 0.05))
    assert [c.kp_per_s for c in s.params.axis_controllers] == [7.0, 7.0]
    assert [law.name for law in s.friction] == ["karnopp", "karnopp"]
    changed = recorded.replace(load_weights_digest(), "0123456789ab")
    with pytest.raises(ScenarioError, match="recorded 0123456789ab, but the run's file now gives"):
        Scenario.from_toml(changed, file="d.toml")


def load_weights_digest():
    from xytable.control.nn_weights import load_weights

    return load_weights().digest


def test_what_spans_the_run_is_refused_when_the_scenario_is_made():
    with pytest.raises(ScenarioError, match="could never break away"):
        Scenario().replace(**{"plant.drift_pct": 5000.0, "plant.drift_t0_s": 1e5})
    with pytest.raises(ScenarioError, match="repeats draw the start phase themselves"):
        Scenario().replace(**{"path.start_phase": 0.3, "run.repeats": 4})
    with pytest.raises(ScenarioError, match=r"run\.max_samples"):
        Scenario().replace(**{"run.max_samples": 3})
    with pytest.raises(ScenarioError, match=r"path.frequency_hz: the circle path repeats every"):
        Scenario().replace(**{"path.frequency_hz": 201.0})
    with pytest.raises(TypeError, match="compensator must be an \\(X, Y\\) pair"):
        Scenario(compensator="nn")
    with pytest.raises(TypeError, match="must be a plant's name or a plant object"):
        Scenario.from_names(plant=3)

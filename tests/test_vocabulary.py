"""One vocabulary for a run: Scenario.from_names (and so run and Simulation) takes the scenario file's dotted
keys, with the short aliases KEYS declares, and the package root lists its exports once."""

import subprocess
import sys

import pytest

import xytable
from xytable import Params, Scenario
from xytable.sim.scenario_checks import ScenarioError
from xytable.sim.scenario_keys import ALIASES, KEYS
from xytable.sim.scenario_names import names_table

# Today's flat keywords and their dotted keys: the pairs every caller of from_names used before the keys.
FLAT = {
    "radius_m": ("path.radius_m", 0.05),
    "frequency_hz": ("path.frequency_hz", 0.7),
    "clockwise": ("path.clockwise", True),
    "compensator": ("compensator.name", "nn+dob"),
    "friction": ("plant.friction", "lugre"),
    "plant": ("plant.model", "analytic"),
    "duration_s": ("run.duration_s", 3.5),
    "engine": ("run.engine", "python"),
    "max_samples": ("run.max_samples", 50_000),
    "repeats": ("run.repeats", 3),
    "seed": ("run.seed", 7),
}


def test_every_flat_keyword_is_an_alias_that_keys_declare():
    assert {name: key for name, (key, _) in FLAT.items()} == {a: ALIASES[a] for a in FLAT}
    assert all(KEYS[key].alias == alias for alias, key in ALIASES.items())


@pytest.mark.parametrize("path", ["circle", "square"])
def test_the_dotted_keys_and_their_aliases_build_the_same_scenario(path):
    given = {a: v for a, (k, v) in FLAT.items() if not k.startswith("path.") or path == "circle"}
    if path == "square":
        given["side_m"] = 0.04
    by_alias = Scenario.from_names(path, metrics=False, **given)
    by_key = Scenario.from_names(path, metrics=False, **{ALIASES[a]: v for a, v in given.items()})
    assert by_alias == by_key and by_alias.digest() == by_key.digest()
    assert by_alias.path.name == path and by_alias.compensator == ("nn+dob", "nn+dob") and by_alias.repeats == 3


def test_a_servo_key_equals_the_params_object():
    p = Params().with_changes(controller={"kv_rad_s": 60.0, "sensors": "encoder"})
    by_key = Scenario.from_names("circle", **{"controller.kv_rad_s": 60.0, "controller.sensors": "encoder"})
    assert by_key == Scenario.from_names("circle", params=p)


@pytest.mark.parametrize(
    ("names", "message"),
    [
        ({"radius_m": 0.05, "path.radius_m": 0.06}, r"path.radius_m: given twice: as path.radius_m and as its alias"),
        ({"radus_m": 0.05}, r"radus_m: unknown key; did you mean radius_m\?"),
        ({"controller.kv": 60.0}, r"controller.kv: unknown key; did you mean controller.kv_rad_s\?"),
        ({"path.name": "square"}, r"path.name: the path is from_names' first argument"),
        ({"side_m": 0.05}, r"path.side_m does not apply to the circle path \(it is for square"),
        ({"run.duration_s": "long"}, r"run.duration_s must be a finite number, got 'long'"),
    ],
    ids=["twice", "alias-typo", "key-typo", "path-name", "other-path", "type"],
)
def test_a_bad_name_is_refused_by_its_key(names, message):
    with pytest.raises(ScenarioError, match=message):
        Scenario.from_names("circle", **names)


def test_run_and_simulation_take_the_dotted_keys_too():
    a = xytable.run("circle", plant="analytic", duration_s=0.2, metrics=False)
    b = xytable.run("circle", **{"plant.model": "analytic", "run.duration_s": 0.2}, metrics=False)
    assert (a.trace.pos_m == b.trace.pos_m).all()
    with xytable.Simulation("circle", **{"plant.model": "analytic", "run.duration_s": 0.01}) as sim:
        assert sim.n_samples == 40 and sim.step_samples(10).sample == 9


def test_the_keys_table_names_every_settable_key_and_its_alias():
    table = names_table()
    for name, key in KEYS.items():
        assert (f"| `{name}` |" in table) == (key.set is not None)
    assert "| `path.radius_m` | `radius_m` | float |" in table


def test_the_package_root_lists_its_exports_once():
    """The TYPE_CHECKING block is the list: __all__ is read from it, and every name imports."""
    with open(xytable.__file__) as f:
        source = f.read()
    assert source.count('"Scenario"') == 0 and "_EXPORTS = {" not in source  # no second list
    assert "Scenario" in xytable.__all__ and "Sensor" in xytable.__all__ and len(xytable.__all__) == 30
    code = "import xytable; [getattr(xytable, n) for n in xytable.__all__]; print(len(xytable.__all__))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "30", out.stderr

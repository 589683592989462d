"""The scenario file's layout: its ``schema_version`` (written, absent read as 1, any other refused), and its JSON
Schema, generated from the keys, checked in as docs/scenario.schema.json, which the shipped files and every
``--dump-config`` validate against."""

import json
import tomllib
from pathlib import Path

import jsonschema
import pytest

from xytable.cli import main
from xytable.core.validate import InputError
from xytable.sim.scenario import Scenario
from xytable.sim.scenario_file import SCENARIO_SCHEMA_VERSION, values_of_toml
from xytable.sim.scenario_keys import KEYS
from xytable.sim.scenario_schema import scenario_schema, schema_text

ROOT = Path(__file__).resolve().parent.parent
PUBLISHED = ROOT / "docs" / "scenario.schema.json"
SHIPPED = sorted(p for d in ("docs", "examples", "xytable") for p in (ROOT / d).rglob("*.toml"))


@pytest.fixture(scope="module")
def validator():
    schema = json.loads(PUBLISHED.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_the_published_schema_is_the_generated_one():
    assert PUBLISHED.read_text() == schema_text(), (
        "run: python -m xytable.sim.scenario_schema docs/scenario.schema.json"
    )
    assert list(scenario_schema()["$defs"]) == list(KEYS)  # every key, in the file's order


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: str(p.relative_to(ROOT)))
def test_the_shipped_scenario_files_validate(validator, path):
    validator.validate(tomllib.loads(path.read_text()))


DUMPS = [
    ["circle"],
    [
        "square",
        "--compensator",
        "nn",
        "--friction-x",
        "lugre",
        "--friction-param-y",
        "static_neg_n=3.0",
        "--kp-y",
        "7",
        "--drift-pct",
        "-10",
        "--sensors",
        "encoder",
        "--velocity-estimator",
        "kalman",
        "--format",
        "npz,csv",
    ],
]


@pytest.mark.parametrize("argv", DUMPS, ids=["defaults", "many keys"])
def test_a_dumped_config_validates_and_states_its_layout(validator, argv, capsys):
    assert main(["run", *argv, "--dump-config"]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"schema_version = {SCENARIO_SCHEMA_VERSION}\n")
    validator.validate(tomllib.loads(text))


@pytest.mark.parametrize(
    "text",
    [
        'schema_version = 2\n[path]\nname = "circle"\n',
        "[path]\nradius = 0.1\n",
        '[path]\nname = "spiral"\n',
        '[controller]\nkp_per_s = "6"\n',
        '[outputs]\nformat = ["npz", "hdf5"]\n',
        '[sweep]\n"path.radius_m" = []\n',
    ],
)
def test_the_schema_refuses_what_the_reader_refuses(validator, text):
    assert not validator.is_valid(tomllib.loads(text))


def test_a_file_without_a_schema_version_is_of_1_and_another_is_refused(tmp_path, capsys):
    assert values_of_toml('[path]\nname = "steps"\n') == values_of_toml('schema_version = 1\n[path]\nname = "steps"\n')
    assert values_of_toml('schema_version = 1\n[sweep]\n"path.radius_m" = [0.1]\n', extra=("sweep",)) == {}
    for value, shown in (("2", "2"), ("true", "true"), ('"1"', "'1'")):
        with pytest.raises(
            InputError,
            match=rf"s\.toml:1: schema_version: {shown} is not supported: this xytable "
            "reads schema_version 1",
        ):
            Scenario.from_toml(f'schema_version = {value}\n[path]\nname = "steps"\n', file="s.toml")
    (tmp_path / "s.toml").write_text('[path]\nname = "steps"\n\nschema_version = 3\n')  # inside [path]: a key
    assert main(["run", "--config", str(tmp_path / "s.toml"), "--dump-config"]) == 2
    assert "path.schema_version: unknown key" in capsys.readouterr().err
    (tmp_path / "s.toml").write_text('schema_version = 3\n[path]\nname = "steps"\n')
    assert main(["run", "--config", str(tmp_path / "s.toml"), "--dump-config"]) == 2
    assert "s.toml:1: schema_version: 3 is not supported" in capsys.readouterr().err

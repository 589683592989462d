"""Laws of the user's own by name: by reference (``module:NAME``, ``file.py:NAME``) and as installed plugins
(entry points), on both engines, in scenario files and in a sweep; and what is refused, by name.

The plugin is ``tests/plugins/xytable_demo_plugin.py``; it is installed for a subprocess by a ``dist-info``
directory on its ``PYTHONPATH`` (what ``pip install`` leaves), since a process loads its plugins once.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import xytable
from xytable.cli import main

PLUGINS = Path(__file__).parent / "plugins"
FILE = PLUGINS / "xytable_demo_plugin.py"
ENTRY_POINTS = """\
[xytable.compensators]
demo-coulomb = xytable_demo_plugin:DEMO_COULOMB
broken = xytable_broken_plugin:LAW

[xytable.friction]
demo-coulomb-viscous = xytable_demo_plugin:DEMO_FRICTION

[xytable.paths]
demo-circle = xytable_demo_plugin:DemoCircle

[xytable.sensors]
demo-adc16 = xytable_demo_plugin:DEMO_ADC16

[xytable.estimators]
demo-alpha-beta = xytable_demo_plugin:DEMO_ALPHA_BETA
"""


@pytest.fixture
def installed(tmp_path):
    """An environment in which the demo plugin (and a broken one) is installed."""
    site = tmp_path / "site"
    info = site / "xytable_demo_plugin-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: xytable-demo-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    path = os.pathsep.join([str(site), str(PLUGINS), os.environ.get("PYTHONPATH", "")])
    return {**os.environ, "PYTHONPATH": path}


def _cli(argv, env, cwd):
    return subprocess.run(
        [sys.executable, "-m", "xytable.cli", *argv], env=env, cwd=cwd, capture_output=True, text=True, timeout=600
    )


@pytest.mark.parametrize("ref", [f"{FILE}:DEMO_COULOMB", "xytable_demo_plugin:DEMO_COULOMB"], ids=["file", "module"])
def test_a_law_by_reference_runs_on_both_engines_bit_for_bit(ref, monkeypatch):
    monkeypatch.syspath_prepend(str(PLUGINS))
    friction = ref.replace("DEMO_COULOMB", "DEMO_FRICTION")
    a, b = (
        xytable.run("circle", compensator=ref, friction=friction, engine=e, duration_s=1.0, metrics=False)
        for e in ("python", "fast")
    )
    assert b.engine == "fast" and np.array_equal(a.trace.pos, b.trace.pos)
    assert np.any(a.trace.u_c != 0) and np.any(a.trace.friction != 0)  # the user's law ran, and the plant's
    none = xytable.run("circle", friction=friction, duration_s=1.0, metrics=False)
    assert not np.array_equal(none.trace.pos, a.trace.pos)


def test_a_scenario_file_names_the_law_by_its_reference_and_reads_it_back():
    ref = f"{FILE}:DEMO_COULOMB"
    s = xytable.Scenario.from_names("circle", compensator=ref, friction=f"{FILE}:DEMO_FRICTION", duration_s=6.0)
    text = s.to_toml()
    assert f'name = "{ref}"' in text and f'friction = "{FILE}:DEMO_FRICTION"' in text
    back = xytable.Scenario.from_toml(text)
    assert back.digest() == s.digest() and back.compensator == (ref, ref)


def test_a_law_from_a_file_pickles_to_a_process_that_never_loaded_it(tmp_path):
    """What a spawned sweep worker or a Ray worker gets: the law's reference and parameters, the file loaded
    there again."""
    import pickle

    from xytable.control.compensators import COMPENSATORS

    law = COMPENSATORS.get(f"{FILE}:DEMO_COULOMB").with_params(level_n=3.0)
    (tmp_path / "law.pkl").write_bytes(pickle.dumps(law))
    code = "import pickle, sys; law = pickle.loads(open(sys.argv[1], 'rb').read()); print(law.name, law.params)"
    out = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "law.pkl")], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == f"{FILE}:DEMO_COULOMB Coulomb(level_n=3.0)"


def test_an_edit_of_the_users_law_is_another_run_for_the_cache(tmp_path):
    copy = tmp_path / "mine.py"
    copy.write_text(FILE.read_text())
    first = xytable.Scenario.from_names("circle", compensator=f"{copy}:DEMO_COULOMB").digest()
    assert first != xytable.Scenario.from_names("circle").digest()
    edited = tmp_path / "edited"
    edited.mkdir()
    (edited / "mine.py").write_text(FILE.read_text().replace("level_n: float = 2.0", "level_n: float = 2.5"))
    assert xytable.Scenario.from_names("circle", compensator=f"{edited / 'mine.py'}:DEMO_COULOMB").digest() != first


@pytest.mark.parametrize(
    ("argv", "recorded"),
    [
        (
            ["demo-circle", "--compensator", "demo-coulomb", "--friction", "demo-coulomb-viscous"],
            'name = "demo-circle"',
        ),
        (["circle", "--sensors", "demo-adc16", "--velocity-estimator", "demo-alpha-beta"], 'sensors = "demo-adc16"'),
    ],
    ids=["laws-and-path", "sensor-and-estimator"],
)
def test_installed_plugins_run_by_name_on_both_engines(installed, tmp_path, argv, recorded):
    metrics = []
    for engine in ("python", "fast"):
        out = tmp_path / engine
        run = ["run", *argv, "--engine", engine, "--duration", "6", "--out", str(out), "--quiet"]
        r = _cli(run, installed, tmp_path)
        assert r.returncode == 0, r.stderr
        metrics.append(json.loads((out / "metrics.json").read_text()))
        assert recorded in (out / "scenario.toml").read_text()
    assert metrics[0]["circular_deviation_m"] == metrics[1]["circular_deviation_m"]


def test_a_sweep_runs_plugins_and_references_side_by_side(installed, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(
        f'path.name = "circle"\nplant.friction = "demo-coulomb-viscous"\nrun.duration_s = 5.5\n'
        f'[sweep]\n"compensator.name" = ["none", "demo-coulomb", "{FILE}:DEMO_COULOMB"]\n'
    )
    r = _cli(["sweep", str(spec), "--out", str(tmp_path / "out"), "--quiet"], installed, tmp_path)
    assert r.returncode == 0 and "0 failed" in r.stdout, r.stdout + r.stderr
    import pandas as pd

    table = pd.read_parquet(tmp_path / "out" / "results.parquet")
    g = dict(zip(table["compensator.name"], table["circular_deviation_m"], strict=True))
    assert g["demo-coulomb"] == g[f"{FILE}:DEMO_COULOMB"] != g["none"]  # one law, by either name


def test_a_broken_plugin_is_named_and_the_others_work(installed, tmp_path):
    r = _cli(["run", "circle", "--compensator", "broken", "--out", str(tmp_path / "b")], installed, tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert (
        "compensator plugin 'broken' failed to load: importing xytable_broken_plugin:LAW raised RuntimeError: "
        "this plugin is broken on purpose"
    ) in r.stderr
    assert not (tmp_path / "b").exists()
    ok = _cli(
        ["run", "circle", "--compensator", "demo-coulomb", "--duration", "6", "--out", str(tmp_path / "o"), "--quiet"],
        installed,
        tmp_path,
    )
    assert ok.returncode == 0, ok.stderr


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("nosuch_module:LAW", "compensator 'nosuch_module:LAW': importing nosuch_module raised ModuleNotFoundError"),
        (f"{FILE}:NOPE", f"{FILE} has no 'NOPE'"),
        (f"{FILE}:NOT_A_LAW", "is an int, not a compensator law (xytable.CompensatorLaw)"),
        (f"{FILE}:DEMO_FRICTION", "is a FrictionLaw, not a compensator law"),
        ("missing.py:LAW", "compensator 'missing.py:LAW': no file 'missing.py' in "),
        (f"{PLUGINS / 'xytable_broken_plugin.py'}:LAW", "raised RuntimeError: this plugin is broken on purpose"),
    ],
)
def test_a_reference_that_is_not_a_law_is_refused_by_name(tmp_path, capsys, value, message):
    assert main(["run", "circle", "--compensator", value, "--out", str(tmp_path / "o")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_friction_reference_of_the_wrong_kind_is_refused(tmp_path, capsys):
    assert main(["run", "circle", "--friction", f"{FILE}:DEMO_COULOMB", "--out", str(tmp_path / "o")]) == 2
    assert "is a CompensatorLaw, not a friction law (xytable.FrictionLaw)" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_sum_law_still_pickles():
    """A sum's kernel is made by exec (no module): pickling goes its own way, as before references."""
    import pickle

    from xytable.control.compensators import COMPENSATORS
    from xytable.control.compose import compose

    law = compose(COMPENSATORS.get("feedforward"), COMPENSATORS.get("dob"))
    assert pickle.loads(pickle.dumps(law)).name == law.name


def test_an_edited_file_is_loaded_again_and_keyed_by_what_runs(tmp_path):
    from xytable.control.compensators import COMPENSATORS

    mine = tmp_path / "mine.py"
    mine.write_text(FILE.read_text())
    ref = f"{mine}:DEMO_COULOMB"
    first = xytable.Scenario.from_names("circle", compensator=ref).digest()
    assert COMPENSATORS.get(ref).params.level_n == 2.0
    mine.write_text(FILE.read_text().replace("level_n: float = 2.0", "level_n: float = 2.5"))
    assert COMPENSATORS.get(ref).params.level_n == 2.5  # the edit runs, in this same process
    assert xytable.Scenario.from_names("circle", compensator=ref).digest() != first


def test_a_relative_reference_pickles_to_a_process_in_another_directory(tmp_path, monkeypatch):
    import pickle

    from xytable.control.compensators import COMPENSATORS

    (tmp_path / "here").mkdir()
    (tmp_path / "here" / "mine.py").write_text(FILE.read_text())
    monkeypatch.chdir(tmp_path / "here")
    blob = pickle.dumps(COMPENSATORS.get("mine.py:DEMO_COULOMB"))
    (tmp_path / "law.pkl").write_bytes(blob)
    code = "import pickle, sys; law = pickle.loads(open(sys.argv[1], 'rb').read()); print(law.name, law.params)"
    out = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "law.pkl")],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
        cwd="/",
    )
    assert out.stdout.strip() == "mine.py:DEMO_COULOMB Coulomb(level_n=2.0)"


@pytest.mark.parametrize(
    ("source", "message"),
    [
        ("def k(ctx, p, s):\n    return 0.0\n", "its kernel k takes 3 arguments, not the 4 a compensator kernel"),
        ("import sys\nsys.exit(3)\n", "raised SystemExit: 3"),
    ],
)
def test_a_law_that_would_fail_inside_a_run_is_refused_before_it(tmp_path, capsys, source, message):
    law = "\nfrom dataclasses import dataclass\nimport xytable\n@dataclass(frozen=True)\nclass P:\n    a: float = 1.0\n"
    law += "LAW = xytable.CompensatorLaw(name='bad', kernel=k, params=P(), reads=())\n"
    (tmp_path / "bad.py").write_text(source + (law if "def k" in source else ""))
    assert main(["run", "circle", "--compensator", f"{tmp_path / 'bad.py'}:LAW", "--out", str(tmp_path / "o")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_installed_plugins_do_not_count_as_the_compiled_engines_built_in_laws(installed, tmp_path):
    """Each law is compiled on its own: installed plugins, whatever numba makes of them, leave the built-in
    laws' runs on the compiled engine."""
    code = "import xytable; print(xytable.run('circle', duration_s=0.2, metrics=False).engine)"
    with_plugins = subprocess.run(
        [sys.executable, "-c", code], env=installed, capture_output=True, text=True, check=True, timeout=120
    )
    assert with_plugins.stdout.strip() == "fast"

"""The compiled engine's disk cache: keyed by what the compiled code is, safe across processes, never stale.

Every case runs the compiled engine against the Python engine, which reads
the code afresh each time: a stale build shows as a difference.  Fresh
processes share one empty cache directory, as users' processes share
``~/.cache/xytable``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from xytable.engine import codekey

# A process that runs each named law on both engines and prints, per law, whether the traces are bit-identical
# and the end position; laws come from LAWS (a list of (label, law)) defined by the case's own code.
RUNNER = """
import json, sys
import numpy as np
import xytable
out = {}
for label, law in LAWS:
    kw = dict(duration_s=0.6, metrics=False, **KW(law))
    a = xytable.run("circle", engine="fast", **kw).trace.pos_m
    b = xytable.run("circle", engine="python", **kw).trace.pos_m
    out[label] = [bool(np.array_equal(a, b)), float(a[-1, 0])]
print(json.dumps(out))
"""


@pytest.fixture
def law_cache(tmp_path: Path) -> Path:
    """An empty cache but for the step, copied from this process's: these cases are about the laws' entries,
    and a cold step costs each fresh process 12 s of CPU."""
    from xytable.engine import compiled, diskcache

    compiled.compiled()
    cache = tmp_path / "cache"
    for step in diskcache.cache_dir().glob("step-*"):
        shutil.copytree(step, cache / step.name)
    return cache


def run_case(code: str, cache: Path, cwd: Path | None = None, kw: str = "dict(compensator=law)") -> dict:
    source = textwrap.dedent(code) + f"\nKW = lambda law: {kw}\n" + RUNNER
    env = {**os.environ, "XYTABLE_CACHE_DIR": str(cache), "MUJOCO_GL": "osmesa"}
    done = subprocess.run(
        [sys.executable, "-c", source], env=env, cwd=cwd, capture_output=True, text=True, timeout=600, check=False
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


SUMS = """
import numpy as np
from xytable.control.compose import compose
from xytable.control.dob import DOB
from xytable.control.nn import network_law, shipped_network
from xytable.control.nn_weights import NNWeights

def net(hidden, seed):
    rng = np.random.default_rng(seed)
    layers = ((rng.normal(0, 0.3, (hidden, 5)), rng.normal(0, 0.1, hidden)),
              (rng.normal(0, 0.3, (1, hidden)), rng.normal(0, 0.1, 1)))
    return network_law(NNWeights(layers=layers, input_scale_m_s=0.1, output_scale_n=2.0, meta={}))
"""


def test_three_sum_layouts_in_two_processes_over_one_cache(law_cache):
    """The old collision: the same pair of kernels at three layouts (DOB's words at three offsets) shared one
    key, and the second process ran the first one's build.  A sum now compiles no offset in (they are words
    of its block), so each layout runs what it is, in each process, equal to the Python engine."""
    a = run_case(
        SUMS + "LAWS = [('shipped', compose(shipped_network(), DOB)), ('5-10-1', compose(net(10, 1), DOB))]", law_cache
    )
    b = run_case(
        SUMS + "LAWS = [('shipped', compose(shipped_network(), DOB)), ('5-7-1', compose(net(7, 2), DOB))]", law_cache
    )
    assert all(same for same, _ in [*a.values(), *b.values()]), (a, b)
    assert a["shipped"] == b["shipped"]  # the second process loaded what the first built, and it is the same run
    assert len({a["5-10-1"][1], b["5-7-1"][1], a["shipped"][1]}) == 3  # three laws, three trajectories
    from xytable.control.compose import SECOND_P, compose
    from xytable.control.dob import DOB
    from xytable.control.nn import shipped_network

    first = compose(shipped_network(), DOB).param_words()
    assert first[SECOND_P] == len(shipped_network().param_words()) + 4  # the layout is data, read at run time


def test_four_cold_processes_at_once_over_one_empty_cache(tmp_path):
    """Each builds (or loads what another finished); every file is written under a temporary name and renamed,
    so none reads a half-written entry: the four traces are bit-identical and every entry is whole."""
    code = "from xytable.control.compose import compose\nfrom xytable import COMPENSATORS as C\n"
    code += "LAWS = [('sum', compose(C.get('feedforward'), C.get('dob')))]"
    with ThreadPoolExecutor(4) as pool:
        outs = list(pool.map(lambda _: run_case(code, tmp_path), range(4)))
    assert all(o == outs[0] for o in outs) and outs[0]["sum"][0]
    headers = list(tmp_path.glob("*/header.json"))
    assert headers and all(json.loads(h.read_text())["key"] in h.parent.name for h in headers)
    assert not list(tmp_path.rglob("*.tmp.*"))  # no temporary file left behind


EXEC_LAW = """
from dataclasses import dataclass
import xytable
@dataclass(frozen=True)
class P:
    gain: float = 1.0
ns = dict()
exec("def {name}(ctx, p, s, sig):\\n    return {body}\\n", ns)
LAW_{i} = xytable.CompensatorLaw(name="exec{i}", kernel=ns["{name}"], params=P())
"""


def test_execd_kernels_of_one_name_with_different_bodies(law_cache):
    """Two processes over one cache, each defining two exec'd laws of one name that differ by a constant: the
    second process must run its own code, not the first one's build (a silent wrong result before)."""

    def laws(c1: str, c2: str) -> str:
        one = EXEC_LAW.format(name="comp", body=f"{c1} * ctx[sig + 1]", i=1)
        two = EXEC_LAW.format(name="comp", body=f"{c2} * ctx[sig + 1]", i=2)
        return one + two + "LAWS = [('a', LAW_1), ('b', LAW_2)]"

    first = run_case(laws("0.5", "1.5"), law_cache)
    second = run_case(laws("0.25", "2.5"), law_cache)
    assert all(same for same, _ in [*first.values(), *second.values()]), (first, second)
    assert len({first["a"][1], first["b"][1], second["a"][1], second["b"][1]}) == 4


def test_closures_with_different_constants_have_different_keys():
    def make(c: float):
        def kernel(ctx, p, s, sig):
            return c * ctx[sig]

        return kernel

    assert codekey.code_key([make(1.0)]) != codekey.code_key([make(2.0)])
    assert codekey.code_key([make(1.0)]) == codekey.code_key([make(1.0)])


def test_three_generated_layouts_give_three_keys():
    """The reproduction of the old hole by its own means: generated kernels of one pseudo-filename whose only
    difference is a baked-in word offset (76, 55, 90) must give three keys."""
    keys = set()
    for offset in (76, 55, 90):
        ns: dict = {}
        exec(compile(f"def s(ctx, p, s, sig):\n    return ctx[p + {offset}]\n", "<xytable sum of a and b>", "exec"), ns)
        keys.add(codekey.code_key([ns["s"]]))
    assert len(keys) == 3


HELPER_KERNEL = """
from dataclasses import dataclass
import xytable
import helper
@dataclass(frozen=True)
class P:
    unused: float = 0.0
def helped(ctx, p, s, v, f, x, m, dt):
    g = helper.GAINS[0] * helper.TABLE[0]
    if v > 0.0:
        return 1.0 * g
    if v < 0.0:
        return -1.0 * g
    return 0.0
LAW = xytable.FrictionLaw(name="helped", kernel=helped, params=P())
LAWS = [("helped", LAW)]
"""


def test_an_edited_helper_module_changes_the_build(tmp_path, law_cache):
    """A tuple and a numpy array read from a helper module are frozen in by numba: an edit of the helper
    between two runs must show its new values on the compiled engine (it gave the old trace bit for bit)."""
    cache = law_cache
    (tmp_path / "helper.py").write_text("import numpy as np\nGAINS = (1.0,)\nTABLE = np.array([1.0])\n")
    before = run_case(HELPER_KERNEL, cache, cwd=tmp_path, kw="dict(friction=law)")
    (tmp_path / "helper.py").write_text("import numpy as np\nGAINS = (1.8,)\nTABLE = np.array([1.0])\n")
    tuple_edit = run_case(HELPER_KERNEL, cache, cwd=tmp_path, kw="dict(friction=law)")
    (tmp_path / "helper.py").write_text("import numpy as np\nGAINS = (1.8,)\nTABLE = np.array([0.5])\n")
    array_edit = run_case(HELPER_KERNEL, cache, cwd=tmp_path, kw="dict(friction=law)")
    runs = [before["helped"], tuple_edit["helped"], array_edit["helped"]]
    assert all(same for same, _ in runs)
    assert len({end for _, end in runs}) == 3


def test_a_repetitive_dob_frequency_sweep_then_a_second_grid(law_cache):
    """One sum per frequency; a later grid with the same first frequency and count got the first grid's key.
    Each point must equal the Python engine, in a second process over the same cache."""
    code = 'LAWS = [(f"{f}", f) for f in FREQS]\n'
    kw = "dict(compensator='repetitive+dob', frequency_hz=law)"
    first = run_case("FREQS = [0.5, 0.7, 0.9]\n" + code, law_cache, kw=kw)
    second = run_case("FREQS = [0.5, 0.8, 1.1]\n" + code, law_cache, kw=kw)
    assert all(same for same, _ in [*first.values(), *second.values()]), (first, second)
    assert first["0.5"] == second["0.5"] and first["0.7"] != second["0.8"]


@pytest.mark.parametrize("engine", ["fast", "python"])
def test_a_kernel_that_raises_at_one_rare_state_stops_its_run(tmp_path, engine, capfd):
    """numba's cfunc cannot pass an exception on: the entry records it, the run stops, and the error names the
    law and its line as the Python engine does, with nothing written and no traceback."""
    from xytable.cli import main

    (tmp_path / "rare.py").write_text(RARE)
    argv = [
        "run",
        "circle",
        "--friction",
        f"{tmp_path / 'rare.py'}:RARE",
        "--engine",
        engine,
        "--duration",
        "6",
        "--out",
        str(tmp_path / "o"),
    ]
    assert main(argv) == 1
    err = capfd.readouterr().err
    assert "the friction law" in err and "raised ValueError: rare position" in err
    assert "rare.py:9: raise ValueError" in err and "Traceback" not in err and "Exception ignored" not in err
    assert "(t = 1.0" in err and not (tmp_path / "o").exists()


RARE = """from dataclasses import dataclass
from xytable import FrictionLaw, offsets
@dataclass(frozen=True)
class P:
    coulomb_n: float = 2.0
(C,) = offsets(P, "coulomb_n")
def rare_force(ctx, p, s, v, f, x, m, dt):
    if x < -0.085:
        raise ValueError("rare position reached")
    if v > 0.0:
        return ctx[p + C]
    if v < 0.0:
        return -ctx[p + C]
    return 0.0
RARE = FrictionLaw(name="rare", kernel=rare_force, params=P(), levels=("coulomb_n",))
"""


def test_a_friction_law_returning_nan_is_blamed_not_the_gains():
    import xytable
    from xytable.engine.faults import LawError

    code = "def nan_force(ctx, p, s, v, f, x, m, dt):\n    return v * (0.0 if v < 0.05 else float('nan'))\n"
    ns: dict = {}
    exec(code, ns)
    from xytable.physics.frictionless import FRICTIONLESS

    law = xytable.FrictionLaw(name="nan", kernel=ns["nan_force"], params=FRICTIONLESS.params)
    msgs = []
    for engine in ("fast", "python"):
        with pytest.raises(LawError) as info:
            xytable.run("circle", friction=law, engine=engine, duration_s=2.0, metrics=False)
        msgs.append(str(info.value))
    assert msgs[0] == msgs[1] and "returned nan N" in msgs[0] and "'nan'" in msgs[0]


def test_a_context_the_engine_did_not_serve_faults_instead_of_calling_address_0():
    """The compiled step reads the law table's address from the context: one left at 0 (a caller that skipped
    served()) must stop the run as xytable's own error, never jump to address 0 (a segfault before)."""
    from xytable.engine import compiled, layout
    from xytable.engine.errors import status_error
    from xytable.engine.plants import AnalyticPlant
    from xytable.paths import Circle
    from xytable.physics.params import Params
    from xytable.sim.laws import compensator_laws, plant_friction
    from xytable.sim.run import servo_setup

    params = Params()
    friction = plant_friction("karnopp", params)
    setup = servo_setup(
        AnalyticPlant(params, engine="fast"), Circle(), 40, friction, compensator_laws("nn", friction, None)
    )
    integrate = compiled.compiled().twin
    constants = (*params.axis_mass_kg, params.table.gear_rad_per_m, params.controller.sample_s)
    integrate(
        setup.ctx,
        setup.inp.reshape(-1),
        setup.rec.reshape(-1),
        layout.run_offsets(setup.ctx),
        40,
        1,
        *Circle().start_m,
        *constants,
    )
    assert setup.ctx[layout.FAULT] == layout.FAULT_UNSERVED
    with pytest.raises(RuntimeError, match="without this process's law tables"):
        status_error(setup.ctx, setup)


def _kernel(source: str, **globals_) -> object:
    ns: dict = dict(globals_)
    exec(source, ns)
    return ns["k"]


def test_constants_that_print_alike_side_by_side_have_different_keys():
    """1.5, 23.0 and 1.52, 3.0 read '1.523.0' when concatenated: each constant is typed and delimited."""
    a = _kernel("def k(ctx, p, s, sig):\n    return ctx[p] * 1.5 + 23.0\n")
    b = _kernel("def k(ctx, p, s, sig):\n    return ctx[p] * 1.52 + 3.0\n")
    assert codekey.code_key([a]) != codekey.code_key([b])


def test_an_enum_members_value_and_a_submodules_attribute_are_in_the_key():
    import enum
    import types

    keys = set()
    for gain in (3, 5):
        members = enum.IntEnum("K", {"GAIN": gain})
        keys.add(codekey.code_key([_kernel("def k(ctx, p, s, sig):\n    return ctx[p] * K.GAIN\n", K=members)]))
    for gain in (2.0, 7.0):
        pkg, sub = types.ModuleType("hpkg"), types.ModuleType("hpkg.sub")
        sub.GAIN, pkg.sub = gain, sub
        keys.add(codekey.code_key([_kernel("def k(ctx, p, s, sig):\n    return ctx[p] * hpkg.sub.GAIN\n", hpkg=pkg)]))
    assert len(keys) == 4


def test_a_sums_key_is_the_same_in_every_process():
    """The sum's kernel calls its parts through the table: the Python engine's lookup (a dict of this
    process's kernels) is swapped out when compiled, so it must not be in the key, or no process loads it."""
    code = (
        "from xytable.engine import table; from xytable.engine.codekey import code_key; "
        "from xytable.control.compose import compensate_sum; from xytable.core import kernel_ids; "
        "from xytable.physics.karnopp import karnopp_force; kernel_ids.kernel_id('friction', karnopp_force); "
        "print(code_key([compensate_sum], swapped=table.swaps()))"
    )
    keys = {
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
        for _ in range(2)
    }
    from xytable.control.compose import compensate_sum
    from xytable.engine import table

    assert keys == {codekey.code_key([compensate_sum], swapped=table.swaps()) + "\n"}


# On the circle from (R, 0) anticlockwise, Y passes 0.05-0.06 m (rising, ~0.1 s) before X does (falling, ~0.16 s).
Y_FIRST = (
    "def k(ctx, p, s, sig):\n    if 0.05 < ctx[sig + X_MEAS] < 0.06:\n        raise ValueError('y went bad')\n"
    "    return 0.0\n"
)


@pytest.mark.parametrize("engine", ["fast", "python"])
def test_one_law_on_both_axes_is_named_by_the_axis_that_raised(engine):
    """The same kernel serves both axes (and two laws may share one): the failing law is found by its block,
    so both engines name the axis and the law that raised, a sum's part included."""
    from dataclasses import dataclass

    import xytable
    from xytable import COMPENSATORS
    from xytable.control.compose import compose
    from xytable.core.signals import X_MEAS
    from xytable.engine.faults import LawError

    @dataclass(frozen=True)
    class P:
        unused: float = 0.0

    law = xytable.CompensatorLaw(name="y-raises", kernel=_kernel(Y_FIRST, X_MEAS=X_MEAS), params=P(), reads=("x_meas",))
    for comp in (law, compose(COMPENSATORS.get("feedforward"), law)):
        with pytest.raises(LawError, match=r"law 'y-raises' on Y raised ValueError: y went bad"):
            xytable.run("circle", engine=engine, duration_s=2.0, metrics=False, compensator=comp)


def test_a_compile_says_so_first_on_a_terminal_and_only_then(law_cache, tmp_path, monkeypatch, capsys):
    """A law's first compile prints one line before it starts (on a terminal, unless quiet), so that a user
    does not take the pause for a hang; the same law again, or with --quiet, prints nothing."""
    from dataclasses import dataclass

    import xytable
    from xytable.core import progress

    @dataclass(frozen=True)
    class P:
        gain: float = 1.0

    ns: dict = {}
    constant = int.from_bytes(str(tmp_path).encode()[-6:], "big") % 997 / 1e6  # a law no cache holds yet
    exec(f"def noticed(ctx, p, s, sig):\n    return {constant!r} * ctx[sig + 1]\n", ns)
    law = xytable.CompensatorLaw(name="noticed", kernel=ns["noticed"], params=P())
    monkeypatch.setenv("XYTABLE_CACHE_DIR", str(law_cache))
    monkeypatch.delenv(progress.QUIET_ENV, raising=False)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    for _ in range(2):
        xytable.run("circle", compensator=law, duration_s=0.05, metrics=False, engine="fast")
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "compiling" in ln]
    assert [ln for ln in lines if "noticed" in ln] == [
        "xytable: compiling the compensator kernel noticed (once per machine and law: a few seconds)..."
    ]  # once: the second run found it built (the cache's karnopp entry is compiled too, and says so)
    progress.set_quiet(True)
    try:
        exec(f"def quiet(ctx, p, s, sig):\n    return {constant + 1e-7!r} * ctx[sig + 1]\n", ns)
        quiet = xytable.CompensatorLaw(name="quiet", kernel=ns["quiet"], params=P())
        xytable.run("circle", compensator=quiet, duration_s=0.05, metrics=False, engine="fast")
    finally:
        progress.set_quiet(False)
    assert "compiling" not in capsys.readouterr().err

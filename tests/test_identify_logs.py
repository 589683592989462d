"""Identification from logs xytable did not make: staircases and out-and-back runs from an independent drive
simulation (tests/drive_logs.py), clean and quantized, in SI and in two trace tools' own formats and units."""

import itertools
import json
import re
import shutil
from pathlib import Path

import drive_logs as dl
import numpy as np
import pytest

from xytable.analysis.identify import NAMES, identify_axis
from xytable.cli import main

DATA = Path(__file__).parent / "data"
CODE_M = 0.25e-3  # the paper's position code
TOLERANCE = {"static_n": 0.03, "drop_n": 0.03, "stribeck_m_s": 0.10, "viscous_n_s_per_m": 0.03}


@pytest.fixture(scope="module")
def logs():
    return {
        "staircase": dl.staircase(),
        "mixed": dl.staircase(mixed=True),
        "hunting drive": dl.staircase(mixed=True, code_m=1e-6),
    }


def _check(res, case):
    for direction, truth in dl.TRUTH.items():
        fit = res[direction]
        for name, true in zip(NAMES, truth, strict=True):
            got, ci = fit[name], fit["ci95"][name]
            assert got == pytest.approx(true, rel=TOLERANCE[name]), (case, direction, name, got)
            assert abs(got - true) <= ci, (case, direction, name, got, ci)  # every interval covers the truth


@pytest.mark.parametrize("case", ["staircase", "mixed", "hunting drive"])
@pytest.mark.parametrize("quantize", [False, True], ids=["clean", "0.25 mm"])
@pytest.mark.parametrize("mass_kg", [None, dl.MASS_KG], ids=["mass bounded", "mass given"])
def test_staircases_and_mixtures_are_identified_clean_and_quantized(logs, case, quantize, mass_kg):
    t, x, _, f = logs[case]
    res = identify_axis(t, dl.quantized(x, CODE_M) if quantize else x, f, mass_kg)
    _check(res, case)
    lo, hi = res["mass"]["range_kg"]
    assert lo <= dl.MASS_KG <= hi  # the impulses' bound on the mass holds the truth too
    expected = 28 + (8 if case != "staircase" else 0)
    assert len(res["points"]) >= expected - 3  # every level found, give or take a slow one under the code


def test_a_drive_that_hunts_on_a_coarse_code_is_refused_by_name():
    """Its velocity is the 0.25 mm code's difference over 2 ms: a 0.125 m/s step, so the slow levels stick and
    slip.  The fit names what it cannot resolve rather than guess."""
    t, x, _, f = dl.staircase(code_m=CODE_M)
    with pytest.raises(ValueError, match=r"(do not determine the slip law \(.*\+-.*95%\)|steady plateaus)"):
        identify_axis(t, dl.quantized(x, CODE_M), f)


def _si_csv(path, t, x, f):
    np.savetxt(path, np.column_stack([t, x, f]), delimiter=",", header="t,x,force", comments="")


def _identify(argv, out):
    assert main(["identify", *argv, "--out", str(out)]) == 0
    return json.loads((out / "identified.json").read_text())


TWINCAT = ["--columns", "t=Time,x=PosAct,v=VelAct,force=TorqueAct", "--lead-m", "0.01", "--rated-torque-n-m", "1.27"]
SINAMICS = [
    "--columns",
    "t=Time [ms],x=r0482 Encoder position actual value [counts],force=r0080 Torque actual value [Nm]",
    "--units",
    "t=ms,x=counts,force=N*m",
    "--counts-per-rev",
    "131072",
    "--lead-m",
    "0.01",
]


@pytest.mark.parametrize(("name", "argv"), [("twincat_style.csv", TWINCAT), ("sinamics_style.csv", SINAMICS)])
def test_a_trace_tools_export_gives_its_si_twins_law(tmp_path, capsys, name, argv):
    """mm, rpm and % of rated torque at 1 ms, with a preamble, a units row and decimal commas (TwinCAT-style);
    counts and N*m at 4 ms, with quoted names (SINAMICS-style): the law of the same run in SI, within 0.5%."""
    t, x, _, f = dl.export_run()
    if name.startswith("sinamics"):
        t, x, f = t[::4], x[::4], f[::4]
    _si_csv(tmp_path / "si.csv", t, x, f)
    twin = _identify(["--from-csv", str(tmp_path / "si.csv")], tmp_path / "si")
    got = _identify(["--from-csv", str(DATA / name), *argv], tmp_path / "export")
    for key, value in twin["axes"]["x"]["karnopp"].items():
        assert got["axes"]["x"]["karnopp"][key] == pytest.approx(value, rel=5e-3), key
    (read,) = got["provenance"]["logs"]
    assert read["sample_s"] == pytest.approx(1e-3 if name.startswith("twincat") else 4e-3)
    assert read["preamble_lines"] >= 4 and read["decimal"] == ("," if name.startswith("twincat") else ".")
    table = (tmp_path / "export" / "plateaus.csv").read_text().splitlines()
    assert table[0].startswith("axis,file,first_line,last_line") and len(table) == 1 + len(got["axes"]["x"]["points"])


def test_several_files_give_the_law_of_their_concatenation(tmp_path, logs):
    t, x, v, f = logs["mixed"]
    rest = np.flatnonzero(np.abs(v) < 1e-4)
    cut = int(rest[np.argmin(np.abs(rest - len(t) // 2))])  # a row at rest near the middle
    _si_csv(tmp_path / "all.csv", t, x, f)
    _si_csv(tmp_path / "a.csv", t[:cut], x[:cut], f[:cut])
    _si_csv(tmp_path / "b.csv", t[cut:], x[cut:], f[cut:])
    whole = _identify(["--from-csv", str(tmp_path / "all.csv"), "--mass-kg", "15"], tmp_path / "o1")
    parts = _identify(
        ["--from-csv", str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--mass-kg", "15"], tmp_path / "o2"
    )
    for key, value in whole["axes"]["x"]["karnopp"].items():
        # each file's own resolution (its smallest step) sets its windows: the same to 1e-5
        assert parts["axes"]["x"]["karnopp"][key] == pytest.approx(value, rel=1e-4), key
    assert {p["file"] for p in parts["axes"]["x"]["points"]} == {str(tmp_path / "a.csv"), str(tmp_path / "b.csv")}


def test_duplicated_rows_and_gaps_are_dropped_and_named(tmp_path, capsys, logs):
    t, x, _, f = logs["staircase"]
    rows = np.column_stack([t, x, f])
    gap = len(t) // 3
    rows = np.concatenate([rows[:100], rows[99:100], rows[100:gap], rows[gap + 40 :]])  # row 101 twice; 40 missing
    np.savetxt(tmp_path / "log.csv", rows, delimiter=",", header="t,x,force", comments="")
    doc = _identify(["--from-csv", str(tmp_path / "log.csv")], tmp_path / "o")
    (read,) = doc["provenance"]["logs"]
    assert read["duplicated_rows"] == [102]  # the header is line 1
    assert [g["line"] for g in read["gaps"]] == [gap + 3] and read["gaps"][0]["s"] == pytest.approx(41 * 250e-6)
    assert "1 duplicated rows dropped (line 102" in capsys.readouterr().out


def _export_copy(tmp_path, edit=None):
    text = (DATA / "twincat_style.csv").read_text()
    path = tmp_path / "scope.csv"
    path.write_text(edit(text) if edit else text)
    return path


@pytest.mark.parametrize(
    ("argv", "edit", "message"),
    [
        (["--units", "x=furlong_per_fortnight"], None, r"--units x=furlong_per_fortnight: unknown unit"),
        (
            ["--columns", "t=Time,x=PosActual,force=TorqueAct"],
            None,
            r"scope.csv: line 7: --columns x=PosActual: no such column \(header is Time;PosAct;VelAct;TorqueAct\)",
        ),
        (["--counts-per-m", "1e6"], None, r"--counts-per-m converts a position in counts; no column read is in one"),
        ([], lambda s: s.replace("[mm]", "[mmm]"), r"scope.csv: line 8, column 'PosAct': unknown unit '\[mmm\]'"),
        ([], lambda s: s.replace("\n20;", "\n2;"), r"scope.csv: line 29: time goes backwards"),
    ],
)
def test_a_log_described_wrongly_is_refused_naming_the_file_and_line(tmp_path, capsys, argv, edit, message):
    path = _export_copy(tmp_path, edit)
    base = {"--columns": "t=Time,x=PosAct,v=VelAct,force=TorqueAct", "--lead-m": "0.01", "--rated-torque-n-m": "1.27"}
    given = dict(zip(argv[::2], argv[1::2], strict=True))
    full = [a for k, v in {**base, **given}.items() for a in (k, v)]
    out = tmp_path / "o"
    assert main(["identify", "--from-csv", str(path), *full, "--out", str(out)]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scope.csv"]  # nothing written


def test_logs_of_different_sample_rates_are_refused_naming_both(tmp_path, capsys):
    shutil.copy(DATA / "twincat_style.csv", tmp_path / "a.csv")
    text = (DATA / "twincat_style.csv").read_text().splitlines()
    rows = text[:8] + [line for i, line in enumerate(text[8:]) if i % 2 == 0]  # every other row: 2 ms
    (tmp_path / "b.csv").write_text("\n".join(rows) + "\n")
    argv = [
        "identify",
        "--from-csv",
        str(tmp_path / "a.csv"),
        str(tmp_path / "b.csv"),
        *TWINCAT,
        "--out",
        str(tmp_path / "o"),
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert re.search(r"b.csv: sampled at 2000 us, .*a.csv at 1000 us: fit logs of one sample rate together", err)
    assert not (tmp_path / "o").exists()


def test_a_slow_drift_is_no_plateau():
    """A creep whose speed falls by 45% over 0.5 s stays within 2% of its own running mean at every sample;
    its range does not, so it is not a plateau (it was, in a log that began inside it)."""
    from xytable.analysis.plateaus import find

    t = np.arange(0, 0.5, 250e-6)
    v = 0.17e-3 * np.exp(-t / 0.84)  # 0.17 to 0.094 mm/s
    x = np.cumsum(v) * 250e-6
    points, _ = find(t, x, 28.0 - 16.0 * t)
    assert points == []


def test_interleaved_levels_bound_the_mass_through_their_reversals(tmp_path):
    """+v, -v, +2v, -2v, ... with no stop: each ramp runs from one plateau through a reversal to the next."""
    hold = lambda v: 1.0 + 0.004 / v  # noqa: E731
    pieces = [(0.0, 0.3)] + [(s * v, hold(v)) for v in dl.EXPORT_LEVELS_M_S for s in (1.0, -1.0)] + [(0.0, 0.3)]
    t, x, _, f = dl.simulate(pieces)
    res = identify_axis(t, x, f)
    lo, hi = res["mass"]["range_kg"]
    assert lo <= dl.MASS_KG <= hi and hi < 10 * dl.MASS_KG
    _check(res, "interleaved")


@pytest.mark.parametrize(
    ("edit", "argv", "message"),
    [
        (
            lambda cols: {**cols, "force": -cols["force"]},
            [],
            r"median force of -[0-9.]+ N, against their motion: the force column's sign is the opposite",
        ),
        (
            lambda cols: {**cols, "v": cols["v"] * 1e3},
            [],
            r"the position's slope is 0.001 times the velocity column 'v': their units",
        ),
    ],
)
def test_a_log_whose_columns_contradict_each_other_is_refused(tmp_path, capsys, logs, edit, argv, message):
    t, x, v, f = logs["staircase"]
    cols = edit({"t": t, "x": x, "v": v, "force": f})
    np.savetxt(
        tmp_path / "log.csv", np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments=""
    )
    assert main(["identify", "--from-csv", str(tmp_path / "log.csv"), *argv, "--out", str(tmp_path / "o")]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_the_same_log_twice_is_refused_and_a_wrong_unit_is_noted(tmp_path, capsys, logs):
    t, x, _, f = logs["staircase"]
    _si_csv(tmp_path / "a.csv", t, x, f)
    shutil.copy(tmp_path / "a.csv", tmp_path / "b.csv")
    assert (
        main(["identify", "--from-csv", str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--out", str(tmp_path / "o")])
        == 2
    )
    assert "b.csv is the same log as" in capsys.readouterr().err
    doc = _identify(["--from-csv", str(tmp_path / "a.csv"), "--units", "x=mm"], tmp_path / "mm")
    assert any("are the position's and the force's units right" in n for n in doc["axes"]["x"]["notes"])
    assert "note: a moving mass of" in capsys.readouterr().out


def test_logs_as_trace_tools_leave_them_are_read(tmp_path, capsys):
    """A status column of words, a trailing separator on every line and a final blank line, and two logs that
    name the axis differently (x and x_x): read, not refused."""
    t, x, _, f = dl.export_run()
    rows = [f"{a:.6f};{b:.9f};{c:.6f};OK;" for a, b, c in zip(t, x, f, strict=True)]
    (tmp_path / "a.csv").write_text("t;x;force;state;\n" + "\n".join(rows[: len(rows) // 2]) + "\n\n")
    (tmp_path / "b.csv").write_text("t;x_x;force_x;state;\n" + "\n".join(rows[len(rows) // 2 :]) + "\n")
    doc = _identify(["--from-csv", str(tmp_path / "a.csv"), str(tmp_path / "b.csv")], tmp_path / "o")
    assert doc["axes"]["x"]["karnopp"]["static_pos_n"] == pytest.approx(dl.TRUTH["positive"][0], rel=0.03)
    text = "t;x;x_x;force\n" + "".join(f"{i * 1e-3};0;0;0\n" for i in range(200))
    (tmp_path / "c.csv").write_text(text)
    assert main(["identify", "--from-csv", str(tmp_path / "c.csv"), "--out", str(tmp_path / "c")]) == 2
    assert "columns x and x_x are both X's" in capsys.readouterr().err


def test_one_level_is_one_point():
    """The experiment's levels, each cut by its settling into pieces, count once each: no two steady points of
    one direction lie within the band of each other's speed (they would weigh that level twice)."""
    from xytable import Params
    from xytable.sim.experiment import run_stribeck

    tr = run_stribeck(params=Params().with_changes(controller={"sensors": "encoder"})).trace
    for ax in (0, 1):
        res = identify_axis(tr.t, tr.pos_meas[:, ax], tr.force[:, ax], Params().axis_mass_kg[ax])
        for sign in (1.0, -1.0):
            speeds = sorted(abs(p["v_m_s"]) for p in res["points"] if p["steady"] and np.sign(p["v_m_s"]) == sign)
            assert all(b > 1.02 * a for a, b in itertools.pairwise(speeds)), (ax, sign, speeds)

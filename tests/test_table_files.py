"""One reader for every table a command takes (xytable.analysis.table_file): a European ballbar export
(``;`` and decimal commas) and a scope's log (a preamble, ``Time [ms]``, units in the header) read the same
through ``circular-test --from-csv`` and ``identify --from-csv`` as their SI twins; each command refuses the
other's file by the column it lacks, having read its layout."""

import json
import re

import drive_logs as dl
import numpy as np
import pytest
from test_ballbar import FEED, R, _export

from xytable.analysis.table_file import read_table
from xytable.cli import main

PREAMBLE = "Scope export;channel 1-3\nRecorded;25.12.2026 08:00\nSample time;1 ms\n\n"


def _european(text: str) -> str:
    """The same table as a European spreadsheet writes it: ';' between fields, a decimal comma."""
    return "\n".join(line.replace(",", ";").replace(".", ",") for line in text.splitlines()) + "\n"


def _report(argv, out):
    assert main([*argv, "--out", str(out), "--quiet"]) == 0
    return json.loads((out / "report.json").read_text())


def _circle(tmp_path):
    """A measured circle, t_s,x_m,y_m, and the same as a scope's log: Time [ms], X [mm], Y [mm]."""
    t = np.arange(0, 4.0, 2e-3)
    wobble = 5e-6 * np.cos(2 * np.pi * t)  # micrometres of radial error to measure
    x, y = (R + wobble) * np.cos(np.pi * t), (R - wobble) * np.sin(np.pi * t)
    np.savetxt(tmp_path / "si.csv", np.column_stack([t, x, y]), delimiter=",", header="t_s,x_m,y_m", comments="")
    rows = "".join(
        f"{a * 1e3:.1f};{b * 1e3:.7f};{c * 1e3:.7f}\n".replace(".", ",") for a, b, c in zip(t, x, y, strict=True)
    )
    (tmp_path / "scope.csv").write_text(PREAMBLE + "Time [ms];X [mm];Y [mm]\n" + rows)


def test_circular_test_reads_a_european_ballbar_export_as_its_si_twin(tmp_path):
    causes = {"squareness_um_per_m": -100.0, "backlash_x_m": 6e-6}
    _export(tmp_path / "si.csv", causes, "radius_mm")
    (tmp_path / "eu.csv").write_text(_european((tmp_path / "si.csv").read_text()))
    argv = ["circular-test", "--radius", str(R), "--feed", str(FEED)]
    si = _report([*argv, "--from-csv", str(tmp_path / "si.csv")], tmp_path / "o-si")
    eu = _report([*argv, "--from-csv", str(tmp_path / "eu.csv")], tmp_path / "o-eu")
    assert eu["ccw"]["circular_deviation_m"] == pytest.approx(si["ccw"]["circular_deviation_m"], rel=1e-9)
    assert eu["bidirectional_deviation_m"] == pytest.approx(si["bidirectional_deviation_m"], rel=1e-9)
    assert eu["diagnostics"]["backlash_x_m"] == pytest.approx(si["diagnostics"]["backlash_x_m"], rel=1e-9)


def test_circular_test_reads_a_scope_log_in_ms_and_mm_as_its_si_twin(tmp_path):
    _circle(tmp_path)
    table = read_table(tmp_path / "scope.csv")
    assert (table.sep, table.decimal, table.header_line) == (";", ",", 4)
    assert table.names == ["Time", "X", "Y"] and table.units == {"Time": "ms", "X": "mm", "Y": "mm"}
    argv = ["circular-test", "--radius", str(R)]
    si = _report([*argv, "--from-csv", str(tmp_path / "si.csv")], tmp_path / "o-si")
    scope = _report([*argv, "--from-csv", str(tmp_path / "scope.csv")], tmp_path / "o-scope")
    g_si, g_scope = (r["ccw"]["circular_deviation_m"] for r in (si, scope))  # the path runs one way
    assert g_scope == pytest.approx(g_si, abs=1e-9) and g_si > 4e-6  # to the scope's 0.1 nm digits


def test_identify_reads_a_scope_log_with_units_in_its_header_as_its_si_twin(tmp_path):
    """Time [ms], x [mm] and force [N] in the header, no --units and no --columns: the SI log's law."""
    t, x, _, f = dl.export_run()
    np.savetxt(tmp_path / "si.csv", np.column_stack([t, x, f]), delimiter=",", header="t,x,force", comments="")
    rows = "".join(f"{a * 1e3:.3f};{b * 1e3:.9f};{c:.9f}\n".replace(".", ",") for a, b, c in zip(t, x, f, strict=True))
    (tmp_path / "scope.csv").write_text(PREAMBLE + "Time [ms];x [mm];Force [N]\n" + rows)
    laws = []
    for name in ("si", "scope"):
        assert main(["identify", "--from-csv", str(tmp_path / f"{name}.csv"), "--out", str(tmp_path / name)]) == 0
        laws.append(json.loads((tmp_path / name / "identified.json").read_text()))
    for key, value in laws[0]["axes"]["x"]["karnopp"].items():
        assert laws[1]["axes"]["x"]["karnopp"][key] == pytest.approx(value, rel=1e-6), key
    (read,) = laws[1]["provenance"]["logs"]
    assert read["units"] == {"t": "ms", "x": "mm", "force": "N"} and read["decimal"] == ","


@pytest.mark.parametrize(
    ("command", "file", "message"),
    [
        ("identify", "eu", r"no time column .*\(header is angle_deg;radius_mm\)"),
        ("circular-test", "log", r"missing column 'y' \(header is Time \[ms\];x \[mm\];Force \[N\]"),
    ],
)
def test_each_command_reads_the_other_s_file_and_names_what_it_lacks(tmp_path, capsys, command, file, message):
    if file == "eu":
        _export(tmp_path / "si.csv", {}, "radius_mm")
        (tmp_path / "eu.csv").write_text(_european((tmp_path / "si.csv").read_text()))
    else:
        rows = "".join(f"{k};{k * 0.01:.2f};1,5\n".replace(".", ",") for k in range(100))
        (tmp_path / "log.csv").write_text(PREAMBLE + "Time [ms];x [mm];Force [N]\n" + rows)
    extra = ["--radius", str(R)] if command == "circular-test" else []
    argv = [command, "--from-csv", str(tmp_path / f"{file}.csv"), *extra, "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("column", "scale"), [("x", 1e3), ("v", 1e3)], ids=["x in mm", "v in mm/s"])
def test_a_column_in_the_wrong_unit_is_named_as_a_likely_unit_error(tmp_path, capsys, column, scale):
    """Positions in mm (or speeds in mm/s) read as SI: named with the unit they were read in, not left to the
    fit's own failure."""
    t, x, v, f = dl.export_run()
    data = {"x": x, "v": v}
    data[column] = data[column] * scale
    table = np.column_stack([t, data[column], f])
    np.savetxt(tmp_path / "log.csv", table, delimiter=",", header=f"t,{column},force", comments="")
    argv = ["identify", "--from-csv", str(tmp_path / "log.csv"), "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"column '{column}', read in " in err and "likely unit error" in err and "--units" in err
    assert not (tmp_path / "o").exists()


def test_a_name_used_twice_is_read_where_it_first_appears(tmp_path):
    (tmp_path / "t.csv").write_text("t;t;x [mm]\n" + "".join(f"{k};{-k};{2 * k},5\n" for k in range(5)))
    table = read_table(tmp_path / "t.csv")
    assert table.names == ["t", "t (column 2)", "x"] and table.shown_header() == "t;t;x [mm]"
    np.testing.assert_array_equal(table.values(["t", "x"])[:, 0], np.arange(5.0))
    np.testing.assert_array_equal(table.values(["x"])[:, 0], 2 * np.arange(5.0) + 0.5)


@pytest.mark.parametrize("command", ["circular-test", "identify"])
def test_a_unit_no_one_knows_is_named_with_its_column(tmp_path, capsys, command):
    rows = "".join(f"{k};{k / 10:.2f};{k / 20:.2f}\n".replace(".", ",") for k in range(100))
    header = "Time [ms];X [blorp];Y [mm]" if command == "circular-test" else "Time [ms];x [blorp];Force [N]"
    (tmp_path / "log.csv").write_text(PREAMBLE + header + "\n" + rows)
    extra = ["--radius", str(R)] if command == "circular-test" else []
    assert main([command, "--from-csv", str(tmp_path / "log.csv"), *extra, "--out", str(tmp_path / "o")]) == 2
    assert re.search(r"line 5, column '[Xx]': unknown unit 'blorp'", capsys.readouterr().err)

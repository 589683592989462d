import contextlib
import io
import json
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "osmesa")

# The durations record: each item's time (setup, call and teardown, s) in the last run that recorded it
# passing, on the CI machine's class (2 cores, both workers busy).  The `slow` marker is derived from it, not
# kept by hand: an item at or over SLOW_S is slow, an item not in the record is not.  `bash scripts/test.sh`
# records every whole run, but rewrites the file only when an item crossed the line (it names them) or came
# or went: commit it then.  A fixture shared by several items is charged to the first that sets it up.
DURATIONS = Path(__file__).with_name("durations.json")
SLOW_S = 1.5
_measured: dict[str, float] = {}
_unsound: set[str] = set()  # failed or skipped: its time says nothing of a passing run's


def _record() -> dict[str, float]:
    try:
        return json.loads(DURATIONS.read_text()) if DURATIONS.exists() else {}
    except (OSError, ValueError) as exc:  # a merge conflict, a half-written file: no item is slow, the run goes on
        print(f"conftest: {DURATIONS.name} unreadable ({exc}); no item is marked slow", file=sys.stderr)
        return {}


def pytest_addoption(parser: pytest.Parser) -> None:
    help = f"write each passing item's time into {DURATIONS.name}"
    parser.addoption("--record-durations", action="store_true", help=help)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    record = _record()
    for item in items:
        if record.get(item.nodeid, 0.0) >= SLOW_S:
            item.add_marker(pytest.mark.slow)


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if report.failed or report.skipped:
        _unsound.add(report.nodeid)
    _measured[report.nodeid] = _measured.get(report.nodeid, 0.0) + report.duration


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Under xdist the controller gets every worker's reports and writes; a worker writes nothing, and neither
    does an interrupted run.  A whole run (the test paths, no -m or -k) drops the items that no longer exist."""
    config = session.config
    if not config.getoption("--record-durations") or hasattr(config, "workerinput"):
        return
    if exitstatus not in (pytest.ExitCode.OK, pytest.ExitCode.TESTS_FAILED):
        return
    old = _record()
    whole = config.args_source == pytest.Config.ArgsSource.TESTPATHS and not (
        config.option.markexpr or config.option.keyword
    )
    kept = {k: v for k, v in old.items() if k in _measured or not whole}
    record = kept | {k: round(v, 1) for k, v in _measured.items() if k not in _unsound}
    crossed = sorted(k for k in record if (record[k] >= SLOW_S) != (old.get(k, 0.0) >= SLOW_S))
    if not crossed and record.keys() == old.keys():  # nothing the marker reads changed: no diff to commit
        return
    try:
        tmp = DURATIONS.with_name(DURATIONS.name + ".tmp")
        tmp.write_text(json.dumps(dict(sorted(record.items())), indent=0) + "\n")
        os.replace(tmp, DURATIONS)
        names = ", ".join(crossed[:10]) + (" ..." if len(crossed) > 10 else "")
        said = f"{len(crossed)} item(s) crossed {SLOW_S:g} s; commit {DURATIONS.name}: {names}" if crossed else ""
    except OSError as exc:
        said = f"not recorded ({exc})"
    say = config.pluginmanager.get_plugin("terminalreporter")
    if say is not None and said:
        say.write("\n")  # after xdist's progress line, which leaves the cursor at its end
        say.write_line(f"durations: {said}")


# A fresh interpreter's command line: sys.argv[1:] is the CLI's argv.
_CLI_MAIN = "import sys\nfrom xytable.cli import main\nsys.exit(main(sys.argv[1:]))\n"


def run_cli(
    argv: Sequence[str | os.PathLike[str]],
    *,
    cwd: str | os.PathLike[str] | None = None,
    in_process: bool = True,
    setup: str = "",
    timeout: float = 300.0,
) -> tuple[int, str, str]:
    """Run ``xytable argv`` as the user would type it; returns (exit status, stdout, stderr).

    In process (the default): through ``xytable.cli.main(argv)``, its output captured, in ``cwd`` if given; a
    ``SystemExit`` (argparse's own refusals, ``--help``) gives the status as the interpreter would.  A test may
    monkeypatch the modules the command uses.  With ``in_process=False``: in a fresh interpreter that first runs
    ``setup`` (Python source: what must happen before the command, in that process only, e.g. registering a law),
    killed after ``timeout`` s.
    """
    argv = [str(a) for a in argv]
    if not in_process:
        proc = subprocess.run(
            [sys.executable, "-c", setup + "\n" + _CLI_MAIN, *argv],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        return proc.returncode, proc.stdout, proc.stderr
    if setup:
        raise ValueError("run_cli: setup= is run in a fresh interpreter only (in_process=False)")
    from xytable.cli import main

    out, err = io.StringIO(), io.StringIO()
    old = Path.cwd()
    if cwd is not None:
        os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:
                if exc.code is None or isinstance(exc.code, int):
                    code = exc.code or 0
                else:  # sys.exit("message"): the interpreter prints it and exits 1
                    print(exc.code, file=sys.stderr)
                    code = 1
    finally:
        if cwd is not None:
            os.chdir(old)
    return code, out.getvalue(), err.getvalue()

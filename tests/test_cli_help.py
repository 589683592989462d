"""The command line helps: --version, a help text on every option of every command, and quiet progress."""

import argparse
import re
import sys

import pytest

import xytable
from xytable.batch import run_batch
from xytable.cli import build_parser, main
from xytable.cli.train import load_training
from xytable.core import progress
from xytable.sim.scenario import Scenario


def _subparsers():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = dict(sub.choices)
    out["train"] = load_training().make_parser()  # train/train.py's own options
    return out


def test_version(capsys):
    """``--version`` alone is answered before the parser is built; the parser's own says the same."""
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"xytable {xytable.__version__}"
    with pytest.raises(SystemExit) as exc:
        main(["--version", "run"])  # not alone: the parser answers
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"xytable {xytable.__version__}"


@pytest.mark.parametrize("name", sorted(_subparsers()))
def test_every_option_of_every_command_has_help(name, capsys):
    parser = _subparsers()[name]
    missing = []
    for action in parser._actions:
        text = re.sub(r"\(default: [^)]*\)", "", action.help or "").strip()
        if action.dest != "help" and not text:
            missing.append(action.option_strings or action.dest)
    assert missing == []
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(["--help"])
    assert exc.value.code == 0 and capsys.readouterr().out.startswith("usage:")


def test_a_command_help_shows_the_defaults():
    text = " ".join(_subparsers()["run"].format_help().split())
    assert "(default: none)" in text and "(default: out/run)" in text


def test_progress_is_quiet_off_a_terminal_and_with_quiet(capsys, monkeypatch):
    monkeypatch.delenv(progress.QUIET_ENV, raising=False)
    run_batch([Scenario.from_names(duration_s=0.01, metrics=False)] * 2, workers=1)
    assert capsys.readouterr().err == ""  # pytest's stderr is not a TTY
    args = build_parser().parse_args(["compare-plants", "--quiet", "--duration", "0.01"])
    assert args.quiet is True
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    progress.set_quiet(True)
    try:
        with progress.bar(total=3, desc="x") as b:
            assert b.disable
    finally:
        progress.set_quiet(False)

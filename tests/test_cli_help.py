"""The command line helps: --version, a help text on every option of every command, and quiet progress."""

import argparse
import re
import sys

import pytest

import xytable
from xytable.batch import run_batch
from xytable.cli import build_parser, main
from xytable.cli.common import HELP_WIDTH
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


@pytest.mark.parametrize("name", ["xytable", *sorted(_subparsers())])
def test_help_fits_88_columns_and_says_each_default_once(name, monkeypatch):
    """However wide the terminal (or the docs' page), no help line is wider than 88 columns; a default that
    the help gives in its own words is not repeated, and a list default reads as the option would take it."""
    monkeypatch.setenv("COLUMNS", "250")
    parser = build_parser() if name == "xytable" else _subparsers()[name]
    text = parser.format_help()
    too_long = [line for line in text.splitlines() if len(line) > HELP_WIDTH]
    assert too_long == []
    for action in parser._actions:
        raw = action.help or ""
        help_text = parser._get_formatter()._expand_help(action) if raw else ""
        added = help_text.count("(default:") - raw.count("(default:")
        assert added <= (0 if "default" in raw else 1), help_text
        assert "(default: [" not in help_text and "(default: (" not in help_text, help_text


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


def test_the_cli_reference_page_fits_and_links_each_command_to_its_page(tmp_path, monkeypatch):
    """docs/gen_cli_reference.py as the site build runs it: no line over 88 columns, and every command's
    section links to a page that exists."""
    import runpy
    import types
    from pathlib import Path

    docs = Path(__file__).resolve().parent.parent / "docs"
    written: dict[str, str] = {}

    class Sink:
        def __init__(self, name: str) -> None:
            self.name = name

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def write(self, text: str) -> None:
            written[self.name] = text

    monkeypatch.setitem(sys.modules, "mkdocs_gen_files", types.SimpleNamespace(open=lambda name, mode: Sink(name)))
    runpy.run_path(str(docs / "gen_cli_reference.py"))
    page = written["reference/cli.md"]
    assert [line for line in page.splitlines() if len(line) > HELP_WIDTH] == []
    sections = re.findall(r"^## `([^`]+)`\n\nSee \[[^]]+\]\(\.\./([^)#]+)", page, flags=re.M)
    assert [name for name, _ in sections] == ["xytable", *(f"xytable {n}" for n in _subparsers())]
    assert all((docs / target).is_file() for _, target in sections)


@pytest.mark.parametrize("shell", ["bash", "zsh"])
def test_shell_completion_comes_from_the_parser_itself(shell, capsys):
    """shtab writes the script from the parser: every command and a run option are in it."""
    with pytest.raises(SystemExit) as exc:
        main(["--print-completion", shell])
    assert exc.value.code == 0
    script = capsys.readouterr().out
    assert all(name in script for name in _subparsers()) and "--velocity-estimator" in script


def test_a_reader_that_leaves_early_ends_the_command_quietly():
    """``xytable --help | head -1``: a broken pipe is the reader's choice, not an error to report."""
    import subprocess

    shell = f"{sys.executable} -m xytable.cli --print-completion bash | head -1"
    out = subprocess.run(["bash", "-o", "pipefail", "-c", shell], capture_output=True, text=True, timeout=60)
    assert out.stdout.startswith("#") and "error" not in out.stderr and out.returncode in (0, 141)

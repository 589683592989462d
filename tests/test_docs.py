"""Every code block of the README and the docs site runs as written: each page's Python blocks in one
namespace, its shell lines through the command line, in a scratch directory of the page's own.

Sybil parses the Markdown (and its ``<!-- skip: next -->`` directives); the shell evaluator is this
file's.  A line that starts with ``xytable`` and uses no shell syntax runs in this process through the
CLI's own ``dispatch``, which saves each command its interpreter start; anything else runs in bash."""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from sybil import Region, Sybil
from sybil.parsers.markdown import CodeBlockParser, PythonCodeBlockParser, SkipParser

from xytable.cli.app import dispatch

ROOT = Path(__file__).resolve().parent.parent
PAGES = ["README.md", *sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md"))]
LINKED = ("docs", "tests", "examples", "train", "models")  # the repository's files a page's lines name
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")  # a fallback off the compiled engine fails


def shell_lines(block: str) -> list[str]:
    """The block's commands: continuation lines and quoted newlines joined; comments and blank lines dropped."""
    commands, pending = [], ""
    for line in block.replace("\\\n", " ").splitlines():
        pending = f"{pending}\n{line}" if pending else line
        try:
            words = shlex.split(pending, comments=True)
        except ValueError:  # an open quote: the command goes on
            continue
        if words:
            commands.append(pending)
        pending = ""
    assert not pending, f"an unclosed quote in {pending!r}"
    return commands


def needs_shell(line: str) -> bool:
    """Whether the line uses a shell's syntax outside quotes: a pipe, a redirection, a list, an expansion."""
    tokens = list(shlex.shlex(line, posix=True, punctuation_chars=True))
    return any(set(tok) <= set("();<>|&") for tok in tokens) or any(c in line for c in "$`*?~")


# Heavy commands get quick settings here; what they do at full size has tests of its own (a full training:
# tests/test_estimators.py, test_nn.py).
QUICK = {("xytable", "train"): ("--quick",)}
QUICK_SWAPS: dict[tuple[str, str], tuple[str, str]] = {}
TRAIN_SIZES = ("--quick", "--steps", "--samples", "--n-profiles", "--n_profiles")


def quick(words: list[str]) -> list[str]:
    """The command with the quick settings of :data:`QUICK` (a training's --quick, Ray's work done locally)."""
    extra = QUICK.get(tuple(words[:2]), ())
    if extra and any(w.split("=")[0] in TRAIN_SIZES for w in words):
        extra = ()
    out: list[str] = []
    for w in words:
        if out and (out[-1], w) in QUICK_SWAPS:
            out[-1:] = QUICK_SWAPS[out[-1], w]
        else:
            out.append(w)
    return [*out, *extra]


def run_line(line: str) -> tuple[int, str]:
    words = quick(shlex.split(line, comments=True))
    if words[0] == "xytable" and not needs_shell(line):
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            try:
                status = dispatch(words[1:])
            except SystemExit as exc:  # argparse's own exits: --help, --version, a usage error
                status = int(exc.code or 0)
        return status, err.getvalue()[-3000:]
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    done = subprocess.run(["bash", "-c", line], env=env, capture_output=True, text=True, timeout=900)
    return done.returncode, done.stdout[-2000:] + done.stderr[-2000:]


def evaluate_shell(example) -> None:
    for line in shell_lines(example.parsed):
        status, output = run_line(line)
        assert status == 0, f"{example.path}:{example.line}: `{line}` exited {status}\n{output}"


SAVE = re.compile(r"<!-- save: (?P<name>[\w./-]+) -->\n+```\w*\n(?P<body>.*?)```", re.S)


def parse_saves(document):
    """``<!-- save: NAME -->`` before a code block writes the block to NAME, as a reader would save it."""
    for m in SAVE.finditer(document.text):
        end = m.start() + len(m.group(0).split("\n")[0])  # the comment alone: the block stays its parser's
        name, body = m.group("name"), m.group("body")
        yield Region(m.start(), end, (name, body), save)


def save(example) -> None:
    name, body = example.parsed
    Path(name).write_text(body)


SYBIL = Sybil(
    parsers=[PythonCodeBlockParser(), CodeBlockParser("sh", evaluate_shell), SkipParser(), parse_saves], path=str(ROOT)
)


def scratch(tmp_path: Path) -> Path:
    for name in LINKED:
        (tmp_path / name).symlink_to(ROOT / name)
    return tmp_path


@pytest.mark.parametrize("page", PAGES)
def test_every_block_of_the_page_runs(page, tmp_path, monkeypatch):
    monkeypatch.chdir(scratch(tmp_path))
    document = SYBIL.parse(ROOT / page)
    for example in document.examples():
        example.evaluate()


def test_the_pages_have_their_blocks():
    counts = {page: len(list(SYBIL.parse(ROOT / page).examples())) for page in PAGES}
    assert counts["README.md"] >= 3 and sum(counts.values()) >= 25, counts

"""What the commands share: the error that means bad input, number parsing, and the run options."""

from __future__ import annotations

import argparse
import math
import os
import shutil
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

from xytable.control.compensators import COMPENSATORS
from xytable.control.compose import split_sum
from xytable.control.nn_weights import NNWeights, load_weights
from xytable.core.atomic import write_text
from xytable.core.budget import check_workers
from xytable.core.validate import InputError, brief
from xytable.report.output import check_output_dir
from xytable.sim.ensemble import check_repeats


class UsageError(InputError):
    """Bad input from the command line."""


HELP_WIDTH = 88  # columns: a terminal's help and the docs' CLI page alike (a narrower terminal wraps narrower)


class Parser(argparse.ArgumentParser):
    """argparse's parser, whose refusals (status 2) repeat a long value by its ends only."""

    def error(self, message: str) -> NoReturn:
        super().error(brief(message))


class Formatter(argparse.HelpFormatter):
    """Help wrapped at :data:`HELP_WIDTH`; a description keeps its paragraphs and its indented lines (examples);
    each option's default shown once, in the option's own words where its help already gives it."""

    def __init__(self, prog: str, indent_increment: int = 2, max_help_position: int = 24, width: int | None = None):
        if width is None:
            width = min(shutil.get_terminal_size().columns - 2, HELP_WIDTH)
        super().__init__(prog, indent_increment, max_help_position, width)

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        out = []
        for paragraph in textwrap.dedent(text).strip("\n").split("\n\n"):
            lines = paragraph.splitlines()
            if any(line[:1].isspace() for line in lines):  # an example or a table: as written
                out.append("\n".join(indent + line for line in lines))
            else:
                out.append(textwrap.fill(" ".join(lines), width, initial_indent=indent, subsequent_indent=indent))
        return "\n\n".join(out)

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if "default" in text or not action.option_strings or default in (None, False, argparse.SUPPRESS):
            return text
        return f"{text} (default: {shown_default(default).replace('%', '%%')})"


def shown_default(value: Any) -> str:
    """A default as the option would take it: a list as its comma list, not as Python writes it."""
    return ",".join(map(str, value)) if isinstance(value, list | tuple) else str(value)


def finite_float(name: str, *, positive: bool = True) -> Callable[[str], float]:
    """An argparse type that names the option in its message."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(value) or (positive and value <= 0):
            raise argparse.ArgumentTypeError(
                f"{name} must be a {'positive ' if positive else ''}finite number, got {text}"
            )
        return value

    return parse


def out_dir(text: str) -> Path:
    """An argparse type for an output directory: refused up front if it cannot be one, before any work."""
    if not text.strip():
        raise argparse.ArgumentTypeError("--out '' is empty: give a directory (it would write into the current one)")
    try:
        return check_output_dir(Path(text), contents=False)  # what it holds is --force's business, later
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_out_option(p: argparse.ArgumentParser, default: str, help: str = "output directory") -> None:
    """``--out DIR`` and ``--force``: a directory that holds files is replaced only when asked."""
    p.add_argument("--out", type=out_dir, default=Path(default), help=help)
    p.add_argument(
        "--force",
        action="store_true",
        help="replace an --out that already holds files, as a whole: the old directory is removed only once the "
        "new one is in place",
    )


def claim_out(args: argparse.Namespace) -> Path:
    """Refuse, before the work starts, an --out holding an earlier run's files unless --force."""
    return check_output_dir(args.out, replace=args.force)


def out_file(text: str) -> Path:
    """An argparse type for an output file: refused up front if it cannot be written, before any work."""
    path = Path(text)
    if not text or path.is_dir():
        raise argparse.ArgumentTypeError(f"--out {text!r} must be a file name")
    if path.is_symlink() and not path.exists():  # dangling, or a loop: writing would replace the link
        raise argparse.ArgumentTypeError(
            f"--out {text} is a dangling symbolic link (its target does not exist, or it loops)"
        )
    parent = path.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"--out {text}: cannot write in {parent}")
    return path


def split_names(text: str, option: str = "--compensator") -> list[str]:
    """A comma list's items, stripped; an empty one (a doubled or trailing comma) is refused, not dropped."""
    items = [t.strip() for t in text.split(",")]
    if not any(items):
        raise UsageError(f"{option} needs at least one name, got {text!r}")
    if "" in items:
        raise UsageError(f"{option} {text!r}: item {items.index('') + 1} is empty")
    return items


def whole_number(name: str, *, least: int = 1, most: int | None = None) -> Callable[[str], int]:
    """An argparse type for a whole number in ``least``..``most``, naming the option in its message."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a whole number, got {text!r}") from None
        if value < least:
            raise argparse.ArgumentTypeError(f"{name} must be at least {least}, got {value}")
        if most is not None and value > most:
            raise argparse.ArgumentTypeError(f"{name} must be at most {most}, got {value}")
        return value

    return parse


def positive_int(name: str) -> Callable[[str], int]:
    return whole_number(name, least=1)


def workers_arg(text: str) -> int:
    """``--workers``: a whole number of parallel workers, at most :data:`~xytable.core.budget.WORKERS_PER_CORE`
    per core of this machine."""
    value = positive_int("--workers")(text)
    try:
        return check_workers(value)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def compensator_names(text: str, option: str = "--compensator") -> list[str]:
    names = split_names(text, option)
    for name in names:
        for part in split_sum(name):  # a+b: the two added
            try:
                COMPENSATORS.get(part)  # a name, a plugin's, or the user's module:NAME (imported here)
            except InputError as exc:
                raise UsageError(str(exc)) from None
    return names


def weights_for(args: argparse.Namespace, names: list[str]) -> NNWeights | None:
    """The network's weights when ``nn`` or ``nn-online`` (its start) runs; ``--weights`` without them is refused."""
    if args.weights is None:
        return None
    if not any(COMPENSATORS.get(part).with_weights is not None for name in names for part in split_sum(name)):
        raise UsageError("--weights is only used with the nn compensator, or nn-online, which starts from them")
    return load_weights(args.weights)


def write_json(path: Path, doc: Any) -> None:
    """``doc`` as JSON at ``path``, through a temporary file renamed into place: never half a file."""
    import json

    try:
        write_text(path, json.dumps(doc, indent=2) + "\n", output=True)
    except OSError as exc:
        raise UsageError(f"cannot write {path}: {exc.strerror}") from None


def repeats_arg(*, auto: bool) -> Callable[[str], int | None]:
    """``--repeats``: a whole number of seeded repeats, or (where the command has one) ``auto``: None."""

    def parse(text: str) -> int | None:
        if auto and text == "auto":
            return None
        try:
            value = int(text)
        except ValueError:
            either = " or auto" if auto else ""
            raise argparse.ArgumentTypeError(f"--repeats must be a whole number{either}, got {text!r}") from None
        try:
            return check_repeats(value)
        except InputError as exc:
            raise argparse.ArgumentTypeError(f"--repeats {text}: {exc}") from None

    return parse


seed_arg = whole_number("--seed", least=0)

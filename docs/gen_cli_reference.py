"""The CLI reference page, written at build time from the parsers themselves (mkdocs-gen-files)."""

import argparse
import os

import mkdocs_gen_files

from xytable.cli import build_parser
from xytable.cli.train import load_training

os.environ["COLUMNS"] = "100"  # argparse wraps to the terminal: a fixed width for a stable page


def commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = dict(sub.choices)
    out["train"] = load_training().make_parser()  # train/train.py parses its own options
    return {"xytable": parser, **out}


def page() -> str:
    parts = ["# CLI reference\n\nEvery command's `--help`, generated from its parser when the site is built.\n"]
    for name, parser in commands().items():
        title = name if name == "xytable" else f"xytable {name}"
        parser.prog = title
        parts.append(f"## `{title}`\n\n```text\n{parser.format_help().rstrip()}\n```\n")
    return "\n".join(parts)


with mkdocs_gen_files.open("reference/cli.md", "w") as f:
    f.write(page())

"""The CLI reference page, written at build time from the parsers themselves, and the Scenario keys' page from
the keys themselves (mkdocs-gen-files)."""

import argparse
import os

import mkdocs_gen_files

from xytable.cli import build_parser
from xytable.cli.train import load_training
from xytable.sim.scenario_names import names_table

os.environ["COLUMNS"] = "100"  # wider than the help's own 88 columns (HELP_WIDTH): a stable page

PAGES = {  # each command's page, where its lines run (relative to reference/)
    "xytable": ("Command line, by example", "../cli.md"),
    "run": ("Command line, by example", "../cli.md"),
    "sweep": ("Scenario files and sweeps", "../scenarios.md"),
    "compare": ("The compensator lab", "../compensators.md"),
    "compare-plants": ("Plants and friction laws", "../plants.md"),
    "reproduce": ("Reproducing the paper", "../paper.md"),
    "circular-test": ("The circular test", "../circular-test.md"),
    "identify": ("Identification from logs", "../identification.md"),
    "robustness": ("Plants and friction laws", "../plants.md"),
    "loop": ("Servo loop analysis", "../loop.md"),
    "video": ("Videos", "../videos.md"),
    "bench": ("Performance", "../performance.md"),
    "train": ("Reproducing the paper: the network", "../paper.md#the-network"),
}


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
        page_title, link = PAGES[name]
        parts.append(f"## `{title}`\n\nSee [{page_title}]({link}).\n\n```text\n{parser.format_help().rstrip()}\n```\n")
    return "\n".join(parts)


with mkdocs_gen_files.open("reference/cli.md", "w") as f:
    f.write(page())


KEYS_PAGE = """# Scenario keys

The names of a run, generated from `xytable.sim.scenario_keys.KEYS` when the site is built: the scenario
file's dotted keys, which `Scenario.replace` and a sweep's axes take, and the short aliases that
`Scenario.from_names`, `xytable.run` and `xytable.Simulation` take as keywords too.  Objects (a `Params`, a
law, weights, a variation) go by keyword; see `Scenario.from_names`.

"""

with mkdocs_gen_files.open("reference/keys.md", "w") as f:
    f.write(KEYS_PAGE + names_table())

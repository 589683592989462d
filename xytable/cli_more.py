"""Subcommands beyond run and compare-plants."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the remaining subcommands to the ``xytable`` parser."""

"""``xytable train``: the training script ``train/train.py``, with its own options after the word train.

The script lives in the repository's ``train/`` folder, and the wheel ships a
copy inside the package (``xytable/train_script.py``), so the command works
from either without installing a second top-level package.  torch is an
extra: ``pip install 'xytable[train]'``.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

from xytable.cli.common import UsageError

TRAIN_HINT = "xytable train needs torch: pip install 'xytable[train]' (on CPU: pip install torch==2.13.0 first)"


def script_path() -> Path:
    package = Path(__file__).resolve().parent.parent
    for candidate in (package / "train_script.py", package.parent / "train" / "train.py"):
        if candidate.is_file():
            return candidate
    raise UsageError(f"cannot find the training script next to {package}")


def load_training() -> ModuleType:
    """The training script as a module (``main``, ``Config``); refuses with the install hint without torch."""
    if importlib.util.find_spec("torch") is None:  # found, not imported: a refusal of the options stays quick
        raise UsageError(TRAIN_HINT)
    if "xytable_train" in sys.modules:
        return sys.modules["xytable_train"]
    spec = importlib.util.spec_from_file_location("xytable_train", script_path())
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules["xytable_train"] = module
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "train", help="train the friction network (train/train.py); 'xytable train --help' for its options"
    )
    p.add_argument(
        "rest", nargs=argparse.REMAINDER, help="options of train/train.py, e.g. --quick --scenario FILE --out FILE"
    )
    p.set_defaults(func=cmd_train)


def cmd_train(args: argparse.Namespace) -> int:
    load_training().main(args.rest)
    return 0

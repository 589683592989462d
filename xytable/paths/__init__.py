"""Reference paths, by name: each is one module of this package."""

from __future__ import annotations

import dataclasses
from typing import Any

from xytable.core.law import Registry
from xytable.core.validate import InputError
from xytable.paths.base import Path
from xytable.paths.circle import Circle
from xytable.paths.diamond import Diamond
from xytable.paths.eight import Eight
from xytable.paths.square import Square
from xytable.paths.steps import Steps

PATHS: Registry[Any] = Registry("path")
for _cls in (Circle, Steps, Square, Diamond, Eight):
    PATHS.add(_cls)


def make_path(name: str, **params: Any) -> Path:
    """A path by name with some parameters set (``None`` keeps the default); bad names and values are refused."""
    cls = PATHS.get(name)
    known = {f.name for f in dataclasses.fields(cls) if f.init}  # what the constructor takes
    unknown = [k for k, v in params.items() if v is not None and k not in known]
    if unknown:
        raise InputError(f"{unknown[0]} does not apply to the {name} path (it takes {', '.join(sorted(known))})")
    return cls(**{k: v for k, v in params.items() if v is not None})


__all__ = ["PATHS", "Circle", "Diamond", "Eight", "Path", "Square", "Steps", "make_path"]

"""What compiled code is, as a digest: the disk cache's key for a law's entry and for the step.

numba compiles a function from its bytecode and from the values it finds
when it compiles: constants, closure cells, globals (numbers, tuples and
arrays are frozen in), and the functions it calls.  So the key covers all of
these, recursively, and never a file name: a function without a file (made
by ``exec``, ``python -c`` or a generated sum) is hashed by its code like
any other, and an edited helper module changes the key of every kernel that
reads it.  What the key cannot describe (an object of unknown type) is
hashed by its type and ``repr``.
"""

from __future__ import annotations

import enum
import hashlib
import math
import re
import types
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np


def code_key(fns: Iterable[Callable[..., Any]], *extra: object, swapped: Iterable[Any] = ()) -> str:
    """The sha256 (hex) of ``fns``, everything they read and call, and ``extra`` (versions, offsets).
    ``swapped`` are functions the compiled build replaces (the Python engine's table lookup): named, not read."""
    h = hashlib.sha256()
    seen: set[int] = {id(f) for f in swapped}
    for fn in fns:
        _value(h, fn, seen)
    h.update(repr(extra).encode())
    return h.hexdigest()


def _function(h: Any, fn: types.FunctionType, seen: set[int]) -> None:
    h.update(f"fn {fn.__module__}.{fn.__qualname__}".encode())
    _code(h, fn.__code__, fn.__globals__, seen)
    for cell in fn.__closure__ or ():
        try:
            _value(h, cell.cell_contents, seen)
        except ValueError:  # an empty cell
            h.update(b"empty cell")
    _value(h, fn.__defaults__, seen)


def _code(h: Any, code: types.CodeType, globals_: dict[str, Any], seen: set[int]) -> None:
    h.update(code.co_code)
    h.update(repr(code.co_names).encode())
    for const in code.co_consts:
        if isinstance(const, types.CodeType):  # a nested function or comprehension: its code too
            _code(h, const, globals_, seen)
        else:
            _value(h, const, seen)  # typed and delimited: 1.5, 23.0 and 1.52, 3.0 must differ
    for name in code.co_names:  # globals, and attributes of modules or classes the code reads (helper.GAINS)
        if name in globals_:
            value = globals_[name]
            h.update(f"global {name}".encode())
            if isinstance(value, types.ModuleType | type):
                _attributes(h, value, code.co_names, seen)
            else:
                _value(h, value, seen)


_LIBRARIES = {"numpy", "numba", "math", "cmath", "scipy"}  # hashed by name and version, not read through
# What numba freezes in from a class attribute (an enum's member, a constant): hashed by value.
_FROZEN = (bool, int, float, complex, str, bytes, tuple, np.ndarray, np.generic, enum.Enum)
_ADDRESS = re.compile(r" at 0x[0-9a-fA-F]+")  # in a repr: not what the object is, and not the same twice


def _attributes(h: Any, owner: types.ModuleType | type, names: tuple[str, ...], seen: set[int]) -> None:
    """The attributes named in ``names`` of a module or a class (an enum's members), and of the submodules and
    nested classes among them (``pkg.sub.GAIN``)."""
    h.update(f"{type(owner).__name__} {owner.__module__ if isinstance(owner, type) else ''}.{owner.__name__}".encode())
    if isinstance(owner, types.ModuleType) and owner.__name__.partition(".")[0] in _LIBRARIES:
        h.update(repr(getattr(owner, "__version__", "")).encode())
        return
    if id(owner) in seen:
        return
    seen.add(id(owner))
    space = vars(owner)
    for name in names:
        if name in space:
            h.update(f"attr {name}".encode())
            value = space[name]
            if isinstance(value, types.ModuleType | type):
                _attributes(h, value, names, seen)
            elif not isinstance(owner, type) or isinstance(value, _FROZEN):  # a class's methods: by name
                _value(h, value, seen)


def _value(h: Any, value: Any, seen: set[int]) -> None:
    if isinstance(value, bool | int | float | complex | str | bytes | type(None)):
        h.update(f"{type(value).__name__} {value!r}".encode())
        if isinstance(value, float) and math.isnan(value):
            h.update(b"nan")
    elif isinstance(value, np.ndarray):
        h.update(f"array {value.dtype.str} {value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, np.generic):
        h.update(f"scalar {value.dtype.str}".encode() + value.tobytes())
    elif isinstance(value, tuple | list):
        if id(value) in seen:  # a list that holds itself
            return
        seen.add(id(value))
        h.update(f"{type(value).__name__} {len(value)}".encode())
        for item in value:
            _value(h, item, seen)
    elif isinstance(value, types.FunctionType):
        if id(value) in seen:  # recursion, or a helper shared by two kernels: once is enough
            h.update(f"seen {value.__qualname__}".encode())
            return
        seen.add(id(value))
        _function(h, value, seen)
    elif isinstance(getattr(value, "py_func", None), types.FunctionType):  # a numba dispatcher
        _value(h, value.py_func, seen)
    elif isinstance(value, types.ModuleType | types.BuiltinFunctionType):
        h.update(f"{type(value).__name__} {getattr(value, '__module__', '')}.{value.__name__}".encode())
    else:
        h.update(f"{type(value).__module__}.{type(value).__qualname__} {_ADDRESS.sub('', repr(value))}".encode())


def files_of(fns: Iterable[Callable[..., Any]]) -> list[str]:
    """The source files of ``fns`` and of every plain function they call through their globals."""
    files: set[str] = set()
    seen: set[int] = set()

    def visit(f: Any) -> None:
        f = getattr(f, "py_func", f)
        if not isinstance(f, types.FunctionType) or id(f) in seen:
            return
        seen.add(id(f))
        files.add(f.__code__.co_filename)
        for name in f.__code__.co_names:
            visit(f.__globals__.get(name))

    for fn in fns:
        visit(fn)
    return sorted(files)

"""Laws (or paths) by name, the package's own and the user's.

A name is one of three things:

* a built-in name (``karnopp``, ``feedforward``, ``circle``);
* a reference to an object in the user's code, ``module:ATTR`` (imported as Python imports it, the working
  directory searched after the rest of the path) or ``path/to/file.py:ATTR`` (loaded from the file,
  relative to the working directory);
* the name of an installed plugin: an entry point in the registry's group (``xytable.compensators``,
  ``xytable.friction``, ``xytable.paths``), loaded the first time any name is looked up.

A law found by reference or plugin is registered under that name, the law renamed to it, so that a
scenario file, a sweep's worker and a comparison's row all name it the same way.  A reference is looked up
again when its file has changed since it was loaded, so a long-lived process runs the code a cache key
reads.  A plugin that raises on import is kept aside with its error: asking for it names the error, and
every other law works.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import importlib
import importlib.metadata
import importlib.util
import inspect
import os
import sys
import threading
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, TypeVar

from xytable.core import interrupts
from xytable.core.validate import InputError, InputTypeError

L = TypeVar("L")
FILE_MODULE_PREFIX = "xytable_user_"  # the modules of files loaded by path (importable by no name elsewhere)
_loaded: dict[str, str] = {}  # module name -> digest of the source it was loaded (or last reloaded) from
_lock = threading.RLock()  # one import of a user's file at a time; plugins load once


@dataclass
class Registry(Generic[L]):
    """Laws (or paths) by name: what the CLI and the API accept, and the list an error gives.

    ``group`` is the entry-point group of its plugins ("": none); ``accepts`` says whether a user's object
    may be registered (a law of the right kind, a path class) and ``expected`` what it should have been;
    ``arity``, the positional parameters a law's kernel takes (0: not checked).
    """

    kind: str
    items: dict[str, L] = field(default_factory=dict)
    group: str = ""
    accepts: Callable[[Any], bool] | None = None
    expected: str = ""
    renamed: Callable[[Any, str], Any] | None = None  # the object under another name (default: replace)
    references: bool = True  # module:NAME and file.py:NAME name the user's objects (else plugins only)
    arity: int = 0
    broken: dict[str, str] = field(default_factory=dict)  # plugins that failed to load: name -> why
    _builtin: list[str] = field(default_factory=list)
    _plugins_loaded: bool = False

    def add(self, item: L) -> L:
        """Register one of the package's own."""
        name = item.name  # type: ignore[attr-defined]
        if name in self.items:
            raise InputError(f"{self.kind} {name!r} is registered already")
        self.items[name] = item
        self._builtin.append(name)
        return item

    def builtin(self) -> tuple[L, ...]:
        """The package's own, in the order they were added (what every process has, whatever is installed)."""
        return tuple(self.items[n] for n in self._builtin)

    def names(self) -> tuple[str, ...]:
        self._load_plugins()
        return tuple(self.items)

    def get(self, name: str) -> L:
        if not isinstance(name, str):
            raise InputTypeError(f"{self.kind} must be a name or an object of its own, got {type(name).__name__}")
        self._load_plugins()
        if ":" in name and self.references and (name not in self.items or _stale(self.items[name])):
            return self._register(name, self._import(name), replace=True)
        if name in self.items:
            return self.items[name]
        if name in self.broken:
            raise InputError(f"{self.kind} plugin {name!r} failed to load: {self.broken[name]}")
        names = self.names()
        close = difflib.get_close_matches(name, names, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        refs = ", or module:NAME or file.py:NAME (your own)" if self.references else ""
        raise InputError(f"unknown {self.kind} {name!r}{hint}: choose one of {', '.join(names)}{refs}")

    def __iter__(self) -> Iterator[L]:
        self._load_plugins()
        return iter(tuple(self.items.values()))

    def __contains__(self, name: object) -> bool:
        """Whether ``name`` names one; a reference counts if it imports to the right kind of object."""
        if not isinstance(name, str):
            return False
        self._load_plugins()
        if name in self.items:
            return True
        if ":" not in name or not self.references:
            return False
        try:
            self.get(name)
        except InputError:
            return False
        return True

    # -- the user's objects ----------------------------------------------------------------------------------------

    def _import(self, ref: str) -> Any:
        where, _, attr = ref.rpartition(":")
        if not where or not attr.isidentifier():
            raise InputError(
                f"unknown {self.kind} {ref!r}: choose one of {', '.join(self.items)}, or give "
                "module:NAME or path/to/file.py:NAME"
            )
        return _attribute(where, attr, f"{self.kind} {ref!r}")

    def _register(self, name: str, obj: Any, *, replace: bool = False) -> L:
        if self.accepts is None or not self.accepts(obj):
            raise InputError(f"{self.kind} {name!r} is {_a(obj)}, not {self.expected}")
        self._check_kernel(name, obj)
        with _lock:
            if name in self.items and not replace:  # a plugin of that name, or the same reference twice
                return self.items[name]
            item = self.renamed(obj, name) if self.renamed is not None else dataclasses.replace(obj, name=name)
            self.items[name] = item
            return item

    def _check_kernel(self, name: str, obj: Any) -> None:
        """A kernel must take the kind's positional arguments: else it would fail inside a run, as a bug."""
        if not self.arity:
            return
        try:
            params = inspect.signature(obj.kernel).parameters.values()
        except (TypeError, ValueError):
            return  # a compiled or built-in callable: nothing to read
        positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
        if len(positional) != self.arity:
            raise InputError(
                f"{self.kind} {name!r}: its kernel {obj.kernel.__name__} takes {len(positional)} "
                f"arguments, not the {self.arity} a {self.kind} kernel is called with"
            )

    def _load_plugins(self) -> None:
        if self._plugins_loaded or not self.group:
            return
        with _lock:
            if self._plugins_loaded:
                return
            self._plugins_loaded = True
            for ep in importlib.metadata.entry_points(group=self.group):
                self._load_plugin(ep)

    def _load_plugin(self, ep: Any) -> None:
        if ep.name in self.items:
            warnings.warn(
                f"the {self.kind} plugin {ep.name} = {ep.value} shadows the package's {ep.name!r}, which stays",
                stacklevel=3,
            )
            return
        try:
            obj = ep.load()
        except (Exception, SystemExit) as exc:  # a plugin is the user's code: any failure is its own, named
            self.broken[ep.name] = f"importing {ep.value} raised {type(exc).__name__}: {exc}"
            return
        try:
            self._register(ep.name, obj)
        except InputError as exc:
            self.broken[ep.name] = f"{ep.value}: {exc}"


def is_file_module(module: str) -> bool:
    """Whether a module is a file of the user's loaded by path here."""
    return module.startswith(FILE_MODULE_PREFIX)


def user_law(name: str, file: str, attr: str, params: dict[str, Any]) -> Any:
    """A law of the user's file by its reference, the file's absolute path and parameters: how such a law is
    unpickled in a worker process, which loads the file again (in whatever directory it runs)."""
    law = _attribute(file, attr, f"the law {name!r}")
    return dataclasses.replace(law, name=name).with_params(**params)


def is_user_name(name: str) -> bool:
    """Whether a name is a reference to the user's code (which a cache key must read, not just name)."""
    return ":" in name


def source_digest(name: str) -> str:
    """The digest of the source a reference's law was loaded from, "" if it has none: a sweep's cache key
    changes when the user edits the law (and :meth:`Registry.get` then loads the edit)."""
    where = name.rpartition(":")[0]
    module = _module_name(where) if where.endswith(".py") else where
    return _loaded.get(module, "")


def _attribute(where: str, attr: str, what: str) -> Any:
    module = _module(where, what)
    if not hasattr(module, attr):
        raise InputError(f"{what}: {where} has no {attr!r}")
    return getattr(module, attr)


def _stale(item: Any) -> bool:
    """Whether the file an item of the user's came from has changed since it was loaded: its kernel's module,
    or for a record without one (a sensor model), the module its reference names."""
    kernel = getattr(item, "kernel", None)
    if kernel is not None:
        module = sys.modules.get(getattr(kernel, "__module__", None) or "")
    else:
        where = str(getattr(item, "name", "")).rpartition(":")[0]
        module = sys.modules.get(_module_name(where) if where.endswith(".py") else where)
    path = getattr(module, "__file__", None)
    if module is None or path is None or module.__name__ not in _loaded:
        return False
    return _digest(path) != _loaded[module.__name__]


def _digest(path: str) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    except OSError:
        return ""


def _module(where: str, what: str) -> Any:
    with _lock:
        try:
            if where.endswith(".py"):
                return _from_file(Path(where), what)
            if os.getcwd() not in sys.path and "" not in sys.path:
                sys.path.append(os.getcwd())  # last, so a user's file cannot shadow an installed package
            module = importlib.import_module(where)
            path = getattr(module, "__file__", None)
            if path is not None and module.__name__ in _loaded and _digest(path) != _loaded[module.__name__]:
                module = importlib.reload(module)
            if path is not None:
                _loaded[module.__name__] = _digest(path)
            return module
        except InputError:
            raise
        except (KeyboardInterrupt, interrupts.Terminated):  # a signal while it imports: the user stopping us
            raise
        except BaseException as exc:  # the user's code: an ImportError, or whatever its import raises
            raise InputError(f"{what}: importing {where} raised {type(exc).__name__}: {exc}") from None


def _module_name(file: str) -> str:
    """A module name for a file of the user's, stable across processes (a worker loads it under the same)."""
    resolved = str(Path(file).resolve())
    return f"{FILE_MODULE_PREFIX}{Path(file).stem}_{hashlib.sha256(resolved.encode()).hexdigest()[:8]}"


def _from_file(file: Path, what: str) -> Any:
    if not file.is_file():
        raise InputError(f"{what}: no file {str(file)!r}" + ("" if file.is_absolute() else f" in {os.getcwd()}"))
    name = _module_name(str(file))
    digest = _digest(str(file))
    if name in sys.modules and _loaded.get(name) == digest:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, file.resolve())
    if spec is None or spec.loader is None:
        raise InputError(f"{what}: {str(file)!r} is not a Python file")
    module = importlib.util.module_from_spec(spec)
    old = sys.modules.get(name)
    sys.modules[name] = module  # before running it: dataclasses and pickling look the module up by name
    try:
        spec.loader.exec_module(module)
    except BaseException:
        if old is None:
            del sys.modules[name]
        else:  # a broken edit: the last good version stays
            sys.modules[name] = old
        raise
    _loaded[name] = digest
    return module


def _a(obj: Any) -> str:
    if isinstance(obj, type):
        return f"the class {obj.__qualname__}"
    kind = type(obj).__name__
    return f"{'an' if kind[:1].lower() in 'aeiou' else 'a'} {kind}"

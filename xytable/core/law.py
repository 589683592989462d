"""A law (a plant friction model or a compensator) declared once, run by both engines.

A law is one module that declares:

* its parameters: a frozen dataclass with units in the field names, which
  validates itself in ``__post_init__``;
* how they become context words (``pack``; default: the fields in order) and
  the size of its per-axis state (``state_size``), which may depend on them;
* its kernel: a plain function of floats that indexes the context word by
  word (no slicing, no numpy calls), so that CPython runs it as it is and
  numba compiles it unchanged;
* for a compensator, the signals it reads (:mod:`xytable.core.signals`).

Kernel signatures (``ctx`` is the run's context, ``p`` and ``s`` the offsets
of this axis' parameter and state words in it):

* friction: ``kernel(ctx, p, s, v_m_s, f_applied_n, x_m, mass_kg, dt_s) -> friction force (N)``,
  called once per physics step, so a stateful law advances its state in place;
* compensator: ``kernel(ctx, p, s, sig) -> u_c (N)``, called once per control
  sample, with ``sig`` the offset of this axis' signal words.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math
import sys
import types
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

from xytable.core import registry
from xytable.core import signals as signal_words
from xytable.core.registry import Registry
from xytable.core.signals import SIGNALS
from xytable.core.validate import InputError, InputTypeError, check_number

L = TypeVar("L", bound="Law")

Words = Any  # a run's context: a float64 array in compiled code, a list of floats in Python


class Block:
    """Named words of one part of the context, declared in order: ``A, B = Block("a", "b")`` gives each
    entry's offset.  An entry of several words is ``("weights", 36)``; the next starts after it.

    :meth:`pack` lays the words out from their names, so that what a law packs and what its kernel reads
    are the one declaration.
    """

    def __init__(self, *entries: str | tuple[str, int]) -> None:
        named = [(e, 1) if isinstance(e, str) else e for e in entries]
        self.names = tuple(n for n, _ in named)
        if len(set(self.names)) != len(self.names):
            raise InputError(f"duplicate word names in {self.names}")
        self.sizes = tuple(int(size) for _, size in named)
        starts = [sum(self.sizes[:i]) for i in range(len(named))]
        self.index = dict(zip(self.names, starts, strict=True))

    def __iter__(self) -> Iterator[int]:
        return iter(self.index.values())

    def __len__(self) -> int:
        return sum(self.sizes)

    def pack(self, **named: Any) -> list[float]:
        """The block's words from its entries by name, which must be all of them, in the declared order; an
        entry of several words takes a sequence of exactly that many."""
        if tuple(named) != self.names:
            missing, extra = set(self.names) - set(named), set(named) - set(self.names)
            why = f"missing {sorted(missing)}" if missing else f"unknown {sorted(extra)}" if extra else "out of order"
            raise InputError(f"Block.pack: {why}; the block is {self.names}")
        out: list[float] = []
        for (name, value), size in zip(named.items(), self.sizes, strict=True):
            words = [float(value)] if size == 1 and not hasattr(value, "__len__") else [float(v) for v in value]
            if len(words) != size:
                raise InputError(f"Block.pack: {name} is {size} words, got {len(words)}")
            out += words
        return out


def offsets(params_type: type, *names: str) -> range:
    """Word offsets of a parameter dataclass's fields as ``pack`` lays them out.

    ``names`` must be the dataclass's fields in declaration order, so a kernel's
    constants cannot silently point at the wrong parameter.
    """
    declared = tuple(f.name for f in dataclasses.fields(params_type))
    if names != declared:
        raise InputTypeError(f"offsets({params_type.__name__}, ...) must name its fields in order: {declared}")
    return range(len(names))


def pack_fields(params: Any) -> list[float]:
    """The default packing: every field of the dataclass, in order, as a float."""
    return [float(getattr(params, f.name)) for f in dataclasses.fields(params)]


def no_state(_params: Any) -> int:
    return 0


@dataclass(frozen=True)
class Fixed:
    """A law's state size that its parameters do not change: ``state_size=Fixed(5)`` (a function, not a
    lambda, so that a law pickles to a worker process)."""

    words: int

    def __call__(self, _params: Any) -> int:
        return self.words


@dataclass(frozen=True)
class Law:
    """What both engines need of a law; see the module docstring.  ``params`` holds this law's parameters."""

    name: str
    kernel: Callable[..., float]
    params: Any
    doc: str = ""
    pack: Callable[[Any], Sequence[float]] = pack_fields
    state_size: Callable[[Any], int] = no_state
    initial_state: Callable[[Any], Sequence[float]] | None = None  # default: zeros
    # For the Python engine only: globals of the kernel to rebind for one run, e.g. a memoized
    # pure helper.  It must return the floats the helper would; the compiled engine never uses it.
    python_bindings: Callable[[], dict[str, Any]] | None = None

    def __post_init__(self) -> None:
        if not dataclasses.is_dataclass(self.params) or isinstance(self.params, type):
            raise InputTypeError(f"law {self.name!r}: params must be a dataclass instance, got {self.params!r}")
        if not callable(self.kernel):
            raise InputTypeError(f"law {self.name!r}: kernel must be a function")
        self._check_arity()

    KERNEL_ARGS: ClassVar[tuple[str, ...]] = ()  # what the engines call the kernel with, in order
    KIND: ClassVar[str] = "law"

    def _check_arity(self) -> None:
        """A kernel the engines cannot call is refused where the law is made, not in the step's first call."""
        if not self.KERNEL_ARGS:
            return
        fn = getattr(self.kernel, "py_func", self.kernel)  # a numba dispatcher's own function
        try:
            signature = inspect.signature(fn)
        except (TypeError, ValueError):  # a callable with no signature to read: the engines will say
            return
        try:
            signature.bind(*self.KERNEL_ARGS)
        except TypeError:
            n = len(
                [p for p in signature.parameters.values() if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
            )
            called = f"kernel({', '.join(self.KERNEL_ARGS)})"
            raise InputTypeError(  # as the registry words it for a law it is given by name
                f"{self.KIND} {self.name!r}: its kernel {getattr(fn, '__name__', 'kernel')} takes {n} arguments, not "
                f"the {len(self.KERNEL_ARGS)} a {self.KIND} kernel is called with: {called}"
            ) from None

    def __reduce_ex__(self, protocol: Any) -> Any:
        """A law from a file of the user's (not importable by name in another process) pickles as its name and
        parameters: the process that unpickles it loads the file again.  Any other law pickles as it is."""
        module = getattr(self.kernel, "__module__", None)  # None for a kernel made by exec (a sum's)
        if isinstance(module, str) and registry.is_file_module(module):
            fields = {f.name: getattr(self.params, f.name) for f in dataclasses.fields(self.params) if f.init}
            return registry.user_law, (self.name, sys.modules[module].__file__, self.kernel_attr(), fields)
        return super().__reduce_ex__(protocol)

    def kernel_attr(self) -> str:
        """The name under which the law's own module holds it (a reference's NAME), for pickling by reference."""
        module = sys.modules.get(self.kernel.__module__)
        attr = self.name.rpartition(":")[2]
        if module is not None and isinstance(getattr(module, attr, None), Law):
            return attr
        raise InputError(f"law {self.name!r}: its module holds it under no name it can be found by again")

    def with_params(self, params: Any = None, /, **changes: Any) -> Law:
        """A copy with other parameters: a whole new dataclass, or some fields changed."""
        new = params if params is not None else self.params
        if changes:
            new = dataclasses.replace(new, **changes)
        if type(new) is not type(self.params):
            raise InputTypeError(f"law {self.name!r} takes {type(self.params).__name__}, got {type(new).__name__}")
        return dataclasses.replace(self, params=new)

    def kernels(self) -> tuple[Callable[..., float], ...]:
        """Every kernel a run of this law calls through the law table: its own (a sum adds its parts')."""
        return (self.kernel,)

    def python_kernel(self) -> Callable[..., float]:
        """The kernel as the Python engine runs it for one run (with ``python_bindings`` applied)."""
        if self.python_bindings is None:
            return self.kernel
        fn = self.kernel
        globals_ = {**fn.__globals__, **self.python_bindings()}
        clone = types.FunctionType(fn.__code__, globals_, fn.__name__, fn.__defaults__, fn.__closure__)
        clone.__qualname__ = fn.__qualname__
        return clone

    def param_words(self) -> list[float]:
        return list(self._words[0])

    def state_words(self) -> list[float]:
        return list(self._words[1])

    @functools.cached_property
    def _words(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Parameter and initial state words, packed once per law object (it is frozen)."""
        params = tuple(float(w) for w in self.pack(self.params))
        if not all(math.isfinite(w) for w in params):
            raise InputError(f"law {self.name!r}: its parameters pack to non-finite numbers")
        n = int(self.state_size(self.params))
        if self.initial_state is None:
            return params, (0.0,) * n
        state = tuple(float(w) for w in self.initial_state(self.params))
        if len(state) != n:
            raise InputError(f"law {self.name!r}: initial state has {len(state)} words, state_size says {n}")
        return params, state


@dataclass(frozen=True)
class FrictionLaw(Law):
    """A plant friction law, per axis: it reads the true velocity, the applied force, the position and its state.

    The kernel, ``kernel(ctx, p, s, v_m_s, f_applied_n, x_m, mass_kg, dt_s) -> F (N)``, is called once per
    physics step and indexes the context word by word (see :mod:`xytable.core.law`), so that CPython runs it
    as it is and numba compiles it unchanged.  The registered laws are in :data:`xytable.FRICTION_LAWS`.

    Parameters
    ----------
    name : str
        The law's name (a registry's key).
    kernel : callable
        The friction force (N) over the coming step, opposing motion; a stateful law advances its state words
        (at ``ctx[s:]``) in place.
    params : dataclass instance
        Its parameters, with units in the field names (``static_pos_n``, ``stribeck_pos_m_s``, ...).
    doc : str, default ""
        One line on what it is.
    pack : callable, default every field in order
        ``pack(params) -> sequence of float``: the parameter words the kernel reads at ``ctx[p:]``.
    state_size : callable, default no state
        ``state_size(params) -> int``: the words of per-axis state (:class:`Fixed` for a constant).
    initial_state : callable, optional
        ``initial_state(params) -> sequence of float``; default zeros.
    python_bindings : callable, optional
        For the Python engine only: globals of the kernel to rebind for one run (a memoized pure helper).
    levels : tuple of str, default ()
        The parameter fields that are friction force levels (N): a scale, drift or ripple
        (:mod:`xytable.physics.variation`) multiplies these and nothing else.
    level_offsets : tuple of int, optional
        Where each level sits among the packed words; required with a ``pack`` of the law's own.
    check_step : callable, optional
        ``check_step(params, mass_kg, dt_s)`` refuses parameters whose discrete law would be unstable on an
        axis of that inertia (kg) at that step (s).
    steady_state : callable, optional
        ``steady_state(v_m_s, params)``: the force (N) at steady sliding (numpy, any shape), for training and
        plots.
    mujoco_edit : callable, optional
        ``mujoco_edit(spec, joint_name, params)`` for a law MuJoCo computes itself: it adds the law to the
        model, and the kernel then contributes nothing (:attr:`native`).

    Raises
    ------
    InputTypeError
        ``params`` not a dataclass instance, or ``kernel`` not callable.
    InputError
        ``levels`` that are not fields of ``params``, or a ``pack`` of its own without matching
        ``level_offsets``.

    Examples
    --------
    >>> import numpy as np
    >>> from xytable import FRICTION_LAWS
    >>> karnopp = FRICTION_LAWS.get("karnopp")
    >>> karnopp.levels
    ('static_pos_n', 'static_neg_n', 'drop_pos_n', 'drop_neg_n')
    >>> karnopp.scaled(2.0).params.static_pos_n        # N: Table 1's 3.8 N doubled
    7.6
    >>> f = karnopp.steady_state(np.array([-0.1, 0.0, 0.1]), karnopp.params)   # at -0.1, 0, 0.1 m/s
    >>> np.round(f, 2).tolist()                        # N, opposing the motion
    [-3.01, 0.0, 3.01]
    >>> karnopp.native, FRICTION_LAWS.get("frictionloss").native
    (False, True)
    """

    KERNEL_ARGS: ClassVar[tuple[str, ...]] = ("ctx", "p", "s", "v_m_s", "f_applied_n", "x_m", "mass_kg", "dt_s")
    KIND: ClassVar[str] = "friction law"

    levels: tuple[str, ...] = ()
    # Where each level sits among the packed words; None: the dataclass field's index, which is where the
    # default pack puts it.  A law with a pack of its own must give it (a variation rewrites those words).
    level_offsets: tuple[int, ...] | None = None
    check_step: Callable[[Any, float, float], None] | None = None
    steady_state: Callable[[Any, Any], Any] | None = None
    mujoco_edit: Callable[[Any, str, Any], None] | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        names = {f.name for f in dataclasses.fields(self.params)}
        unknown = [n for n in self.levels if n not in names]
        if unknown:
            raise InputError(f"friction law {self.name!r}: levels {unknown} are not fields of its parameters")
        if self.levels and self.pack is not pack_fields and self.level_offsets is None:
            raise InputError(
                f"friction law {self.name!r} packs its own words: declare level_offsets, where each of "
                f"its levels {self.levels} is among them"
            )
        if self.level_offsets is not None and len(self.level_offsets) != len(self.levels):
            raise InputError(
                f"friction law {self.name!r}: {len(self.level_offsets)} level_offsets for {len(self.levels)} levels"
            )

    def level_words(self) -> tuple[int, ...]:
        """Each level's offset among the law's packed parameter words."""
        if self.level_offsets is not None:
            return self.level_offsets
        names = [f.name for f in dataclasses.fields(self.params)]
        return tuple(names.index(n) for n in self.levels)

    @property
    def native(self) -> bool:
        """True for a law MuJoCo computes (it runs on the MuJoCo plant only)."""
        return self.mujoco_edit is not None

    def scaled(self, factor: float) -> FrictionLaw:
        """The law with every friction level multiplied by ``factor``."""
        check_number(f"friction law {self.name!r}", "scale", factor, positive=True, allow_zero=False)
        return self.with_params(**{n: getattr(self.params, n) * factor for n in self.levels})  # type: ignore[return-value]

    def check(self, mass_kg: float, dt_s: float) -> None:
        if self.check_step is not None:
            self.check_step(self.params, mass_kg, dt_s)


@dataclass(frozen=True)
class CompensatorLaw(Law):
    """u_c of Eq. 10, per axis.  ``reads`` names the signals of :mod:`xytable.core.signals` that it uses.

    The kernel, ``kernel(ctx, p, s, sig) -> u_c (N)``, is called once per control sample, with ``sig`` the
    offset of this axis' signal words; it indexes the context word by word (see :mod:`xytable.core.law`).
    ``for_run(law, run)``, if given, adapts a law chosen *by name* to the run it joins (``run`` has ``params``,
    ``axis`` (0 or 1), ``servo`` and ``mass_kg`` of that axis, ``plant_friction`` and ``path``): the servo's
    gains, the axis mass, the path's period.  A law given as an object is used as it is.  The registered laws
    are in :data:`xytable.COMPENSATORS`.

    Parameters
    ----------
    name : str
        The law's name (a registry's key).
    kernel : callable
        u_c (N) of this sample, added to the feedback u_r; state words at ``ctx[s:]`` are updated in place.
    params : dataclass instance
        Its parameters, with units in the field names.
    doc, pack, state_size, initial_state, python_bindings
        As for :class:`FrictionLaw`: a line of doc, the parameter words, the per-axis state's size and start,
        and the Python engine's rebindings.
    reads : tuple of str, default ()
        The signals the kernel reads (``v_meas`` in m/s, ``x_ref`` in m, ``u_r_prev`` in N, ...); one it names
        without declaring it is refused.
    for_run : callable, optional
        ``for_run(law, run) -> CompensatorLaw``: the law adapted to the run, when chosen by name.
    takes_nominal : bool, default False
        By name, it believes a nominal friction (FrictionParams) a user may give.
    with_weights : callable, optional
        ``with_weights(law, weights)``: the law running other network weights.
    uses_network : bool, default False
        It runs the 5-5-1 network (the run records the network's digest).
    oracle : bool, default False
        By name, it knows the plant's own friction.
    learns : bool, default False
        It adapts during the run (compare draws its learning curve).
    parts : tuple of str, default ()
        A sum's parts, by name; () for a law of its own.
    reports : callable, optional
        ``reports(params, state) -> {name: float}``: what it has learned, by name with its unit in the name
        (``theta``, ``pulse_height_n``), from its parameters and one axis' state words (a numpy array).  A
        run reports it in ``metrics.json``'s ``learned``, and once per period of the path in the trace.

    Raises
    ------
    InputTypeError
        ``params`` not a dataclass instance, or ``kernel`` not callable.
    InputError
        ``reads`` naming an unknown signal, or a kernel reading a signal it does not declare.

    Examples
    --------
    A viscous compensator, u_c = B v_meas; ``xytable.run(compensator=law)`` runs it (the compiled engine
    compiles a new law once per process, the Python engine runs it as it is):

    >>> from dataclasses import dataclass
    >>> from xytable import CompensatorLaw, offsets
    >>> from xytable.core.signals import V_MEAS
    >>> @dataclass(frozen=True)
    ... class Viscous:
    ...     gain_n_s_per_m: float = 0.4
    >>> (GAIN,) = offsets(Viscous, "gain_n_s_per_m")
    >>> def viscous(ctx, p, s, sig):
    ...     return ctx[p + GAIN] * ctx[sig + V_MEAS]
    >>> law = CompensatorLaw(name="viscous", kernel=viscous, params=Viscous(), reads=("v_meas",))
    >>> law.with_params(gain_n_s_per_m=0.8).params
    Viscous(gain_n_s_per_m=0.8)
    >>> CompensatorLaw(name="viscous", kernel=viscous, params=Viscous())
    Traceback (most recent call last):
    ...
    xytable.core.validate.InputError: compensator 'viscous' reads ['v_meas'] without declaring them in reads=

    The registered laws carry what callers read of them:

    >>> from xytable import COMPENSATORS
    >>> COMPENSATORS.get("nn").reads, COMPENSATORS.get("nn").uses_network, COMPENSATORS.get("model").oracle
    (('v_meas',), True, True)
    """

    KERNEL_ARGS: ClassVar[tuple[str, ...]] = ("ctx", "p", "s", "sig")
    KIND: ClassVar[str] = "compensator"

    reads: tuple[str, ...] = ()
    for_run: Callable[[Any, Any], Any] | None = None
    # What the law takes and is, which callers read instead of its name:
    takes_nominal: bool = False  # by name, it believes a nominal friction (FrictionParams) a user may give
    with_weights: Callable[[Any, Any], Any] | None = None  # the law running other network weights
    uses_network: bool = False  # it runs the 5-5-1 network (the run records the network's digest)
    oracle: bool = False  # by name, it knows the plant's own friction
    learns: bool = False  # it adapts during the run (compare draws its learning curve)
    parts: tuple[str, ...] = ()  # a sum's parts, by name; () for a law of its own
    reports: Callable[[Any, Any], dict[str, float]] | None = None  # (params, state) -> learned, by name

    def learned(self, state: Any) -> dict[str, float]:
        """What it has learned by the state words ``state`` of one axis, by name; {} for a law that reports
        nothing."""
        if self.reports is None:
            return {}
        return {name: float(value) for name, value in self.reports(self.params, state).items()}

    @property
    def part_names(self) -> tuple[str, ...]:
        """The names of the laws this one adds up: its own, or a sum's parts'."""
        return self.parts or (self.name,)

    def __post_init__(self) -> None:
        super().__post_init__()
        unknown = [r for r in self.reads if r not in SIGNALS]
        if unknown:
            raise InputError(f"compensator {self.name!r} reads unknown signals {unknown}: choose from {SIGNALS}")
        # The step writes the reference and time words only for runs whose laws declare them: a kernel
        # that reads one undeclared would read zeros, so its signal names are checked against `reads`.
        used = signals_named_in(self.kernel)
        if not used.issubset(self.reads):
            raise InputError(
                f"compensator {self.name!r} reads {sorted(used - set(self.reads))} without declaring them in reads="
            )


def signals_named_in(fn: Callable[..., Any]) -> set[str]:
    """The signals whose constants (``V_MEAS``, ...) ``fn`` and the functions it calls name."""
    found: set[str] = set()
    seen: list[Any] = []

    def visit(f: Any) -> None:
        if not isinstance(f, types.FunctionType) or f in seen:
            return
        seen.append(f)
        for name in f.__code__.co_names:
            value = f.__globals__.get(name)
            if name.lower() in SIGNALS and value == getattr(signal_words, name, None):
                found.add(name.lower())
            visit(value)

    visit(fn)
    return found


def resolve(registry: Registry[L], value: str | L, expected: type) -> L:
    """A law given by name or as an object; a wrong kind of object is a TypeError naming it."""
    if isinstance(value, str):
        return registry.get(value)
    if not isinstance(value, expected):
        raise InputTypeError(f"{registry.kind} must be a name or a {expected.__name__}, got {type(value).__name__}")
    return value

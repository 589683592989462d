"""Two compensators added: ``feedforward+nn-online`` is u_c = u_c(feedforward) + u_c(nn-online).

The sum is a law of its own: its parameter words are the first law's then
the second's, its state likewise, and its kernel calls the two kernels at
their offsets.  The kernel is generated once per pair of kernels and offset
layout, so the compiled engine compiles it like any law and a sweep reuses
it.
"""

from __future__ import annotations

import dataclasses
import threading
from dataclasses import dataclass
from typing import Any

from xytable.core.law import CompensatorLaw

_kernels: dict[tuple[Any, Any, int, int], Any] = {}
_lock = threading.Lock()


@dataclass(frozen=True)
class Sum:
    """The two laws added."""

    first: CompensatorLaw
    second: CompensatorLaw


@dataclass(frozen=True)
class SumLaw(CompensatorLaw):
    """A sum's law.  Its kernel is generated, so it pickles as the sum of its parts (to a worker process)."""

    def __reduce__(self) -> tuple[Any, tuple[CompensatorLaw, CompensatorLaw]]:
        return compose, (self.params.first, self.params.second)


def _sum_kernel(ka: Any, kb: Any, p_off: int, s_off: int) -> Any:
    """``ka`` at (p, s) plus ``kb`` at (p + p_off, s + s_off): one function object per layout."""
    key = (ka, kb, p_off, s_off)
    with _lock:
        if key not in _kernels:
            source = (
                "def compensate_sum(ctx, p, s, sig):\n"
                f"    return first(ctx, p, s, sig) + second(ctx, p + {p_off}, s + {s_off}, sig)\n"
            )
            names: dict[str, Any] = {"first": ka, "second": kb}
            exec(compile(source, f"<xytable sum of {ka.__name__} and {kb.__name__}>", "exec"), names)
            _kernels[key] = names["compensate_sum"]
        return _kernels[key]


def split_sum(name: str) -> list[str]:
    """The parts of a sum by name, ``a+b``: the one place that reads the syntax."""
    return [part.strip() for part in name.split("+")]


def compose_all(laws: list[CompensatorLaw]) -> CompensatorLaw:
    """The sum of one or more laws, left to right."""
    law = laws[0]
    for part in laws[1:]:
        law = compose(law, part)
    return law


def compose(first: CompensatorLaw, second: CompensatorLaw) -> CompensatorLaw:
    """The law whose output is ``first``'s plus ``second``'s, each with its own parameters and state."""
    if first.python_bindings is not None or second.python_bindings is not None:
        first, second = _plain(first), _plain(second)
    p_off = len(first.param_words())
    s_off = len(first.state_words())
    return SumLaw(
        name=f"{first.name}+{second.name}",
        kernel=_sum_kernel(first.kernel, second.kernel, p_off, s_off),
        params=Sum(first, second),
        doc=f"{first.name} plus {second.name}",
        pack=_pack,
        state_size=_state_size,
        initial_state=_initial_state,
        reads=tuple(dict.fromkeys((*first.reads, *second.reads))),
        takes_nominal=first.takes_nominal or second.takes_nominal,
        uses_network=first.uses_network or second.uses_network,
        oracle=first.oracle or second.oracle,
        learns=first.learns or second.learns,
        parts=(*first.part_names, *second.part_names),
    )


def _pack(p: Sum) -> list[float]:
    return [*p.first.param_words(), *p.second.param_words()]


def _state_size(p: Sum) -> int:
    return len(p.first.state_words()) + len(p.second.state_words())


def _initial_state(p: Sum) -> list[float]:
    return [*p.first.state_words(), *p.second.state_words()]


def _plain(law: CompensatorLaw) -> CompensatorLaw:
    """A law without Python-only bindings (a sum runs its parts' kernels as they are)."""
    return dataclasses.replace(law, python_bindings=None)

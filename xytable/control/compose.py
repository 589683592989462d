"""Two compensators added: ``feedforward+nn-online`` is u_c = u_c(feedforward) + u_c(nn-online).

The sum is a law of its own, with one kernel for every sum: its parameter
words are where its second part starts (two offsets), then each part's
block as a law of its own has it (its kernel's id, then its words); its
state is the first part's then the second's.  The kernel calls each part
through :func:`~xytable.core.kernel_ids.call_compensator` by the id before
its block, so no code is generated per pair or per layout, and the compiled
engine compiles a sum once, whatever its parts.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from xytable.core.kernel_ids import COMPENSATOR, call_compensator, kernel_id
from xytable.core.law import Block, CompensatorLaw, Words

SECOND_P, SECOND_S = Block("second_params", "second_state")  # the second part's block and state, from p and s
FIRST = len(Block("second_params", "second_state", "first_id"))  # the first part's block, from p


@dataclass(frozen=True)
class Sum:
    """The two laws added."""

    first: CompensatorLaw
    second: CompensatorLaw


def compensate_sum(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: the first part at (p + FIRST, s) plus the second at the offsets its words hold."""
    first = call_compensator(ctx, p + FIRST, s, sig)
    return first + call_compensator(ctx, p + int(ctx[p + SECOND_P]), s + int(ctx[p + SECOND_S]), sig)


@dataclass(frozen=True)
class SumLaw(CompensatorLaw):
    """A sum's law.  It pickles as the sum of its parts (to a worker process), whose kernel ids are this
    process's own."""

    def __reduce__(self) -> tuple[Any, tuple[CompensatorLaw, CompensatorLaw]]:
        return compose, (self.params.first, self.params.second)

    def kernels(self) -> tuple[Any, ...]:
        return (self.kernel, *self.params.first.kernels(), *self.params.second.kernels())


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
    return SumLaw(
        name=f"{first.name}+{second.name}",
        kernel=compensate_sum,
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
        reports=_reports if first.reports is not None or second.reports is not None else None,
    )


def _reports(p: Sum, state: Any) -> dict[str, float]:
    """Each part's learned quantities from its own state words; a name both report is prefixed by its part's."""
    split = len(p.first.state_words())
    first, second = p.first.learned(state[:split]), p.second.learned(state[split:])
    both = set(first) & set(second)
    named = [(p.first.name, first), (p.second.name, second)]
    return {(f"{part}.{k}" if k in both else k): v for part, values in named for k, v in values.items()}


def _pack(p: Sum) -> list[float]:
    first, second = p.first.param_words(), p.second.param_words()
    ids = [float(kernel_id(COMPENSATOR, part.kernel)) for part in (p.first, p.second)]
    return [FIRST + len(first) + 1, len(p.first.state_words()), ids[0], *first, ids[1], *second]


def _state_size(p: Sum) -> int:
    return len(p.first.state_words()) + len(p.second.state_words())


def _initial_state(p: Sum) -> list[float]:
    return [*p.first.state_words(), *p.second.state_words()]


def _plain(law: CompensatorLaw) -> CompensatorLaw:
    """A law without Python-only bindings (a sum runs its parts' kernels as they are)."""
    return dataclasses.replace(law, python_bindings=None)

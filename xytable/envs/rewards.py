"""The environments' reward kinds: declared records that say what each needs, so that nothing compares a name.

    kind = reward_kind("ideal")
    kind.needs_ideal_loop      # True: the episode computes where the ideal loop has the table

A kind is the error the reward is minus the mean of, over a step's samples:
the contour error (``contour``), or the distance from where the ideal loop
would have the table (``ideal``: the same sampled cascade, frictionless, with
exact sensors; the error that friction and the converters add).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.control import loop_model
from xytable.control.loop_model import LoopModel
from xytable.core.validate import InputError
from xytable.engine import words as W
from xytable.physics.params import Params


@dataclass(frozen=True)
class RewardKind:
    """One reward: its name, what it is minus, and whether it needs the ideal loop's positions."""

    name: str
    help: str
    needs_ideal_loop: bool = False


REWARDS: dict[str, RewardKind] = {
    k.name: k
    for k in (
        RewardKind("contour", "minus the contour error: the distance of the true position from the path"),
        RewardKind(
            "ideal",
            "minus the distance from where the ideal loop (frictionless, exact sensors) would have the table",
            needs_ideal_loop=True,
        ),
    )
}


def reward_kind(reward: Any) -> RewardKind:
    """The kind a name (or a kind of :data:`REWARDS`) asks for; an unknown one is refused by name."""
    if isinstance(reward, RewardKind) and REWARDS.get(reward.name) == reward:
        return reward
    if isinstance(reward, str) and reward in REWARDS:
        return REWARDS[reward]
    raise InputError(f"unknown reward {reward!r}: choose one of {', '.join(REWARDS)}")


def ideal_positions(params: Params, inp: np.ndarray) -> np.ndarray:
    """Where the ideal loop has each axis at each sample (n, 2): the same sampled cascade on a frictionless axis
    with exact sensors (:mod:`xytable.control.loop_model`), from rest on the reference.  The distance from it
    is the error that friction and the converters add to the loop's own lag, which no compensation removes."""
    out = np.empty((len(inp), 2))
    for axis, (c, mass) in enumerate(zip(params.axis_controllers, params.axis_mass_kg, strict=True)):
        model = LoopModel(c.kp_per_s, c.kv_rad_s, c.ti_s, c.sample_s, c.velocity_ff, c.velocity_filter_s, mass)
        words = [*model.words(), *[0.0] * len(loop_model.STATE)]
        q, m = 0, len(loop_model.WORDS)
        x_ref, v_ref = inp[:, W.input_column("ref", axis)].tolist(), inp[:, W.input_column("ref_vel", axis)].tolist()
        col = out[:, axis]
        for k in range(len(inp)):
            col[k] = words[m + loop_model.X] if words[m + loop_model.PRIMED] else x_ref[0]
            loop_model.advance(words, q, m, x_ref[k], v_ref[k])
    return out

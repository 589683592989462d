"""Domain randomisation: the scenario keys an environment draws at each reset, each from a (lo, hi) range.

    Randomization({"plant.scale": (0.8, 1.2), "plant.seed": (0, 2**31 - 1)})

A key is a dotted key of the scenario (:mod:`xytable.sim.scenario_keys`) that
the plant's friction variation sets (``plant.scale``, ``plant.spread_pct``,
``plant.seed``, ``plant.drift_pct``, ...): what may change from one episode to
the next while the path, the duration, the servo and the plant, made once for
every episode, stay.  A float is drawn uniformly in [lo, hi], an integer
uniformly from lo..hi inclusive, in the keys' order whatever the dict's, one
draw of the env's generator per key whose lo < hi (a key with lo == hi is
that value, and draws nothing).  So ``{"plant.scale": (lo, hi), "plant.seed":
(0, 2**31 - 1)}`` draws what the deprecated ``friction_scale_range`` did.
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Mapping
from typing import Any

import numpy as np

from xytable.core.validate import InputError, InputTypeError
from xytable.physics.variation import Variation
from xytable.sim.scenario import Scenario
from xytable.sim.scenario_key import COMPLIANT, convert
from xytable.sim.scenario_keys import KEYS, ORDER
from xytable.sim.scenario_plant_keys import VARIATION_OPTIONS

RANDOMIZABLE = tuple(f"plant.{n}" for n in VARIATION_OPTIONS if KEYS[f"plant.{n}"].kind in ("float", "int"))
# drift and ripple vary the levels during a run: on the compliant table, the guideways' part only
IN_RUN = tuple(k for k in RANDOMIZABLE if k.startswith(("plant.drift", "plant.ripple")))
DRIVE_KEYS = ("plant.drive", "plant.feedback", "plant.motor_share", "plant.friction_motor")  # the compliant drive's
SEED_KEY = "plant.seed"  # a seed has no order: its ends are no extremes to check the scenario at
INFO_DTYPES = {"float": np.float64, "int": np.int64}


def _refused_key(key: Any) -> InputError:
    if not isinstance(key, str):
        return InputTypeError(f"randomize keys are dotted scenario keys (str), got {key!r}")
    said = f"randomize[{key!r}]"
    if key in DRIVE_KEYS:
        return InputError(
            f"{said}: the compliant plant's drive (its screw, play, feedback and friction split) is made once for "
            f"every episode; set it in the Scenario, or draw one of {', '.join(RANDOMIZABLE)}"
        )
    if key in KEYS:
        return InputError(
            f"{said}: not drawn per episode (the path, the duration, the servo and the plant are made once for "
            f"every episode); set it in the Scenario, or draw one of {', '.join(RANDOMIZABLE)}"
        )
    leaves = {k.rsplit(".", 1)[-1]: k for k in RANDOMIZABLE}
    close = difflib.get_close_matches(key.rsplit(".", 1)[-1], list(leaves), n=1, cutoff=0.5)
    more = f"did you mean {leaves[close[0]]}?" if close else f"the keys drawn per episode are {', '.join(RANDOMIZABLE)}"
    return InputError(f"{said}: unknown key; {more}")


def _range(key: str, value: Any) -> tuple[Any, Any]:
    """``value`` as the key's (lo, hi), each end of the key's type, lo <= hi."""
    said = f"randomize[{key!r}]"
    if not isinstance(value, tuple | list | np.ndarray) or np.shape(value) != (2,):
        raise InputTypeError(f"{said} must be a (lo, hi) range, got {value!r} (a fixed value goes in the Scenario)")
    ends = []
    for name, end in zip(("lo", "hi"), value, strict=True):
        try:
            ends.append(convert(KEYS[key], end))
        except InputError as exc:
            raise type(exc)(f"{said} {name} {exc}") from None
    if not ends[0] <= ends[1]:
        raise InputError(f"{said} must be (lo, hi) with lo <= hi, got {tuple(ends)!r}")
    return ends[0], ends[1]


class Randomization:
    """The checked ranges of ``randomize`` (dotted key -> (lo, hi)), in the keys' order; ``said`` names a key
    in refusals as the caller gave it (the deprecated keywords' own names)."""

    def __init__(self, randomize: Mapping[str, Any] | None = None, *, said: Mapping[str, str] | None = None) -> None:
        if randomize is None:
            randomize = {}
        if not isinstance(randomize, Mapping):
            raise InputTypeError(f"randomize must be a dict of dotted keys to (lo, hi) ranges, got {randomize!r}")
        for key in randomize:
            if key not in RANDOMIZABLE:
                raise _refused_key(key)
        self.ranges = {k: _range(k, randomize[k]) for k in sorted(randomize, key=ORDER.__getitem__)}
        self._said = dict(said or {})

    def name(self, key: str) -> str:
        return self._said.get(key, f"randomize[{key!r}]")

    def draw(self, rng: np.random.Generator) -> dict[str, Any]:
        """One episode's values: each key drawn from ``rng`` in the keys' order (none where lo == hi)."""
        out: dict[str, Any] = {}
        for key, (lo, hi) in self.ranges.items():
            if not hi > lo:
                out[key] = lo
            elif KEYS[key].kind == "int":
                out[key] = int(rng.integers(lo, hi, endpoint=True))
            else:
                out[key] = float(rng.uniform(lo, hi))
        return out

    def check_plant(self, base: Scenario) -> None:
        """Refuse a draw that the scenario's plant cannot feel: on the compliant table drift and ripple vary the
        guideways' levels, which ``plant.motor_share`` 1 leaves without friction."""
        share = getattr(base.plant, "motor_share", base.motor_share)  # a plant object's own, as it runs
        if getattr(base.plant, "name", base.plant) not in COMPLIANT or share < 1.0:
            return
        for key in self.ranges:
            if key in IN_RUN:
                raise InputError(
                    f"{self.name(key)}: on the compliant plant drift and ripple vary the guideways' friction, and "
                    "plant.motor_share 1 puts all of it on the motor side: no draw would change the run"
                )

    def check_ends(self, base: Scenario) -> None:
        """Refuse a range now rather than at a reset: the scenario is built at each end of each range (the high
        end first: where the amplifier cannot break friction away), the other keys at the scenario's values; a
        seed's ends are checked as seeds."""
        for key, (lo, hi) in self.ranges.items():
            for end in dict.fromkeys((hi, lo)):
                try:
                    if key == SEED_KEY:
                        dataclasses.replace(base.variation or Variation(), seed=end)
                    else:
                        base.replace(**{key: end})
                except InputError as exc:
                    raise InputError(f"{self.name(key)} {end:g}: {exc}") from None

    def info_dtypes(self) -> dict[str, Any]:
        """The numpy type of each drawn key's value in a reset's info."""
        return {key: INFO_DTYPES[KEYS[key].kind] for key in self.ranges}

"""The names a Scenario is built and changed by: the dotted keys of :data:`~xytable.sim.scenario_keys.KEYS`, and
the short aliases the keys declare (``radius_m`` for ``path.radius_m``, ``duration_s`` for ``run.duration_s``).

:meth:`Scenario.from_names <xytable.sim.scenario.Scenario.from_names>`, :func:`xytable.run` and
:class:`xytable.Simulation` take either; :meth:`Scenario.replace <xytable.sim.scenario.Scenario.replace>` and
the scenario file take the dotted keys.  :func:`names_table` is the one table of them, which the API
reference shows.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from typing import Any

from xytable.core.validate import InputError
from xytable.paths import PATHS
from xytable.sim.scenario_file import at, hint
from xytable.sim.scenario_key import Draft, convert
from xytable.sim.scenario_keys import ALIASES, KEYS, ORDER, feed_sets_frequency


def dotted_names(names: Mapping[str, Any]) -> dict[str, Any]:
    """``names`` by their dotted keys: an alias becomes its key, a None is left out (the default).  Refuses an
    unknown name, with the closest, and a key given twice (by its alias and by itself)."""
    out: dict[str, Any] = {}
    for name, value in names.items():
        key = ALIASES.get(name, name)
        if key not in KEYS:
            close = difflib.get_close_matches(name, [*ALIASES, *KEYS], n=1, cutoff=0.6)
            raise at(None, name, "unknown key" + (f"; did you mean {close[0]}?" if close else hint(name)))
        if key in out or (key != name and key in names):
            raise at(None, key, f"given twice: as {key} and as its alias {KEYS[key].alias}")
        if value is not None:
            out[key] = value
    return out


def apply_keys(draft: Draft, dotted: Mapping[str, Any], *, where: tuple[str, str] | None = None) -> Draft:
    """The draft of a Scenario's fields with ``dotted`` set, each value checked by what it builds (the whole
    is not checked yet); ``where``, the file name and text the values came from, for ``file:line`` refusals."""
    unknown = [k for k in dotted if k not in KEYS]
    if unknown:
        raise at(where, unknown[0], "unknown key" + hint(unknown[0]))
    target = PATHS.get(dotted["path.name"]) if "path.name" in dotted else draft["path"]
    if "path.feed_m_s" in dotted and "path.frequency_hz" in dotted and feed_sets_frequency(target):
        raise at(where, "path.feed_m_s", "give the circle a feed or a frequency, not both")
    draft = dict(draft, friction=list(draft["friction"]), compensator=list(draft["compensator"]))
    for key in sorted(dotted, key=ORDER.__getitem__):
        k = KEYS[key]
        try:
            value = convert(k, dotted[key])
            if k.set is not None:
                k.set(draft, value)
        except InputError as exc:
            raise at(where, key, str(exc), like=exc) from None
    draft["friction"], draft["compensator"] = tuple(draft["friction"]), tuple(draft["compensator"])
    return draft


def names_table() -> str:
    """The keys as a Markdown table: dotted key, alias, type and help (the API reference's, generated)."""
    rows = ["| key | alias | type | what |", "|---|---|---|---|"]
    for name, k in KEYS.items():
        if k.set is None:
            continue  # recorded, not set
        what = k.help.replace("|", "\\|")
        rows.append(f"| `{name}` | {f'`{k.alias}`' if k.alias else ''} | {k.kind} | {what} |")
    return "\n".join(rows) + "\n"

"""The scenario file's JSON Schema, generated from its keys (:data:`~xytable.sim.scenario_keys.KEYS`).

Each table is an object of its keys, each key its type, choices, help and (where it does not depend on the path)
default; ``schema_version`` is the file's layout; a sweep's ``[sweep]`` table has its place too: lists of a key's
values, by dotted name (``"path.radius_m" = [...]``) or in tables, and ``[sweep.random]`` with ``n`` and
``seed``.  A run's ``--config`` takes no ``[sweep]``, which the schema cannot tell apart.

    python -m xytable.sim.scenario_schema docs/scenario.schema.json   # writes the published one (no PATH: stdout)

It holds the package's own keys: a plugin's path with fields of its own adds keys that it does not.
What a schema cannot say (a finite number, a path field that applies to the path named) the reader checks.
"""

from __future__ import annotations

import json
import sys
from typing import Any

from xytable.sim.scenario_file import SCENARIO_SCHEMA_VERSION
from xytable.sim.scenario_key import FORMATS, Key
from xytable.sim.scenario_keys import KEYS, TABLES

DIALECT = "https://json-schema.org/draft/2020-12/schema"


def value_schema(key: Key) -> dict[str, Any]:
    """What a value of ``key`` is, as :func:`~xytable.sim.scenario_key.convert` takes it."""
    if key.kind == "list":
        return {"type": "array", "items": {"enum": list(FORMATS)}, "minItems": 1}
    if key.kind == "params":  # NAME = number, the law's own names
        return {"type": "object", "additionalProperties": {"type": "number"}}
    out: dict[str, Any] = {"type": {"float": "number", "int": "integer", "str": "string", "bool": "boolean"}[key.kind]}
    if key.choices:
        out["enum"] = list(key.choices)
    return out


def _defaults() -> dict[str, Any]:
    from xytable.sim.scenario import Scenario  # the default run: what a file without a key gets

    return Scenario().values()


def key_schema(key: Key, defaults: dict[str, Any]) -> dict[str, Any]:
    out = {**value_schema(key), "description": key.help}
    own = key.section != "path" or key.dotted == "path.name"  # a path's field defaults per path (its help says)
    if key.show_default and own and defaults.get(key.dotted) not in (None, ""):
        out["default"] = defaults[key.dotted]
    return out


def _ref(dotted: str) -> dict[str, str]:
    return {"$ref": f"#/$defs/{dotted}"}


def _tables(value: Any) -> dict[str, Any]:
    """The file's tables, each key's value ``value(dotted)``."""
    leaves = {t: {k.dotted.partition(".")[2]: k.dotted for k in KEYS.values() if k.section == t} for t in TABLES}
    return {
        table: {
            "type": "object",
            "additionalProperties": False,
            "properties": {leaf: value(dotted) for leaf, dotted in keys.items()},
        }
        for table, keys in leaves.items()
    }


def _axes() -> dict[str, Any]:
    """A sweep's axes: a non-empty list of values of a key, by dotted name or in its table."""

    def axis(dotted: str) -> dict[str, Any]:
        return {"type": "array", "minItems": 1, "items": _ref(dotted)}

    return {**{dotted: axis(dotted) for dotted in KEYS}, **_tables(axis)}


def sweep_schema() -> dict[str, Any]:
    random = {
        "type": "object",
        "additionalProperties": False,
        "description": "seeded random samples: a [lo, hi] pair of numbers is a uniform range, another list a choice",
        "properties": {
            "n": {"type": "integer", "minimum": 1, "description": "samples"},
            "seed": {"type": "integer", "description": "the draws' seed"},
            **_axes(),
        },
    }
    return {
        "type": "object",
        "additionalProperties": False,
        "description": "xytable sweep: the grid's axes, every combination of these lists",
        "properties": {**_axes(), "random": random},
    }


def scenario_schema() -> dict[str, Any]:
    """The JSON Schema of a scenario file (and a sweep spec), from :data:`KEYS`."""
    defaults = _defaults()
    version = {
        "const": SCENARIO_SCHEMA_VERSION,
        "description": f"the file's layout; a file without it is of {SCENARIO_SCHEMA_VERSION}",
    }
    return {
        "$schema": DIALECT,
        "title": "xytable scenario file",
        "description": "One run of xytable (xytable run --config, Scenario.from_toml), or with [sweep] a sweep "
        "spec (xytable sweep): dotted keys in their tables; every key has a default.",
        "type": "object",
        "additionalProperties": False,
        "properties": {"schema_version": version, **_tables(_ref), "sweep": sweep_schema()},
        "$defs": {dotted: key_schema(k, defaults) for dotted, k in KEYS.items()},
    }


def schema_text() -> str:
    """The schema as docs/scenario.schema.json holds it."""
    return json.dumps(scenario_schema(), indent=2, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) > 1:
        print("usage: python -m xytable.sim.scenario_schema [PATH]", file=sys.stderr)
        return 2
    if not args:
        sys.stdout.write(schema_text())
        return 0
    from xytable.core.atomic import write_text

    write_text(args[0], schema_text())
    print(f"wrote {args[0]}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""A scenario file's text: its keys read and checked by name and type, a refusal's line, and how one set of
keys overrides another (an option over a file, a sweep's point over its file)."""

from __future__ import annotations

import difflib
from typing import Any

from xytable.core.files import parse_toml
from xytable.core.validate import InputError
from xytable.sim.scenario_checks import ScenarioError, error_of
from xytable.sim.scenario_key import convert
from xytable.sim.scenario_keys import KEYS, TABLES

# The scenario file's layout, its top-level schema_version; a file without one is of 1, as files before it was
# written are.  Its own number, not the outputs' (xytable.core.provenance): a new output layout leaves files readable.
SCENARIO_SCHEMA_VERSION = 1


def check_recorded(s: Any, values: dict[str, Any], where: tuple[str, str] | None = None) -> None:
    """Refuse a scenario whose recorded network or nominal-law digest (``compensator.*_digest``) is not what
    its files now give."""
    for key, now in (
        ("compensator.weights_digest", s.weights_digest),
        ("compensator.nominal_digest", s.nominal_digest),
    ):
        recorded = values.get(key, "")
        if recorded and recorded != now:
            raise at(
                where,
                key,
                f"recorded {recorded}, but the run's file now gives {now or 'none'}: the file "
                "changed since; remove the line to run it as it is now",
            )


def overlay(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """``top``'s dotted keys over ``base``'s, as an option given over a scenario file or a sweep's point over
    its file: a key for both axes replaces the base's per-axis ones of it, another law drops the base's
    parameters of the old one, another path the base's keys of the old path, and a circle's feed and frequency
    replace each other."""
    out = dict(base)
    for key in top:
        for dropped in _replaced_by(key, top[key], base):
            out.pop(dropped, None)
    return {**out, **top}


def _replaced_by(key: str, value: Any, base: dict[str, Any]) -> list[str]:
    table, _, leaf = key.partition(".")
    if key == "path.name":
        return [k for k in base if k.startswith("path.")] if value != base.get(key, "circle") else []
    if key in ("path.feed_m_s", "path.frequency_hz"):
        return ["path.frequency_hz" if key == "path.feed_m_s" else "path.feed_m_s"]
    if key == "plant.friction":
        same = value == base.get(key, "karnopp")
        return [
            "plant.friction_x",
            "plant.friction_y",
            *([] if same else [k for k in base if k.startswith("plant.friction_params")]),
        ]
    if key in ("plant.friction_x", "plant.friction_y"):
        return [f"plant.friction_params_{key[-1]}"]
    if key == "compensator.name":
        return ["compensator.name_y", "compensator.weights_digest"]
    if key in ("compensator.weights", "compensator.nominal"):
        return [f"{key}_digest"]
    if table == "controller":
        return [f"controller_x.{leaf}", f"controller_y.{leaf}"]
    return []


def values_of_toml(text: str, *, file: str = "<scenario>", extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """A scenario file's dotted keys and values, names and types checked (``extra`` tables are kept apart)."""
    doc = parse_toml(text, what=file)
    if not doc:  # a refused --dump-config > s.toml leaves one; it would run the default scenario unasked
        raise InputError(f"{file}: the scenario file is empty (no keys); write one with xytable run --dump-config")
    check_schema_version(doc.pop("schema_version", SCENARIO_SCHEMA_VERSION), (file, text))
    out: dict[str, Any] = {}
    for table, body in doc.items():
        if table in extra:
            continue
        if not isinstance(body, dict):
            where = f"; write it in its table: [{table.split('.')[0]}]" if table in KEYS else hint(table)
            raise at((file, text), table, "must be a table" + where)
        for key, value in body.items():
            dotted = f"{table}.{key}"
            if dotted not in KEYS:
                flat = _flat(dotted, value)
                raise at((file, text), flat, "unknown key" + hint(flat))
            try:
                out[dotted] = convert(KEYS[dotted], value)
            except InputError as exc:
                raise at((file, text), dotted, str(exc)) from None
    return out


def check_schema_version(value: Any, where: tuple[str, str]) -> None:
    """Refuse a scenario file of a layout this xytable does not read (a bool is not a version, though True == 1)."""
    if type(value) is not int or value != SCENARIO_SCHEMA_VERSION:
        shown = str(value).lower() if isinstance(value, bool) else repr(value)  # as TOML writes it
        raise at(
            where,
            "schema_version",
            f"{shown} is not supported: this xytable reads schema_version "
            f"{SCENARIO_SCHEMA_VERSION} (a file without the key is {SCENARIO_SCHEMA_VERSION})",
        )


def _flat(dotted: str, value: Any) -> str:
    """The first leaf under an unknown table (``controler.kp_per_s``), as the error names it."""
    while isinstance(value, dict) and value and dotted not in KEYS:
        first = next(iter(value))
        dotted, value = f"{dotted}.{first}", value[first]
    return dotted


def hint(dotted: str) -> str:
    close = difflib.get_close_matches(dotted, list(KEYS), n=1, cutoff=0.6)
    return f"; did you mean {close[0]}?" if close else f"; the tables are {', '.join(TABLES)}"


def at(where: tuple[str, str] | None, key: str, message: str, *, like: Exception | None = None) -> ScenarioError:
    """A refusal of ``key`` (of the kind of ``like``), as ``file:line: key`` when it came from a file's text."""
    kind = type(error_of(key, like)) if like is not None else ScenarioError
    if where is None:
        return kind(key, message)
    file, text = where
    line = line_of(text, key)
    err = kind(f"{file}:{line}: {key}" if line else f"{file}: {key}", message)
    err.key = key
    return err


def line_of(text: str, dotted: str) -> int | None:
    """The line (1-based) where ``dotted`` is set in the TOML ``text``: its table's header, then its key
    (a ``[sweep]`` table's ``"path.radius_m" = [...]`` too)."""
    current = ""
    for n, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if stripped.startswith("[") and stripped.endswith("]"):
            current = stripped.strip("[]").strip()
            if current == dotted:
                return n
            continue
        if "=" in stripped and not stripped.startswith("#"):
            name = stripped.partition("=")[0].strip().strip('"')
            full = f"{current}.{name}" if current else name
            if full == dotted or full.endswith(f".{dotted}"):
                return n
    return None

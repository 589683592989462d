"""Scenario files: one TOML file describes a run, as the ``run`` command's options do, table by table.

    [path]        name, and the path's parameters (radius_m, frequency_hz or feed_m_s, ...)
    [plant]       model (mujoco | analytic), friction, friction_x, friction_y, the variation's fields
    [plant.friction_params]  (and friction_params_x, friction_params_y): NAME = VALUE of the friction law
    [controller]  kp_per_s, kv_rad_s, ti_s, sensors, encoder_counts_per_rev, velocity_filter_s, velocity_ff
    [controller_x], [controller_y]  kp_per_s, kv_rad_s, ti_s of one axis
    [compensator] name, weights (a file; "" for the shipped network), model_params
    [run]         duration_s, engine, max_samples
    [outputs]     dir, format (a list of npz, csv, parquet)

Read with the standard library's ``tomllib``.  Every key maps to one option
of ``xytable run`` (:data:`KEYS`), so a file sets the options' defaults and
the command line overrides them.  An unknown key (with a close match), a
wrong type or an out-of-range value is refused with the file, the key and
its line.  :func:`dump` writes the complete file of a run, defaults included.
"""

from __future__ import annotations

import argparse
import dataclasses
import difflib
import hashlib
import math
import re
import tomllib
from pathlib import Path
from typing import Any

from xytable.cli.common import UsageError, path_fields, path_kwargs
from xytable.cli.plant_options import GAINS, VARIATION, gains_from
from xytable.paths import make_path
from xytable.physics.params import ControllerParams
from xytable.physics.variation import Variation
from xytable.sim.run_in import default_duration_s

FORMATS = ("npz", "csv", "parquet")


def _keys() -> dict[str, tuple[str, str]]:
    """dotted key -> (the run command's dest, kind: float, int, str, bool, list, params)."""
    keys: dict[str, tuple[str, str]] = {"path.name": ("path", "str"), "path.feed_m_s": ("feed_m_s", "float")}
    for option, owners in path_fields().items():
        f = owners[0][1]
        keys[f"path.{f.name}"] = (option.replace("-", "_"), "bool" if f.type in ("bool", bool) else "float")
    keys |= {"plant.model": ("plant", "str"), "plant.friction": ("friction", "str"),
             "plant.friction_x": ("friction_x", "str"), "plant.friction_y": ("friction_y", "str"),
             "plant.friction_params": ("friction_param", "params"),
             "plant.friction_params_x": ("friction_param_x", "params"),
             "plant.friction_params_y": ("friction_param_y", "params")}  # fmt: skip
    for option, name, _ in VARIATION:
        keys[f"plant.{name}"] = (option.replace("-", "_"), "str" if name == "drift_shape" else
                                 "int" if name == "seed" else "float")  # fmt: skip
    for short, name, _ in GAINS:
        keys[f"controller.{name}"] = (short, "float")
        for axis in "xy":
            keys[f"controller_{axis}.{name}"] = (f"{short}_{axis}", "float")
    keys |= {"controller.sensors": ("sensors", "str"), "controller.encoder_counts_per_rev": ("encoder_counts", "int"),
             "controller.velocity_filter_s": ("velocity_filter_s", "float"),
             "controller.velocity_ff": ("velocity_ff", "float"),
             "compensator.name": ("compensator", "str"), "compensator.weights": ("weights", "str"),
             "compensator.model_params": ("model_params", "str"),
             "compensator.nominal": ("nominal", "str"),  # an identified.json; "" for Table 1's
             "compensator.nominal_digest": ("", "str"),  # its SHA-256, recorded so a sweep's cache sees a change
             "compensator.weights_digest": ("", "str"),  # recorded with the outputs; read back, it is not an option
             "run.duration_s": ("duration", "float"), "run.engine": ("engine", "str"),
             "run.max_samples": ("max_samples", "int"), "run.repeats": ("repeats", "int"),
             "run.seed": ("seed", "int"),
             "outputs.dir": ("out", "str"), "outputs.format": ("format", "list")}  # fmt: skip
    return keys


KEYS = _keys()
TABLES = sorted({k.split(".")[0] for k in KEYS} | {"plant.friction_params"})


def line_of(text: str, dotted: str) -> int | None:
    """The line (1-based) where ``dotted`` is set in the TOML ``text``: its table's header, then the key."""
    table, _, key = dotted.rpartition(".")
    current = ""
    for n, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        header = re.fullmatch(r"\[\s*([^\]]+?)\s*\]", stripped)
        if header:
            current = header.group(1)
            if current == dotted:
                return n
            continue
        m = re.match(r"([A-Za-z0-9_.\-\"]+)\s*=", stripped)
        if m:
            name = m.group(1).strip('"')
            full = f"{current}.{name}" if current else name
            if full == dotted or (current == table and name == key) or full.endswith(f".{dotted}"):  # in [sweep]
                return n
    return None


class ScenarioError(UsageError):
    """A scenario file that cannot be used: the message names the file, the key and the line."""


def _where(file: Path, text: str, dotted: str) -> str:
    line = line_of(text, dotted)
    return f"{file}:{line}: {dotted}" if line else f"{file}: {dotted}"


def _flatten(doc: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in doc.items():
        dotted = f"{prefix}{k}"
        if isinstance(v, dict) and f"{dotted}" not in KEYS:
            out |= _flatten(v, f"{dotted}.")
        else:
            out[dotted] = v
    return out


def convert(dotted: str, value: Any, kind: str) -> Any:
    """The option's value for a file's value, or a TypeError saying what was expected."""
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise TypeError(f"must be a finite number, got {value!r}")
        return float(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"must be an integer, got {value!r}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise TypeError(f"must be true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise TypeError(f"must be a string, got {value!r}")
        return value
    if kind == "list":
        if not isinstance(value, list) or not all(isinstance(v, str) and v in FORMATS for v in value) or not value:
            raise TypeError(f"must be a list of {', '.join(FORMATS)}, got {value!r}")
        return ",".join(value)
    if not isinstance(value, dict):  # params: NAME = VALUE of the friction law
        raise TypeError(f"must be a table of NAME = number, got {value!r}")
    bad = [k for k, v in value.items() if isinstance(v, bool) or not isinstance(v, int | float)]
    if bad:
        raise TypeError(f"{bad[0]} must be a number, got {value[bad[0]]!r}")
    return [f"{k}={v!r}" for k, v in value.items()]


def read_spec(file: Path | str) -> tuple[dict[str, Any], str]:
    """As :func:`read`, with a ``[sweep]`` table allowed: returned flattened under the key ``sweep``."""
    return read(file, extra=("sweep",))


def read(file: Path | str, extra: tuple[str, ...] = ()) -> tuple[dict[str, Any], str]:
    """The file's dotted keys and values (checked for names and types), and its text (for line numbers)."""
    file = Path(file)
    try:
        text = file.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot read the scenario file {file}: {exc}") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{file}: not valid TOML: {exc}") from None
    out = checked(_flatten(doc), file, text, extra=extra)
    for table in extra:
        if table in doc:
            if not isinstance(doc[table], dict):
                raise ScenarioError(f"{_where(file, text, table)}: must be a table")
            out[table] = _flatten(doc[table])
    return out, text


def checked(flat: dict[str, Any], file: Path, text: str, *, extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """Refuse unknown keys (with the closest known one) and wrong types, naming file, key and line."""
    out = {}
    for dotted, value in flat.items():
        if dotted.split(".")[0] in extra:
            continue
        if dotted not in KEYS:
            close = difflib.get_close_matches(dotted, list(KEYS), n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]}?" if close else f"; the tables are {', '.join(TABLES)}"
            raise ScenarioError(f"{_where(file, text, dotted)}: unknown key{hint}")
        try:
            out[dotted] = convert(dotted, value, KEYS[dotted][1])
        except TypeError as exc:
            raise ScenarioError(f"{_where(file, text, dotted)} {exc}") from None
    return out


def defaults_for(values: dict[str, Any]) -> dict[str, Any]:
    """The run command's option values for the file's keys (``feed_m_s`` is resolved with the path)."""
    out = {KEYS[k][0]: v for k, v in values.items() if KEYS[k][0]}
    if out.get("weights") == "":
        out["weights"] = None  # the shipped network
    if "nominal" in out:
        out["nominal"] = Path(out["nominal"]) if out["nominal"] else None
    return out


def blame(exc: Exception, values: dict[str, Any], file: Path, text: str) -> ScenarioError | None:
    """An out-of-range refusal from the run's own checks, pinned on the file's key whose name it mentions."""
    message = str(exc)
    for dotted in values:
        if re.search(rf"\b{re.escape(dotted.rsplit('.', 1)[1])}\b", message):
            return ScenarioError(f"{_where(file, text, dotted)}: {message}")
    return None


def complete(args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    """The complete scenario of a run's options, defaults filled in: what ``--dump-config`` prints."""
    traj = make_path(args.path, **path_kwargs(args, args.path))  # the circle's --feed becomes its frequency
    doc: dict[str, dict[str, Any]] = {"path": {"name": args.path}}
    doc["path"] |= {f.name: getattr(traj, f.name) for f in dataclasses.fields(traj)}
    base = ControllerParams()
    plant: dict[str, Any] = {"model": args.plant, "friction": args.friction}
    for axis in "xy":
        if getattr(args, f"friction_{axis}"):
            plant[f"friction_{axis}"] = getattr(args, f"friction_{axis}")
    given = {name: getattr(args, option.replace("-", "_")) for option, name, _ in VARIATION}
    if any(v is not None for v in given.values()):  # none given: no variation, and no keys for it
        default_variation = Variation()
        plant |= {name: getattr(default_variation, name) if v is None else v for name, v in given.items()}
    for suffix in ("", "_x", "_y"):
        items = getattr(args, f"friction_param{suffix}")
        if items:
            plant[f"friction_params{suffix}"] = {k: float(v) for k, _, v in (i.partition("=") for i in items)}
    doc["plant"] = plant
    controller = {name: getattr(args, short) if getattr(args, short) is not None else getattr(base, name)
                  for short, name, _ in GAINS}  # fmt: skip
    controller |= {"sensors": args.sensors,
                   "encoder_counts_per_rev": args.encoder_counts or base.encoder_counts_per_rev,
                   "velocity_filter_s": base.velocity_filter_s if args.velocity_filter_s is None
                   else args.velocity_filter_s,
                   "velocity_ff": base.velocity_ff if args.velocity_ff is None else args.velocity_ff}  # fmt: skip
    doc["controller"] = controller
    for axis in "xy":
        own = {name: getattr(args, f"{short}_{axis}") for short, name, _ in GAINS if getattr(args, f"{short}_{axis}")}
        if own:
            doc[f"controller_{axis}"] = own
    doc["compensator"] = {"name": args.compensator, "weights": str(args.weights) if args.weights else "",
                          "model_params": args.model_params, "nominal": str(args.nominal) if args.nominal else "",
                          "nominal_digest": _digest(args.nominal)}  # fmt: skip
    duration = args.duration if args.duration is not None else default_duration_s(traj, gains_from(args))
    doc["run"] = {"duration_s": duration, "engine": args.engine, "max_samples": args.max_samples,
                  "repeats": args.repeats, "seed": args.seed}  # fmt: skip
    doc["outputs"] = {"dir": str(args.out), "format": args.format.split(",")}
    return doc


def dump(doc: dict[str, dict[str, Any]]) -> str:
    """A scenario as TOML (tomli-w: the maintained writer of the format the standard library reads)."""
    import tomli_w

    return tomli_w.dumps(doc)


def _digest(path: Any) -> str:
    """The SHA-256 of a file the run reads, "" for none (an unreadable one is refused where it is read)."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest() if path else ""
    except OSError:
        return ""


def weights_digest(compensator: str, weights: Any) -> str:
    """The digest of the network the run uses ("" for none): the file's, or the shipped one's for nn by name."""
    parts = set(compensator.split("+"))
    if weights is None and not parts & {"nn", "nn-online"}:
        return ""
    from xytable.control.nn_weights import load_weights

    return (weights or load_weights()).digest

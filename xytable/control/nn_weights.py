"""The friction network's weights file: a self-describing JSON document, read strictly.

The network (Section III.2, Fig. 5) maps the last few measured velocities,
newest first, to a force through tanh hidden layers and a linear output:

    h_0 = v / input_scale,  h_l = tanh(W_l h_(l-1) + b_l),  u_c = output_scale * (W_L h_(L-1) + b_L)

``architecture.layers`` gives the sizes, e.g. [5, 5, 1] for the paper's
5-5-1 network; the file holds W1, b1, ..., WL, bL and is checked against it.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from xytable.core.atomic import write_text
from xytable.core.files import WEIGHTS_MAX_BYTES, read_bytes
from xytable.core.validate import InputError

FORMAT = "xytable-friction-nn"
VERSION = 1
MAX_LAYERS = 8
MAX_WIDTH = 256
SCALE_KEYS = ("input_scale_m_s", "output_scale_n")


def default_weights_path() -> Path:
    """The trained network shipped with the package."""
    return Path(__file__).resolve().parent.parent / "data" / "friction_nn.json"


class WeightsError(InputError):
    """A weights file that cannot be used."""


@dataclass(frozen=True, eq=False)
class NNWeights:
    """A validated network: ``layers`` holds (W (out, in), b (out,)) per layer, plus scaling and provenance."""

    layers: tuple[tuple[np.ndarray, np.ndarray], ...]
    input_scale_m_s: float
    output_scale_n: float
    meta: dict[str, Any]

    @property
    def sizes(self) -> list[int]:
        """Layer sizes, inputs first: [5, 5, 1] for the paper's network."""
        return [self.layers[0][0].shape[1], *(w.shape[0] for w, _ in self.layers)]

    @property
    def digest(self) -> str:
        """The first 12 hex digits of the SHA-256 of the arrays and scales: what a figure's caption cites."""
        h = hashlib.sha256()
        for w, b in self.layers:
            h.update(np.ascontiguousarray(w, dtype="<f8").tobytes())
            h.update(np.ascontiguousarray(b, dtype="<f8").tobytes())
        h.update(np.array([self.input_scale_m_s, self.output_scale_n], dtype="<f8").tobytes())
        return h.hexdigest()[:12]

    def forward(self, v_hist: np.ndarray) -> np.ndarray:
        """Network output (N) for velocity windows ``v_hist`` (n, inputs), newest first, m/s; returns (n,)."""
        h = np.asarray(v_hist, dtype=float) / self.input_scale_m_s
        for i, (w, b) in enumerate(self.layers):
            h = h @ w.T + b
            if i < len(self.layers) - 1:
                h = np.tanh(h)
        return self.output_scale_n * h[:, 0]

    def to_dict(self) -> dict[str, Any]:
        arrays = {}
        for i, (w, b) in enumerate(self.layers, start=1):
            arrays[f"W{i}"], arrays[f"b{i}"] = w.tolist(), b.tolist()
        architecture = {**self.meta.get("architecture", {}), "layers": self.sizes}
        return {
            **self.meta,
            "architecture": architecture,
            "format": FORMAT,
            "version": VERSION,
            "input_scale_m_s": self.input_scale_m_s,
            "output_scale_n": self.output_scale_n,
            **arrays,
        }

    def save(self, path: Path | str) -> None:
        """Write atomically: a crash leaves the old file, never half of a new one."""
        write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")


def _sizes(doc: dict[str, Any], where: str) -> list[int]:
    arch = doc.get("architecture")
    sizes = arch.get("layers") if isinstance(arch, dict) else None
    if not isinstance(sizes, list) or not 2 <= len(sizes) <= MAX_LAYERS + 1:
        raise WeightsError(f"{where}: architecture.layers must list 2 to {MAX_LAYERS + 1} layer sizes, got {sizes!r}")
    for n in sizes:
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_WIDTH:
            raise WeightsError(f"{where}: architecture.layers has {n!r}; sizes are integers in 1..{MAX_WIDTH}")
    if sizes[-1] != 1:
        raise WeightsError(f"{where}: architecture.layers must end in 1 output (a force), got {sizes}")
    for key, runs in ACTIVATIONS.items():  # the only ones the engines compute: another would run as these
        given = arch.get(key, runs) if isinstance(arch, dict) else runs
        if given != runs:
            raise WeightsError(f"{where}: architecture.{key} is {given!r}; xytable's network computes {runs!r}")
    return sizes


ACTIVATIONS = {"hidden_activation": "tanh", "output_activation": "linear"}


MAX_ABS_WEIGHT = 1e4  # the shipped network's largest is 4.1; inputs and target are scaled to order one


def _number(value: Any, what: str) -> None:
    """A JSON number: not true or false, not a string, and (an integer) not past what a float holds."""
    if isinstance(value, list):
        for i, item in enumerate(value):
            _number(item, f"{what}[{i}]")
    elif isinstance(value, bool) or not isinstance(value, int | float):
        raise WeightsError(f"{what} is {value!r}, not a number")
    elif isinstance(value, int) and abs(value) > MAX_ABS_WEIGHT:
        raise WeightsError(f"{what} is an integer of {len(str(abs(value)))} digits, beyond any weight")


def _array(doc: dict[str, Any], key: str, shape: tuple[int, ...], where: str) -> np.ndarray:
    if key not in doc:
        raise WeightsError(f"{where}: missing key {key} (architecture.layers asks for it)")
    _number(doc[key], f"{where}: {key}")
    try:
        a = np.asarray(doc[key], dtype=float)
    except (TypeError, ValueError) as exc:
        raise WeightsError(f"{where}: {key} is not an array of numbers ({exc})") from None
    if a.shape != shape:
        raise WeightsError(f"{where}: {key} has shape {a.shape}, expected {shape} from architecture.layers")
    if not np.all(np.isfinite(a)):
        raise WeightsError(f"{where}: {key} contains NaN or infinite values")
    big = np.abs(a) > MAX_ABS_WEIGHT
    if np.any(big):
        at = tuple(int(i) for i in np.unravel_index(int(np.argmax(big)), a.shape))
        raise WeightsError(
            f"{where}: {key}{list(at)} is {a[at]:g}, beyond the {MAX_ABS_WEIGHT:g} a trained network's "
            "weight reaches (inputs and output are scaled to order one): a corrupt file?"
        )
    return a


def weights_from_dict(doc: Any, where: str = "weights") -> NNWeights:
    """Validate a parsed weights document; every problem names the key at fault."""
    if not isinstance(doc, dict):
        raise WeightsError(f"{where}: not a JSON object")
    missing = [k for k in ("format", "version", "architecture", *SCALE_KEYS) if k not in doc]
    if missing:
        raise WeightsError(f"{where}: missing keys {', '.join(missing)}")
    if doc["format"] != FORMAT:
        raise WeightsError(f"{where}: format {doc['format']!r} is not {FORMAT!r}")
    if isinstance(doc["version"], bool) or doc["version"] != VERSION:
        raise WeightsError(f"{where}: unknown version {doc['version']!r} (this xytable reads version {VERSION})")
    scales = {}
    for key in SCALE_KEYS:
        value = doc[key]
        if isinstance(value, int) and not isinstance(value, bool) and not 0 < value <= 1e6:
            raise WeightsError(f"{where}: {key} must be a positive number up to 1e6, got an integer of that size")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise WeightsError(f"{where}: {key} must be a positive number, got {value!r}")
        scales[key] = float(value)
    sizes = _sizes(doc, where)
    layers = tuple(
        (
            _array(doc, f"W{i}", (sizes[i], sizes[i - 1]), where),
            _array(doc, f"b{i}", (sizes[i],), where),
        )
        for i in range(1, len(sizes))
    )
    array_keys = {f"{c}{i}" for i in range(1, len(sizes)) for c in "Wb"}
    extra = sorted(k for k in doc if re.fullmatch(r"[Wb]\d+", k) and k not in array_keys)
    if extra:  # a layer the architecture does not have would be dropped without a word
        raise WeightsError(f"{where}: {extra[0]} is not a layer of architecture.layers {list(sizes)}")
    meta = {k: v for k, v in doc.items() if k not in array_keys and k not in ("format", "version", *SCALE_KEYS)}
    return NNWeights(layers=layers, meta=meta, **scales)


class DuplicateKeyError(ValueError):
    """A JSON object with a key twice."""


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise DuplicateKeyError(repr(key))
        out[key] = value
    return out


def load_weights(path: Path | str | None = None) -> NNWeights:
    """Read and validate a weights file (default: the shipped one); refuses what it cannot use, naming the file."""
    path = Path(path) if path is not None else default_weights_path()
    try:
        raw = read_bytes(path, what="weights file", max_bytes=WEIGHTS_MAX_BYTES)
    except InputError as exc:
        raise WeightsError(str(exc)) from None
    try:
        doc = json.loads(raw.decode("utf-8"), object_pairs_hook=_unique_keys)
    except DuplicateKeyError as exc:
        raise WeightsError(f"{path}: the key {exc} is given twice (JSON would keep the last silently)") from None
    except UnicodeDecodeError as exc:
        raise WeightsError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise WeightsError(f"{path}: not valid JSON ({exc})") from None
    except RecursionError:
        raise WeightsError(f"{path}: JSON nested too deeply") from None
    return weights_from_dict(doc, where=str(path))

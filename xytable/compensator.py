"""The friction compensators u_c of Eq. 10, and the 5-5-1 network's weights file.

The network (Section III.2, Fig. 5) maps the last five measured velocities
v(t), v(t-1), ..., v(t-4) to a force:

    h = tanh(W1 (v / input_scale) + b1),   u_c = output_scale * (W2 h + b2)

Inference here is plain Python on floats; torch is only needed to train.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from xytable.controller import Compensator, ModelCompensator, NoCompensator
from xytable.params import FrictionParams

FORMAT = "xytable-friction-nn"
VERSION = 1
N_INPUTS, N_HIDDEN = 5, 5
COMPENSATORS = ("none", "model", "nn")
REQUIRED_KEYS = ("format", "version", "architecture", "input_scale_m_s", "output_scale_n", "W1", "b1", "W2", "b2")


def default_weights_path() -> Path:
    """The trained network shipped with the package."""
    return Path(__file__).resolve().parent / "data" / "friction_nn.json"


class WeightsError(ValueError):
    """A weights file that cannot be used."""


@dataclass(frozen=True)
class NNWeights:
    """A validated 5-5-1 network: W1 (5, 5), b1 (5,), W2 (1, 5), b2 (1,), plus scaling and provenance."""

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    input_scale_m_s: float
    output_scale_n: float
    meta: dict[str, Any]

    def forward(self, v_hist: np.ndarray) -> np.ndarray:
        """Network output (N) for velocity windows ``v_hist`` (n, 5), newest first, m/s; returns (n,)."""
        h = np.tanh(np.asarray(v_hist, dtype=float) / self.input_scale_m_s @ self.w1.T + self.b1)
        return self.output_scale_n * (h @ self.w2.T + self.b2)[:, 0]

    def to_dict(self) -> dict[str, Any]:
        return {
            **self.meta,
            "format": FORMAT,
            "version": VERSION,
            "input_scale_m_s": self.input_scale_m_s,
            "output_scale_n": self.output_scale_n,
            "W1": self.w1.tolist(),
            "b1": self.b1.tolist(),
            "W2": self.w2.tolist(),
            "b2": self.b2.tolist(),
        }

    def save(self, path: Path) -> None:
        """Write atomically: a crash leaves the old file, never half of a new one."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=1) + "\n")
        tmp.replace(path)


def _array(doc: dict[str, Any], key: str, shape: tuple[int, ...], where: str) -> np.ndarray:
    try:
        a = np.asarray(doc[key], dtype=float)
    except (TypeError, ValueError) as exc:
        raise WeightsError(f"{where}: {key} is not an array of numbers ({exc})") from None
    if a.shape != shape:
        raise WeightsError(f"{where}: {key} has shape {a.shape}, expected {shape} for a 5-5-1 network")
    if not np.all(np.isfinite(a)):
        raise WeightsError(f"{where}: {key} contains NaN or infinite values")
    return a


def weights_from_dict(doc: Any, where: str = "weights") -> NNWeights:
    """Validate a parsed weights document; every problem names the key at fault."""
    if not isinstance(doc, dict):
        raise WeightsError(f"{where}: not a JSON object")
    missing = [k for k in REQUIRED_KEYS if k not in doc]
    if missing:
        raise WeightsError(f"{where}: missing keys {', '.join(missing)}")
    if doc["format"] != FORMAT:
        raise WeightsError(f"{where}: format {doc['format']!r} is not {FORMAT!r}")
    if doc["version"] != VERSION:
        raise WeightsError(f"{where}: unknown version {doc['version']!r} (this xytable reads version {VERSION})")
    scales = {}
    for key in ("input_scale_m_s", "output_scale_n"):
        value = doc[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise WeightsError(f"{where}: {key} must be a positive number, got {value!r}")
        scales[key] = float(value)
    meta = {k: v for k, v in doc.items() if k not in REQUIRED_KEYS or k == "architecture"}
    return NNWeights(
        w1=_array(doc, "W1", (N_HIDDEN, N_INPUTS), where),
        b1=_array(doc, "b1", (N_HIDDEN,), where),
        w2=_array(doc, "W2", (1, N_HIDDEN), where),
        b2=_array(doc, "b2", (1,), where),
        meta=meta,
        **scales,
    )


def load_weights(path: Path | str | None = None) -> NNWeights:
    """Read and validate a weights file (default: the shipped one)."""
    path = Path(path) if path is not None else default_weights_path()
    try:
        text = path.read_text()
    except OSError as exc:
        raise WeightsError(f"cannot read weights file {path}: {exc.strerror}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise WeightsError(f"{path}: not valid JSON ({exc})") from None
    return weights_from_dict(doc, where=str(path))


def mlp_5_5_1(a: float, b: float, c: float, d: float, e: float, w1: Any, b1: Any, w2: Any, b2: float) -> float:
    """Kernel: the 5-5-1 network on one window, newest velocity ``a`` first.

    ``w1`` (5, 5) already includes 1/input_scale and ``w2`` (5,), ``b2`` the
    output scale; rows of tuples in Python, arrays in the compiled engine.
    """
    out = b2
    for j in range(N_HIDDEN):
        r = w1[j]
        out += w2[j] * math.tanh(r[0] * a + r[1] * b + r[2] * c + r[3] * d + r[4] * e + b1[j])
    return out


class NNCompensator:
    """The network in the loop, on Python floats.

    The quantized velocity takes few values, so the same five-sample window
    recurs for long stretches: a window equal to the previous one returns the
    previous output (most samples on a smooth path), and other
    windows are memoized.  Either way the floats are those of evaluating the
    network afresh.
    """

    name = "nn"
    MEMO_SIZE = 1 << 16

    def __init__(self, weights: NNWeights) -> None:
        s = 1.0 / weights.input_scale_m_s
        # Fold the scales into the weights and keep rows as tuples for fast float math.
        self.w1 = tuple(tuple(float(w) * s for w in row) for row in weights.w1)
        self.b1 = tuple(float(b) for b in weights.b1)
        self.w2 = tuple(float(w) * weights.output_scale_n for w in weights.w2[0])
        self.b2 = float(weights.b2[0]) * weights.output_scale_n
        self._memo: dict[tuple[float, ...], float] = {}
        self.reset()

    def reset(self) -> None:
        self._hist = [0.0] * N_INPUTS  # the table starts at rest
        self._last, self._run = 0.0, N_INPUTS  # the newest input, and how many in a row equal it
        self._out = self._evaluate(tuple(self._hist))

    def _evaluate(self, window: tuple[float, ...]) -> float:
        out = self._memo.get(window)
        if out is None:
            if len(self._memo) >= self.MEMO_SIZE:
                self._memo.clear()
            out = self._memo[window] = mlp_5_5_1(*window, self.w1, self.b1, self.w2, self.b2)
        return out

    def __call__(self, v_meas: float) -> float:
        if v_meas == self._last:
            if self._run >= N_INPUTS:  # the window was all v_meas and stays so
                return self._out
            self._run += 1
        else:
            self._last, self._run = v_meas, 1
        hist = self._hist
        hist.pop()
        hist.insert(0, v_meas)
        self._out = out = self._evaluate(tuple(hist))
        return out


def make_compensator(name: str, *, friction: FrictionParams, weights: NNWeights | None = None) -> Compensator:
    """One compensator instance (per axis) by name."""
    if name == "none":
        return NoCompensator()
    if name == "model":
        return ModelCompensator(friction)
    if name == "nn":
        return NNCompensator(weights if weights is not None else load_weights())
    raise ValueError(f"unknown compensator {name!r}: choose one of {', '.join(COMPENSATORS)}")

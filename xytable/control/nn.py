"""The paper's friction network in the loop (Section III.2): an MLP on the last measured velocities.

Any architecture the weights file gives (:mod:`.nn_weights`) runs on both
engines.  The parameter words are the layer count, the widest layer, the
sizes (inputs first), then each layer's W (row-major) and b, with
1/input_scale folded into the first layer and output_scale into the last.
The state words are the output for the current window, the newest input and
how many samples in a row it has repeated, the input window (newest first),
and two scratch rows for the hidden activations.

The quantized velocity takes few values, so on a smooth path the window
often stays all equal to the newest sample; then the window is unchanged
and the stored output is returned without evaluating the network again.
"""

from __future__ import annotations

import math

from xytable.control.nn_weights import NNWeights, load_weights
from xytable.core.law import Block, CompensatorLaw, Words
from xytable.core.signals import V_MEAS

# Parameter words: weight layers, widest layer, then the sizes (inputs first) and the weights.
LAYERS, WIDTH, SIZES = Block("layers", "widest_layer", "sizes")
# State words: the output for the window, the newest input and its repeats, then the window and scratch.
OUT, LAST, RUN, WINDOW = Block("out_n", "last_m_s", "repeats", "window")
MEMO_SIZE = 1 << 16  # windows remembered by the Python engine's memo


def pack_network(w: NNWeights) -> list[float]:
    sizes = w.sizes
    words = [float(len(w.layers)), float(max(sizes[1:])), *map(float, sizes)]
    last = len(w.layers) - 1
    inv_in = 1.0 / w.input_scale_m_s
    for i, (weight, bias) in enumerate(w.layers):
        scale_w = inv_in if i == 0 else 1.0
        if i == last:
            scale_w = w.output_scale_n * (inv_in if i == 0 else 1.0)
        words += [float(x) * scale_w for x in weight.ravel()]
        words += [float(x) * (w.output_scale_n if i == last else 1.0) for x in bias]
    return words


def network_state_size(w: NNWeights) -> int:
    return w.sizes[0] + 3 + 2 * max(w.sizes[1:])


def mlp_forward(ctx: Words, p: int, x: int, scratch: int) -> float:
    """Kernel: the network on the inputs at ``ctx[x:]``, hidden rows in ``ctx[scratch:]``; returns the output.

    Sums run in the order of the original 5-5-1 kernel, so the shipped file
    gives the same floats: a hidden unit adds its products, then its bias; the
    output starts from its bias.
    """
    n_layers, width = int(ctx[p + LAYERS]), int(ctx[p + WIDTH])
    w = p + SIZES + 1 + n_layers
    src, n_src = x, int(ctx[p + SIZES])
    dst = scratch
    for layer in range(n_layers):
        n_out = int(ctx[p + SIZES + 1 + layer])
        bias = w + n_out * n_src
        for j in range(n_out):
            row = w + j * n_src
            if layer == n_layers - 1:
                acc = ctx[bias + j]
                for i in range(n_src):
                    acc += ctx[row + i] * ctx[src + i]
            else:
                acc = ctx[row] * ctx[src]
                for i in range(1, n_src):
                    acc += ctx[row + i] * ctx[src + i]
                acc = math.tanh(acc + ctx[bias + j])
            ctx[dst + j] = acc
        w = bias + n_out
        src, n_src = dst, n_out
        dst = scratch + width if dst == scratch else scratch
    return ctx[src]


def network_compensation(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: shift the measured velocity into the window and evaluate, unless the window is unchanged."""
    vm = ctx[sig + V_MEAS]
    if vm == ctx[s + LAST]:
        if ctx[s + RUN] >= ctx[p + SIZES]:  # the window was all vm and stays so
            return ctx[s + OUT]
        ctx[s + RUN] += 1.0
    else:
        ctx[s + LAST], ctx[s + RUN] = vm, 1.0
    n_in = int(ctx[p + SIZES])
    w = s + WINDOW
    for i in range(n_in - 1, 0, -1):
        ctx[w + i] = ctx[w + i - 1]
    ctx[w] = vm
    out = mlp_forward(ctx, p, w, w + n_in)
    ctx[s + OUT] = out
    return out


def network_initial_state(w: NNWeights) -> list[float]:
    """At rest: a window of zeros, the network's output for it, and zero repeated over the whole window."""
    params = pack_network(w)
    n_in = w.sizes[0]
    words = params + [0.0] * network_state_size(w)
    s = len(params)
    words[s + OUT] = mlp_forward(words, 0, s + WINDOW, s + WINDOW + n_in)
    words[s + RUN] = float(n_in)
    return words[s:]


def memoized_forward() -> dict[str, object]:
    """For the Python engine: :func:`mlp_forward` memoized on the input window (same floats; the
    scratch rows it would have written are read by nothing else)."""
    memo: dict[tuple[float, ...], float] = {}

    def forward(ctx: Words, p: int, x: int, scratch: int) -> float:
        window = tuple(ctx[x : x + int(ctx[p + SIZES])])
        out = memo.get(window)
        if out is None:
            if len(memo) >= MEMO_SIZE:
                memo.clear()
            out = memo[window] = mlp_forward(ctx, p, x, scratch)
        return out

    return {"mlp_forward": forward}


def network_law(weights: NNWeights, name: str = "nn") -> CompensatorLaw:
    """The network compensator with these weights."""
    return CompensatorLaw(
        name=name,
        kernel=network_compensation,
        params=weights,
        doc="the paper's friction network on the last measured velocities (weights from a file)",
        pack=pack_network,
        state_size=network_state_size,
        initial_state=network_initial_state,
        python_bindings=memoized_forward,
        reads=("v_meas",),
        with_weights=_with_weights,
        uses_network=True,
    )


def _with_weights(law: CompensatorLaw, weights: NNWeights) -> CompensatorLaw:
    return network_law(weights, law.name)


def shipped_network() -> CompensatorLaw:
    """The registry's ``nn``: the shipped weights."""
    return network_law(load_weights())

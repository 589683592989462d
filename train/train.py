"""Train the 5-5-1 friction network of Section III.2 offline, by back-propagation on the slip law.

Reads top to bottom: configuration, data, model, training loop, report, save.
Override any field of :class:`Config` from the command line:

    python -m train.train --steps=500 --optimizer=sgd --lr=0.05 --out=nn.json
    python -m train.train --quick          # a few seconds, for tests

The default optimizer is Adam (faster and steadier than plain gradient
descent); ``--optimizer=sgd`` is Eq. 16's w(k+1) = w(k) - eta dE/dw on the
whole batch.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from xytable.compensator import FORMAT, N_HIDDEN, N_INPUTS, VERSION, NNWeights, default_weights_path
from xytable.nn_data import dataset, describe_data, fit_report
from xytable.params import ControllerParams, FrictionParams


@dataclass
class Config:
    seed: int = 0
    n_profiles: int = 256  # random velocity histories
    samples: int = 2000  # per history: 0.5 s at 250 us
    steps: int = 6000
    batch: int = 4096
    optimizer: str = "adam"  # adam | sgd (Eq. 16, full batch)
    lr: float = 0.01  # eta
    lr_final_fraction: float = 0.05  # cosine decay to this fraction of lr
    input_scale_m_s: float = 0.1
    output_scale_n: float = 3.8  # Fs: targets of order one
    threads: int = 2
    out: str = str(default_weights_path())
    quick: bool = False

    def __post_init__(self) -> None:
        if self.quick:
            self.n_profiles, self.samples, self.steps = 32, 1000, 300
        if self.optimizer not in ("adam", "sgd"):
            raise ValueError(f"optimizer must be adam or sgd, got {self.optimizer!r}")
        for name in ("n_profiles", "samples", "steps", "batch", "threads"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("lr", "input_scale_m_s", "output_scale_n"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")


def parse_config(argv: list[str]) -> Config:
    p = argparse.ArgumentParser(
        prog="xytable train", description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    for f in dataclasses.fields(Config):
        if f.type in ("bool", bool):
            p.add_argument(f"--{f.name}", action="store_true")
        else:
            kind = {"int": int, "float": float, "str": str}[str(f.type)]
            p.add_argument(f"--{f.name}", type=kind, default=f.default)
    return Config(**vars(p.parse_args(argv)))


def main(argv: list[str] | None = None) -> NNWeights:
    cfg = parse_config(sys.argv[1:] if argv is None else argv)
    import torch  # only here: importing torch costs about 1.5 s

    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    friction, controller = FrictionParams(), ControllerParams()
    t0 = time.perf_counter()

    # --- data: quantized 5-sample velocity windows -> slip friction at the true velocity
    x_np, y_np, _ = dataset(
        seed=cfg.seed, n_profiles=cfg.n_profiles, samples=cfg.samples, friction=friction, controller=controller
    )
    x = torch.tensor(x_np / cfg.input_scale_m_s, dtype=torch.float64)
    y = torch.tensor(y_np / cfg.output_scale_n, dtype=torch.float64)[:, None]
    print(f"data: {len(x)} windows from {cfg.n_profiles} histories")

    # --- model: 5 inputs, 5 tanh hidden units, 1 linear output (Fig. 5)
    model = torch.nn.Sequential(
        torch.nn.Linear(N_INPUTS, N_HIDDEN), torch.nn.Tanh(), torch.nn.Linear(N_HIDDEN, 1)
    ).double()
    if cfg.optimizer == "adam":
        opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    else:
        opt = torch.optim.SGD(model.parameters(), lr=cfg.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, cfg.steps, eta_min=cfg.lr * cfg.lr_final_fraction)

    def loss_fn(xb: torch.Tensor, yb: torch.Tensor) -> torch.Tensor:
        return 0.5 * torch.mean((yb - model(xb)) ** 2)  # Eq. 15, averaged over the batch

    # --- training: error back-propagation
    gen = torch.Generator().manual_seed(cfg.seed)
    first_loss = loss_fn(x, y).item()
    for step in range(cfg.steps):
        if cfg.optimizer == "sgd":
            xb, yb = x, y
        else:
            idx = torch.randint(len(x), (cfg.batch,), generator=gen)
            xb, yb = x[idx], y[idx]
        loss = loss_fn(xb, yb)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        if step % max(1, cfg.steps // 10) == 0:
            print(f"step {step:5d}  loss {loss.item():.3e}")
    with torch.no_grad():
        final_loss = loss_fn(x, y).item()
    elapsed = time.perf_counter() - t0
    print(f"loss {first_loss:.3e} -> {final_loss:.3e} in {elapsed:.1f} s")

    # --- report and save a self-describing weights file
    lin1, lin2 = model[0], model[2]
    weights = NNWeights(
        w1=lin1.weight.detach().numpy().copy(),
        b1=lin1.bias.detach().numpy().copy(),
        w2=lin2.weight.detach().numpy().copy(),
        b2=lin2.bias.detach().numpy().copy(),
        input_scale_m_s=cfg.input_scale_m_s,
        output_scale_n=cfg.output_scale_n,
        meta={},
    )
    fit = fit_report(weights, friction=friction, controller=controller)
    weights = dataclasses.replace(
        weights,
        meta={
            "architecture": {
                "layers": [N_INPUTS, N_HIDDEN, 1],
                "hidden_activation": "tanh",
                "output_activation": "linear",
                "forward": "u_c = output_scale_n * (W2 tanh(W1 (v / input_scale_m_s) + b1) + b2)",
                "inputs": "measured velocity v(t), v(t-1), ..., v(t-4) in m/s, newest first",
                "output": "friction compensation force u_c in N",
            },
            "friction": dataclasses.asdict(friction),
            "config": {**dataclasses.asdict(cfg), "out": Path(cfg.out).name},  # no machine paths in the file
            "seed": cfg.seed,
            "initial_loss": first_loss,
            "final_loss": final_loss,
            "loss": "0.5 * mean((F_slip/output_scale - y)^2) over the training set",
            "train_seconds": round(elapsed, 2),
            "data": describe_data(seed=cfg.seed, n_profiles=cfg.n_profiles, samples=cfg.samples, controller=controller),
            "fit": fit,
            "torch_version": torch.__version__,
        },
    )
    assert weights.to_dict()["format"] == FORMAT and weights.to_dict()["version"] == VERSION
    out = Path(cfg.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    weights.save(out)
    print(
        f"fit: rms error {fit['rms_slip_error_n']:.4f} N at |v| >= 2 cm/s "
        f"({100 * fit['rms_slip_error_fraction_of_fs']:.2f}% of Fs); "
        f"near zero {fit['rms_slip_error_near_zero_n']:.3f} N"
    )
    print(f"wrote {out}")
    return weights


if __name__ == "__main__":
    main()

"""Train the friction network of Section III.2 offline, by back-propagation on the slip law.

Reads top to bottom: configuration, data, model, training loop, report, save.
Override any field of :class:`Config` from the command line; the plant's friction
and the servo's sensors and velocity estimator are a run's (a scenario file and
the run's options for those keys):

    xytable train --steps=500 --optimizer=sgd --lr=0.05 --out=nn.json
    xytable train --hidden=10            # 5-10-1; --hidden=8,8 for 5-8-8-1
    xytable train --quick                # a few seconds, for tests
    xytable train --friction lugre --friction-scale 0.8   # another law and levels
    xytable train --scenario train/friction_nn.toml       # the shipped network's

The default optimizer is Adam (faster and steadier than plain gradient
descent); ``--optimizer=sgd`` is Eq. 16's w(k+1) = w(k) - eta dE/dw on the
whole batch.  The weights file describes itself: architecture, scaling,
friction, scenario, config, seed, losses, data (and its digest) and fit.
Options spelt with underscores (``--n_profiles``) read with a warning, for one
release.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import itertools
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import xytable
from xytable.cli.common import Formatter, Parser
from xytable.cli.train_scenario import Described, Target, add_options, dashed, described, target
from xytable.control.nn_data import N_INPUTS, dataset, describe_data, fit_report, static_level_n
from xytable.control.nn_weights import FORMAT, VERSION, NNWeights
from xytable.core import progress
from xytable.core.atomic import atomic_path, write_text
from xytable.core.budget import WORKERS_PER_CORE, check_memory, max_workers
from xytable.core.provenance import stamp
from xytable.core.validate import InputError
from xytable.report.output import check_output_file

QUICK = {"n_profiles": 32, "samples": 1000, "steps": 300}  # what --quick sets
MAX_STEPS = 1_000_000  # optimizer steps: the default's 6000 take about a minute; a million, hours
# Peak memory per sample of the data (histories, windows, targets and torch's copies): max RSS grew 71.5 MB
# from 32 to 1024 profiles of 1000 samples (10 steps), 72 B a sample; a little more, for the estimators' states
BYTES_PER_SAMPLE = 80


def _opt(default: Any, help: str) -> Any:
    """A field of :class:`Config` with its option's help beside it: the one place that says what it is."""
    return dataclasses.field(default=default, metadata={"help": help})


@dataclass
class Config:
    seed: int = _opt(0, "seed of the data and of the initial weights: the same seed gives the same file")
    n_profiles: int = _opt(256, "random velocity histories in the training set")
    samples: int = _opt(2000, "samples per history (250 us each: 0.5 s)")
    hidden: str = _opt("5", "hidden layer widths, comma-separated: 5 is the paper's 5-5-1 network, 8,8 is 5-8-8-1")
    steps: int = _opt(6000, "optimizer steps")
    batch: int = _opt(4096, "windows per Adam step (sgd uses the whole set)")
    optimizer: str = _opt("adam", "adam, or sgd: Eq. 16's plain gradient descent on the whole batch")
    lr: float = _opt(0.01, "learning rate eta")
    lr_final_fraction: float = _opt(0.05, "the cosine schedule decays the learning rate to this fraction of lr")
    friction_axis: str = _opt("x", "the axis trained for, x or y: its friction law and its mass (an estimator's)")
    input_scale_m_s: float = _opt(0.1, "velocities are divided by this before the first layer, m/s")
    output_scale_n: float = _opt(3.8, "the output is multiplied by this, N (Fs: targets of order one)")
    threads: int = _opt(2, "torch threads")
    out: str = _opt(
        "friction_nn.json",
        "the weights file to write, never inside the installed package (its loss log and figure go beside it: "
        "NAME.loss.csv, NAME.loss.png)",
    )
    tensorboard: str = _opt("", "also log the loss to TensorBoard in this directory")
    force: bool = _opt(False, "replace an existing --out file")
    quick: bool = _opt(False, f"a few seconds, for tests: sets {', '.join(f'{k}={v}' for k, v in QUICK.items())}")
    quiet: bool = _opt(False, "no progress bar")

    def __post_init__(self) -> None:
        if self.optimizer not in ("adam", "sgd"):
            raise InputError(f"optimizer must be adam or sgd, got {self.optimizer!r}")
        for name in ("n_profiles", "steps", "batch", "threads"):
            if getattr(self, name) < 1:
                raise InputError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.seed < 0:
            raise InputError(f"seed must be >= 0 (numpy's and torch's seeds are), got {self.seed}")
        if self.steps > MAX_STEPS:
            raise InputError(f"steps {self.steps} is more than {MAX_STEPS:,}: the default's 6000 take about a minute")
        if self.threads > max_workers():
            raise InputError(
                f"threads {self.threads} is more than {max_workers()}, {WORKERS_PER_CORE} per core of "
                "this machine's: more threads than that only contend for the cores"
            )
        if self.tensorboard and Path(self.tensorboard).exists() and not Path(self.tensorboard).is_dir():
            raise InputError(f"tensorboard {self.tensorboard} exists and is not a directory: give a log directory")
        if self.tensorboard and importlib.util.find_spec("tensorboard") is None:
            raise InputError("tensorboard needs the tensorboard package: pip install 'xytable[train]'")
        if self.friction_axis not in ("x", "y"):
            raise InputError(f"friction_axis must be x or y, got {self.friction_axis!r}")
        for name in ("lr", "input_scale_m_s", "output_scale_n"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 < value <= 1e6):
                raise InputError(f"{name} must be a positive finite number up to 1e6, got {value!r}")
        if not (math.isfinite(self.lr_final_fraction) and 0 <= self.lr_final_fraction <= 1):
            raise InputError(f"lr_final_fraction must be in 0..1, got {self.lr_final_fraction!r}")
        self.check_size()
        self.layers()  # validates --hidden

    def check_size(self) -> None:
        """The data against the memory, and an Adam batch against the data's windows."""
        if self.samples < N_INPUTS + 1:
            raise InputError(f"samples must be at least {N_INPUTS + 1} (one window and more), got {self.samples}")
        windows = self.n_profiles * (self.samples - N_INPUTS + 1)
        check_memory(
            self.n_profiles * self.samples * BYTES_PER_SAMPLE,
            what=f"the data of n_profiles {self.n_profiles} x samples {self.samples}",
            advice="fewer profiles or shorter ones",
        )
        if self.optimizer == "adam" and self.batch > windows:
            raise InputError(
                f"batch {self.batch} is more than the {windows:,} windows of the data "
                f"(n_profiles {self.n_profiles} x samples {self.samples}): at most that"
            )

    def layers(self) -> list[int]:
        try:
            hidden = [int(h) for h in self.hidden.split(",")]
        except ValueError:
            raise InputError(f"hidden must be widths like 5 or 8,8, got {self.hidden!r}") from None
        if not hidden or any(not 1 <= h <= 256 for h in hidden) or len(hidden) > 7:
            raise InputError(f"hidden must be 1 to 7 widths in 1..256, got {self.hidden!r}")
        return [N_INPUTS, *hidden, 1]


def make_parser() -> Parser:
    """An option per field of :class:`Config` (its help from the field), then the scenario's."""
    p = Parser(prog="xytable train", description=__doc__, formatter_class=Formatter)
    for f in dataclasses.fields(Config):
        flag, text = "--" + f.name.replace("_", "-"), f.metadata["help"]
        if f.type in ("bool", bool):
            p.add_argument(flag, dest=f.name, action="store_true", help=text)
        else:
            shown = str(f.default).replace("%", "%%")  # argparse formats help with %
            text = text if f.default in (None, "") else f"{text} (default: {shown})"
            kind = {"int": int, "float": float, "str": str}[str(f.type)]
            p.add_argument(flag, dest=f.name, type=kind, default=None, help=text)
    add_options(p)
    return p


def parse_config(argv: list[str]) -> tuple[Config, Described]:
    """The config and the scenario of the command line, each checked whole."""
    p = make_parser()
    args = p.parse_args(dashed(argv, p))
    fields = {f.name for f in dataclasses.fields(Config)}
    given = {k: v for k, v in vars(args).items() if k in fields and v is not None}
    if given.get("quick"):
        clash = sorted(set(given) & set(QUICK))
        if clash:
            p.error(f"--quick sets {', '.join(QUICK)}; do not give --{clash[0].replace('_', '-')} with it")
        given.update(QUICK)
    try:
        return Config(**given), described(args)
    except InputError as exc:
        p.error(str(exc))


def setup(argv: list[str]) -> tuple[Config, Target]:
    """Everything checked before torch loads: the options, the output file, the files read, the law."""
    cfg, scenario = parse_config(argv)
    check_out(Path(cfg.out), cfg.force)
    t = target(scenario, cfg.friction_axis)
    if static_level_n(t.law) == 0.0:
        raise InputError(f"friction {t.law.name} has no slip force to learn: the network would fit zero")
    return cfg, t


def training_set(cfg: Config, t: Target) -> tuple[np.ndarray, np.ndarray]:
    """Quantized (or estimated) velocity windows in m/s, and the slip friction at the true velocity in N."""
    x, y, _ = dataset(
        seed=cfg.seed,
        n_profiles=cfg.n_profiles,
        samples=cfg.samples,
        friction=t.law,
        controller=t.controller,
        mass_kg=t.mass_kg,
    )
    return x, y


def data_digest(x: np.ndarray, y: np.ndarray) -> str:
    """SHA-256 of the inputs' then the targets' float64 bytes: the data, bit for bit."""
    h = hashlib.sha256(np.ascontiguousarray(x, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(y, dtype=np.float64).tobytes())
    return h.hexdigest()


def make_data(cfg: Config, torch: Any, t: Target) -> tuple[Any, Any, str]:
    """The training set scaled to order one, as torch tensors, and its digest."""
    x_np, y_np = training_set(cfg, t)
    x = torch.tensor(x_np / cfg.input_scale_m_s, dtype=torch.float64)
    y = torch.tensor(y_np / cfg.output_scale_n, dtype=torch.float64)[:, None]
    print(f"data: {len(x)} windows from {cfg.n_profiles} histories")
    return x, y, data_digest(x_np, y_np)


def make_model(cfg: Config, torch: Any) -> Any:
    """tanh hidden layers and a linear output (Fig. 5 for the default 5-5-1)."""
    sizes = cfg.layers()
    parts: list = []
    for i, (n_in, n_out) in enumerate(itertools.pairwise(sizes)):
        parts.append(torch.nn.Linear(n_in, n_out))
        if i < len(sizes) - 2:
            parts.append(torch.nn.Tanh())
    return torch.nn.Sequential(*parts).double()


def fit(cfg: Config, torch: Any, model: Any, x: Any, y: Any, log: LossLog) -> tuple[float, float]:
    """Error back-propagation on Eq. 15; returns the first and final full-set losses."""
    params = model.parameters()
    opt = torch.optim.Adam(params, lr=cfg.lr) if cfg.optimizer == "adam" else torch.optim.SGD(params, lr=cfg.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, cfg.steps, eta_min=cfg.lr * cfg.lr_final_fraction)

    def loss_fn(xb: Any, yb: Any) -> Any:
        return 0.5 * torch.mean((yb - model(xb)) ** 2)  # Eq. 15, averaged over the batch

    gen = torch.Generator().manual_seed(cfg.seed)
    first = loss_fn(x, y).item()
    with progress.bar(total=cfg.steps, desc="training", unit="step") as bar:
        for step in range(cfg.steps):
            if cfg.optimizer == "sgd":
                xb, yb = x, y
            else:
                idx = torch.randint(len(x), (cfg.batch,), generator=gen)
                xb, yb = x[idx], y[idx]
            loss = loss_fn(xb, yb)
            if not math.isfinite(loss.item()):
                raise InputError(f"the loss is {loss.item()} at step {step}: lower --lr (now {cfg.lr})")
            log.add(step, loss.item(), sched.get_last_lr()[0])
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            bar.update(1)
            if step % max(1, cfg.steps // 10) == 0:
                bar.write(f"step {step:5d}  loss {loss.item():.3e}")
    with torch.no_grad():
        return first, loss_fn(x, y).item()


class LossLog:
    """The loss of every step: kept for the CSV and the figure, and sent to TensorBoard if asked."""

    def __init__(self, tensorboard_dir: str) -> None:
        self.rows: list[tuple[int, float, float]] = []
        self.writer = None
        if tensorboard_dir:
            from torch.utils.tensorboard import SummaryWriter  # needs the tensorboard package (the train extra)

            self.writer = SummaryWriter(tensorboard_dir)

    def add(self, step: int, loss: float, lr: float) -> None:
        self.rows.append((step, loss, lr))
        if self.writer is not None:
            self.writer.add_scalar("loss/batch", loss, step)
            self.writer.add_scalar("lr", lr, step)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()

    def write(self, out: Path) -> list[Path]:
        """NAME.loss.csv and NAME.loss.png beside the weights file ``out``, each written atomically."""
        csv, png = out.with_name(out.stem + ".loss.csv"), out.with_name(out.stem + ".loss.png")
        write_text(csv, "step,loss,lr\n" + "".join(f"{s},{loss!r},{lr!r}\n" for s, loss, lr in self.rows))
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 3.6))
        steps, losses = [r[0] for r in self.rows], [r[1] for r in self.rows]
        ax.semilogy(steps, losses, lw=0.6, color="tab:blue", label="batch loss (Eq. 15)")
        ax.set_xlabel("step")
        ax.set_ylabel("0.5 mean((F/Fs - y)^2)")
        ax.set_title(f"training loss: {out.name}")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        fig.tight_layout()
        with atomic_path(png) as tmp_png:
            fig.savefig(tmp_png, dpi=110)
        plt.close(fig)
        return [csv, png]


def to_weights(cfg: Config, model: Any, meta: dict) -> NNWeights:
    linears = [m for m in model if hasattr(m, "weight")]
    layers = tuple((m.weight.detach().numpy().copy(), m.bias.detach().numpy().copy()) for m in linears)
    return NNWeights(layers=layers, input_scale_m_s=cfg.input_scale_m_s, output_scale_n=cfg.output_scale_n, meta=meta)


def describe(cfg: Config, torch: Any, t: Target, losses: tuple, seconds: float, digest: str) -> dict:
    """Everything the weights file says about itself besides the arrays."""
    return {
        "architecture": {
            "layers": cfg.layers(),
            "hidden_activation": "tanh",
            "output_activation": "linear",
            "forward": "h0 = v / input_scale_m_s; h_l = tanh(W_l h_(l-1) + b_l); u_c = output_scale_n * (W_L h + b_L)",
            "inputs": "measured velocity v(t), v(t-1), ..., v(t-4) in m/s, newest first",
            "output": "friction compensation force u_c in N",
        },
        "friction": {"law": t.law.name, **dataclasses.asdict(t.law.params)},
        "scenario": t.record,  # the keys it read: a scenario file's tables, --scenario's again
        # no machine paths in the file
        "config": {**dataclasses.asdict(cfg), "out": Path(cfg.out).name, "tensorboard": bool(cfg.tensorboard)},
        "seed": cfg.seed,
        "initial_loss": losses[0],
        "final_loss": losses[1],
        "loss": "0.5 * mean((F_slip/output_scale - y)^2) over the training set",
        "train_seconds": round(seconds, 2),
        "data": {
            **describe_data(seed=cfg.seed, n_profiles=cfg.n_profiles, samples=cfg.samples, controller=t.controller),
            "sha256": digest,  # of the inputs' then the targets' float64 bytes (m/s, N)
        },
        "torch_version": torch.__version__,
        **stamp(sample_s=t.controller.sample_s),  # what trained it (the weights' own format is "version")
    }


def check_out(out: Path, force: bool = False) -> None:
    """Refuse to write into the installed package (its shipped network is what reproduce checks), or over
    an existing file unless ``force``; before any training."""
    package = Path(xytable.__file__).resolve().parent
    try:
        inside = package in out.resolve().parents
    except (RuntimeError, OSError):  # a link loop, which check_output_file names
        inside = False
    if inside:
        raise InputError(f"--out {out} is inside the xytable package ({package}); write the weights elsewhere")
    check_output_file(out, replace=force)


def main(argv: list[str] | None = None) -> NNWeights:
    cfg, t = setup(sys.argv[1:] if argv is None else argv)
    progress.set_quiet(cfg.quiet or progress.quiet())
    import torch  # only here: importing torch costs about 1.5 s

    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    t0 = time.perf_counter()
    x, y, digest = make_data(cfg, torch, t)
    model = make_model(cfg, torch)
    log = LossLog(cfg.tensorboard)
    try:
        losses = fit(cfg, torch, model, x, y, log)
    finally:
        log.close()
    elapsed = time.perf_counter() - t0
    print(f"loss {losses[0]:.3e} -> {losses[1]:.3e} in {elapsed:.1f} s")
    weights = to_weights(cfg, model, describe(cfg, torch, t, losses, elapsed, digest))
    fit_now = fit_report(weights, friction=t.law, controller=t.controller, mass_kg=t.mass_kg)
    weights = dataclasses.replace(weights, meta={**weights.meta, "fit": fit_now})
    assert weights.to_dict()["format"] == FORMAT and weights.to_dict()["version"] == VERSION
    out = Path(cfg.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    weights.save(out)
    logs = log.write(out)
    print(
        f"fit: rms error {fit_now['rms_slip_error_n']:.4f} N at |v| >= 2 cm/s "
        f"({100 * fit_now['rms_slip_error_fraction_of_fs']:.2f}% of Fs); "
        f"near zero {fit_now['rms_slip_error_near_zero_n']:.3f} N"
    )
    board = f", TensorBoard in {cfg.tensorboard}" if cfg.tensorboard else ""
    print(f"wrote {out}, {', '.join(str(p) for p in logs)}{board}")
    return weights


if __name__ == "__main__":
    main()

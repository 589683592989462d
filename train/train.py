"""Train the friction network of Section III.2 offline, by back-propagation on the slip law.

Reads top to bottom: configuration, data, model, training loop, report, save.
Override any field of :class:`Config` from the command line:

    xytable train --steps=500 --optimizer=sgd --lr=0.05 --out=nn.json
    xytable train --hidden=10            # 5-10-1; --hidden=8,8 for 5-8-8-1
    xytable train --quick                # a few seconds, for tests
    xytable train --friction=lugre --friction_scale=0.8  # a law and levels of any plant

The default optimizer is Adam (faster and steadier than plain gradient
descent); ``--optimizer=sgd`` is Eq. 16's w(k+1) = w(k) - eta dE/dw on the
whole batch.  The weights file describes itself: architecture, scaling,
friction, config, seed, losses, data and fit.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import itertools
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import xytable
from xytable.analysis.identify import load_identified
from xytable.cli.common import Formatter, Parser
from xytable.control.nn_data import N_INPUTS, dataset, describe_data, fit_report, static_level_n
from xytable.control.nn_weights import FORMAT, VERSION, NNWeights
from xytable.core import progress
from xytable.core.atomic import atomic_path, write_text
from xytable.core.budget import WORKERS_PER_CORE, check_memory, max_workers
from xytable.core.law import FrictionLaw
from xytable.core.provenance import stamp
from xytable.core.validate import InputError
from xytable.physics.friction import FRICTION_LAWS
from xytable.physics.karnopp import KARNOPP
from xytable.physics.params import ControllerParams, FrictionParams, Params
from xytable.report.output import check_output_file

QUICK = {"n_profiles": 32, "samples": 1000, "steps": 300}  # what --quick sets
MAX_STEPS = 1_000_000  # optimizer steps: the default's 6000 take about a minute; a million, hours
# Peak memory per sample of the data (histories, windows, targets and torch's copies): max RSS grew 71.5 MB
# from 32 to 1024 profiles of 1000 samples (10 steps), 72 B a sample; a little more, for the estimators' states
BYTES_PER_SAMPLE = 80


@dataclass
class Config:
    seed: int = 0
    n_profiles: int = 256  # random velocity histories
    samples: int = 2000  # per history: 0.5 s at 250 us
    hidden: str = "5"  # hidden layer widths, comma-separated: the paper's 5-5-1 network
    steps: int = 6000
    batch: int = 4096
    optimizer: str = "adam"  # adam | sgd (Eq. 16, full batch)
    lr: float = 0.01  # eta
    lr_final_fraction: float = 0.05  # cosine decay to this fraction of lr
    friction: str = "karnopp"  # the law whose steady sliding curve is the target: karnopp, lugre, ..., or a
    # identified.json of xytable identify (its friction_axis)
    friction_axis: str = "x"
    friction_scale: float = 1.0  # its force levels times this: train on friction the plant does not have
    velocity_estimator: str = "measured"  # what the loop reads as velocity: measured, observer or kalman
    estimator_disturbance: bool = False  # the estimator's disturbance state (--estimator-disturbance in a run)
    estimator_friction: bool = False  # Table 1's friction in the estimator's model (--estimator-friction in a run)
    estimator_force_noise_n: float = 0.0  # the Kalman filter's process noise, N; 0: its default
    input_scale_m_s: float = 0.1
    output_scale_n: float = 3.8  # Fs: targets of order one
    threads: int = 2
    out: str = "friction_nn.json"  # in the current directory; never inside the installed package
    tensorboard: str = ""  # a TensorBoard log directory; "" for none (the loss CSV and figure are always written)
    force: bool = False
    quick: bool = False
    quiet: bool = False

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
        if self.tensorboard and importlib.util.find_spec("tensorboard") is None:
            raise InputError("tensorboard needs the tensorboard package: pip install 'xytable[train]'")
        if self.friction not in FRICTION_LAWS and not self.friction.endswith(".json"):
            raise InputError(
                f"friction must be one of {', '.join(FRICTION_LAWS.names())}, or an identified.json, "
                f"got {self.friction!r}"
            )
        if self.friction_axis not in ("x", "y"):
            raise InputError(f"friction_axis must be x or y, got {self.friction_axis!r}")
        if self.friction_axis != "x" and not self.friction.endswith(".json"):
            raise InputError(f"friction_axis {self.friction_axis} picks an identified.json axis: give one as friction")
        if self.friction in FRICTION_LAWS and static_level_n(FRICTION_LAWS.get(self.friction)) == 0.0:
            raise InputError(f"friction {self.friction} has no slip force to learn: the network would fit zero")
        for name in ("lr", "input_scale_m_s", "output_scale_n", "friction_scale"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 < value <= 1e6):
                raise InputError(f"{name} must be a positive finite number up to 1e6, got {value!r}")
        if not (math.isfinite(self.lr_final_fraction) and 0 <= self.lr_final_fraction <= 1):
            raise InputError(f"lr_final_fraction must be in 0..1, got {self.lr_final_fraction!r}")
        self.layers()  # validates --hidden
        self.controller()  # validates the estimator

    def controller(self) -> ControllerParams:
        """The servo whose velocity the network reads: the paper's, with this estimator."""
        return ControllerParams(
            velocity_estimator=self.velocity_estimator,
            estimator_disturbance=self.estimator_disturbance,
            estimator_friction=self.estimator_friction,
            estimator_force_noise_n=self.estimator_force_noise_n,
        )

    def mass_kg(self) -> float:
        """The trained axis' mass, which an estimator's model of it uses."""
        return Params().axis_mass_kg["xy".index(self.friction_axis)]

    def layers(self) -> list[int]:
        try:
            hidden = [int(h) for h in self.hidden.split(",")]
        except ValueError:
            raise InputError(f"hidden must be widths like 5 or 8,8, got {self.hidden!r}") from None
        if not hidden or any(not 1 <= h <= 256 for h in hidden) or len(hidden) > 7:
            raise InputError(f"hidden must be 1 to 7 widths in 1..256, got {self.hidden!r}")
        return [N_INPUTS, *hidden, 1]


HELP = {  # every option's help text; Config's comments say the same, for readers of the dataclass
    "seed": "seed of the data and of the initial weights: the same seed gives the same file",
    "n_profiles": "random velocity histories in the training set",
    "samples": "samples per history (250 us each)",
    "hidden": "hidden layer widths, comma-separated: 5 is the paper's 5-5-1 network, 8,8 is 5-8-8-1",
    "steps": "optimizer steps",
    "batch": "windows per Adam step (sgd uses the whole set)",
    "optimizer": "adam, or sgd: Eq. 16's plain gradient descent on the whole batch",
    "lr": "learning rate eta",
    "lr_final_fraction": "the cosine schedule decays the learning rate to this fraction of lr",
    "friction": "the friction law whose steady sliding curve is the target: "
    + ", ".join(FRICTION_LAWS.names())
    + ", or an identified.json of xytable identify",
    "friction_axis": "with an identified.json: the axis whose identified law to train on, x or y",
    "friction_scale": "its force levels times this: train on friction the plant does not have",
    "velocity_estimator": "what the network reads, as the run's loop does: measured (the 1 cm/s converter), or an "
    "observer's or a Kalman filter's estimate (its default bandwidth), whose output the data then are",
    "estimator_disturbance": "the estimator has its disturbance state, as a run's --estimator-disturbance",
    "estimator_friction": "the estimator's model has Table 1's friction, as a run's --estimator-friction",
    "estimator_force_noise_n": "the Kalman filter's process noise in N (0: its default), as a run's "
    "--estimator-force-noise-n",
    "input_scale_m_s": "velocities are divided by this before the first layer, m/s",
    "output_scale_n": "the output is multiplied by this, N (Fs: targets of order one)",
    "threads": "torch threads",
    "out": "the weights file to write (its loss log and figure go beside it: NAME.loss.csv, NAME.loss.png)",
    "tensorboard": "also log the loss to TensorBoard in this directory",
    "force": "replace an existing --out file",
    "quick": f"a few seconds, for tests: sets {', '.join(f'{k}={v}' for k, v in QUICK.items())}",
    "quiet": "no progress bar",
}


def make_parser() -> argparse.ArgumentParser:
    """An option per field of :class:`Config`, with its help from :data:`HELP`."""
    p = Parser(prog="xytable train", description=__doc__, formatter_class=Formatter)
    for f in dataclasses.fields(Config):
        if f.type in ("bool", bool):
            p.add_argument(f"--{f.name}", action="store_true", help=HELP[f.name])
        else:
            shown = str(f.default).replace("%", "%%")  # argparse formats help with %
            text = HELP[f.name] if f.default in (None, "") else f"{HELP[f.name]} (default: {shown})"
            kind = {"int": int, "float": float, "str": str}[str(f.type)]
            p.add_argument(f"--{f.name}", type=kind, default=None, help=text)
    return p


def parse_config(argv: list[str]) -> Config:
    p = make_parser()
    given = {k: v for k, v in vars(p.parse_args(argv)).items() if v is not None}
    if given.get("quick"):
        clash = sorted(set(given) & set(QUICK))
        if clash:
            p.error(f"--quick sets {', '.join(QUICK)}; do not give --{clash[0]} with it")
        given.update(QUICK)
    try:
        return Config(**given)
    except InputError as exc:
        p.error(str(exc))


def make_data(cfg: Config, torch: Any, friction: FrictionLaw, controller: ControllerParams) -> tuple[Any, Any]:
    """Quantized velocity windows -> slip friction at the true velocity, scaled to order one."""
    x_np, y_np, _ = dataset(
        seed=cfg.seed,
        n_profiles=cfg.n_profiles,
        samples=cfg.samples,
        friction=friction,
        controller=controller,
        mass_kg=cfg.mass_kg(),
    )
    x = torch.tensor(x_np / cfg.input_scale_m_s, dtype=torch.float64)
    y = torch.tensor(y_np / cfg.output_scale_n, dtype=torch.float64)[:, None]
    print(f"data: {len(x)} windows from {cfg.n_profiles} histories")
    return x, y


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


def describe(
    cfg: Config, torch: Any, friction: FrictionLaw, controller: ControllerParams, losses: tuple, seconds: float
) -> dict:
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
        "friction": {"law": friction.name, **dataclasses.asdict(friction.params)},
        # no machine paths in the file
        "config": {**dataclasses.asdict(cfg), "out": Path(cfg.out).name, "tensorboard": bool(cfg.tensorboard)},
        "seed": cfg.seed,
        "initial_loss": losses[0],
        "final_loss": losses[1],
        "loss": "0.5 * mean((F_slip/output_scale - y)^2) over the training set",
        "train_seconds": round(seconds, 2),
        "data": describe_data(seed=cfg.seed, n_profiles=cfg.n_profiles, samples=cfg.samples, controller=controller),
        "torch_version": torch.__version__,
        **stamp(sample_s=controller.sample_s),  # what trained it (the weights' own format is "version")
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


def target_law(cfg: Config) -> FrictionLaw:
    """The law by name, or the Karnopp law a friction identification found (its parameters checked)."""
    if not cfg.friction.endswith(".json"):
        return FRICTION_LAWS.get(cfg.friction)
    params = load_identified(cfg.friction, cfg.friction_axis)
    try:
        return KARNOPP.with_params(FrictionParams(**params))  # type: ignore[return-value]
    except InputError as exc:
        raise InputError(f"{cfg.friction}: axis {cfg.friction_axis}'s parameters: {exc}") from None


def main(argv: list[str] | None = None) -> NNWeights:
    cfg = parse_config(sys.argv[1:] if argv is None else argv)
    check_out(Path(cfg.out), cfg.force)
    target_law(cfg)  # a bad identified.json is refused before torch loads
    progress.set_quiet(cfg.quiet or progress.quiet())
    import torch  # only here: importing torch costs about 1.5 s

    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    friction, controller = target_law(cfg).scaled(cfg.friction_scale), cfg.controller()
    t0 = time.perf_counter()
    x, y = make_data(cfg, torch, friction, controller)
    model = make_model(cfg, torch)
    log = LossLog(cfg.tensorboard)
    try:
        losses = fit(cfg, torch, model, x, y, log)
    finally:
        log.close()
    elapsed = time.perf_counter() - t0
    print(f"loss {losses[0]:.3e} -> {losses[1]:.3e} in {elapsed:.1f} s")
    weights = to_weights(cfg, model, describe(cfg, torch, friction, controller, losses, elapsed))
    fit_now = fit_report(weights, friction=friction, controller=controller, mass_kg=cfg.mass_kg())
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

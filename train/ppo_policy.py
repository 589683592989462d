"""PPO (stable-baselines3) learns a friction compensator on the batched environment: many tables on the
compiled twin, one call a step.

Reads top to bottom: configuration, the adapter from Gymnasium's vector API
to stable-baselines3's, training, then the evaluation: the learnt policy on
the MuJoCo table over the default circle, against no compensation and the
lab's ``feedforward``, G (ISO 230-4) from the same metrics ``xytable run``
reports.

The policy sees the normalised observation (float32) and acts every
``action_repeat`` samples with a force of at most ``action_limit_n`` per
axis: the friction is a few N, and a policy that starts by exploring the
amplifier's ±142 N would spend its first million steps unlearning it.

    pip install 'xytable[rl]'                       # after torch==2.13.0, the CPU wheel
    python train/ppo_policy.py                       # 1M steps, about a minute on 2 cores
    python train/ppo_policy.py --total-steps 10000000 --checkpoint-every 1000000
    python train/ppo_policy.py --total-steps 2000000 --norm-obs false --reward contour
    python train/ppo_policy.py --total-steps 4096    # a smoke run

On a terminal it shows stable-baselines3's progress bar, and with ``--verbose
1`` (the default) its table of rollout and training statistics after each
update, on stderr; the result is one JSON line on stdout.  torch uses
``--threads`` threads (default 1): on a shared 2-core machine more threads
made the same run 6 times slower, and the thread count changes the result.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

try:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.logger import HumanOutputFormat, Logger
    from stable_baselines3.common.vec_env import VecEnv, VecNormalize
except ImportError:
    print(
        "train/ppo_policy.py needs stable-baselines3: pip install 'xytable[rl]' (after torch==2.13.0, the CPU wheel)",
        file=sys.stderr,
    )
    sys.exit(2)

from xytable.cli.common import Formatter, whole_number
from xytable.core.validate import InputError
from xytable.envs import XYTableEnv, XYTableVectorEnv
from xytable.paths import Circle
from xytable.physics.params import Params
from xytable.report.output import check_output_file
from xytable.sim.run_in import default_duration_s, run_in
from xytable.sim.scenario import Scenario


def _opt(default: Any, help: str) -> Any:
    """A field of :class:`Config` with its option's help beside it: the one place that says what it is."""
    return dataclasses.field(default=default, metadata={"help": help})


@dataclass
class Config:
    total_steps: int = _opt(1_000_000, "env steps to train, over all tables")
    num_envs: int = _opt(64, "tables stepped together in the batched environment")
    action_repeat: int = _opt(10, "samples an action is held (10: 2.5 ms)")
    action_limit_n: float = _opt(10.0, "the policy's force bound per axis in N (the friction is a few N)")
    revolutions: float = _opt(1.0, "an episode's rewarded revolutions, after the loop's run-in (unrewarded)")
    n_steps: int = _opt(128, "steps per table and rollout")
    reward: str = _opt("ideal", "ideal: distance from the ideal loop's position; contour: the contour error")
    norm_obs: bool = _opt(True, "normalise observations by VecNormalize's running statistics (true or false)")
    seed: int = _opt(0, "the seed of the tables, the policy and PPO")
    threads: int = _opt(1, "torch's threads (torch.set_num_threads)")
    verbose: int = _opt(1, "0: quiet; 1: stable-baselines3's statistics after each update, on stderr; 2: more")
    checkpoint_every: int = _opt(0, "save the model and its VecNormalize every this many steps (0: never)")
    checkpoint_dir: str = _opt("checkpoints/ppo", "where the checkpoints go")
    save: str = _opt("", "a path for the trained model (.zip), or nothing")


class SB3Adapter(VecEnv):
    """The batched environment as stable-baselines3's ``VecEnv``: SAME_STEP autoreset, the last observation in
    ``terminal_observation``, and actions in ±1 scaled to ``action_limit_n``."""

    def __init__(self, envs: XYTableVectorEnv, action_limit_n: float) -> None:
        self.envs = envs
        self.scale = action_limit_n / envs.episode.force_limit_n  # the env's normalised action is over ±142 N
        super().__init__(envs.num_envs, envs.single_observation_space, envs.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        obs, _ = self.envs.reset(seed=list(self._seeds))  # VecEnv.seed()'s, one per table
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.clip(actions, -1.0, 1.0) * self.scale

    def step_wait(self) -> Any:
        obs, rewards, terminated, truncated, info = self.envs.step(self._actions)
        done = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for j in np.flatnonzero(done):
            infos[j] = {"terminal_observation": info["final_obs"][j], "TimeLimit.truncated": bool(truncated[j])}
        return obs, rewards.astype(np.float32), done, infos

    def close(self) -> None:
        self.envs.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.envs, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        raise NotImplementedError("the tables share one set of attributes")

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list[Any]:
        raise NotImplementedError("the tables are stepped together")

    def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))


def train(cfg: Config) -> tuple[PPO, VecNormalize]:
    # The start-up transient and the P loop's lag (the circle traced 11 mm small) are the loop's own, and no
    # compensation removes them: in the rewards they drown the friction's um.  Each episode starts after the
    # transient, and its reward is the distance from the ideal loop's position (reward="ideal").
    warmup = run_in(Circle(), Params()).s
    envs = XYTableVectorEnv(
        cfg.num_envs,
        scenario=Scenario.from_names(
            "circle", plant="analytic", duration_s=warmup + cfg.revolutions * Circle().period_s, metrics=False
        ),
        warmup_s=warmup,
        action_repeat=cfg.action_repeat,
        dtype="float32",
        normalize=True,
        reward=cfg.reward,
        autoreset_mode="SameStep",
    )
    torch.set_num_threads(cfg.threads)
    venv = VecNormalize(SB3Adapter(envs, cfg.action_limit_n), norm_obs=cfg.norm_obs, norm_reward=True)
    venv.seed(cfg.seed)
    batch = min(2048, cfg.n_steps * cfg.num_envs)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=cfg.n_steps,
        batch_size=batch,
        n_epochs=5,
        learning_rate=3e-4,
        gamma=0.98,
        seed=cfg.seed,
        device="cpu",
        verbose=0,  # its "Using cpu device" would go to stdout
        policy_kwargs={"log_std_init": -1.0},
    )  # explore a few N, not the whole action range
    model.verbose = cfg.verbose
    # stable-baselines3's own statistics table, on stderr: stdout is for the result's JSON line
    model.set_logger(Logger(None, [HumanOutputFormat(sys.stderr)] if cfg.verbose else []))
    callbacks = []
    if cfg.checkpoint_every:  # the callback counts calls, one per step of all tables
        every = max(1, cfg.checkpoint_every // cfg.num_envs)
        callbacks.append(CheckpointCallback(every, cfg.checkpoint_dir, name_prefix="ppo", save_vecnormalize=True))
    model.learn(total_timesteps=cfg.total_steps, callback=callbacks, progress_bar=cfg.verbose > 0 and _tty())
    return model, venv


def _tty() -> bool:
    return sys.stdout.isatty()  # stable-baselines3's bar (rich) draws on stdout


def evaluate(policy: Any, cfg: Config, compensator: str = "none", venv: VecNormalize | None = None) -> float:
    """G (m) of the default circle on the MuJoCo table, the policy acting (or a zero action if None) from the
    end of the run-in, as in training, on the observations normalised as in training (``venv``'s running
    statistics, frozen)."""
    duration = default_duration_s(Circle(), Params())
    warmup = run_in(Circle(), Params()).s
    env = XYTableEnv(
        Scenario.from_names("circle", duration_s=duration, compensator=compensator, metrics=False),
        action_repeat=cfg.action_repeat,
        dtype="float32",
        normalize=True,
    )
    obs, _ = env.reset(seed=cfg.seed)
    scale = cfg.action_limit_n / env.episode.force_limit_n
    done, k = False, 0
    while not done:
        seen = obs if venv is None or not venv.norm_obs else venv.normalize_obs(obs)
        acting = policy is not None and k * cfg.action_repeat * env.episode.sample_s >= warmup
        action = np.clip(policy.predict(seen, deterministic=True)[0], -1, 1) * scale if acting else np.zeros(2)
        k += 1
        obs, _, terminated, truncated, info = env.step(action)
        if terminated:
            raise RuntimeError(f"the evaluation diverged: {info.get('error')}")
        done = truncated
    g = float(env.sim.result().metrics["circular_deviation_m"])  # type: ignore[union-attr]
    env.close()
    return g


def _flag(text: str) -> bool:
    if text.lower() not in ("true", "false"):
        raise argparse.ArgumentTypeError(f"true or false, got {text!r}")
    return text.lower() == "true"


KINDS = {"reward": lambda t: t if t in ("ideal", "contour") else _bad(f"ideal or contour, got {t!r}")}
LEAST = {"checkpoint_every": 0, "seed": 0, "verbose": 0}  # the other whole numbers are at least 1


def _bad(message: str) -> Any:
    raise argparse.ArgumentTypeError(message)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=Formatter)
    for f in dataclasses.fields(Config):
        kind = KINDS.get(f.name) or (_flag if isinstance(f.default, bool) else type(f.default))
        flag = "--" + f.name.replace("_", "-")
        if kind is int:
            kind = whole_number(flag, least=LEAST.get(f.name, 1))
        p.add_argument(flag, dest=f.name, type=kind, default=f.default, help=f.metadata["help"])
    return p


def dashed(argv: list[str]) -> list[str]:
    """The options as the other commands spell them: ``--total_steps`` still reads, with a warning."""
    out = []
    for arg in argv:
        name, sep, value = arg.partition("=")
        if name.startswith("--") and "_" in name and name[2:] in {f.name for f in dataclasses.fields(Config)}:
            new = name.replace("_", "-")
            print(f"train/ppo_policy.py: {name} is spelt {new} now; the old spelling will go", file=sys.stderr)
            arg = new + sep + value
        out.append(arg)
    return out


def main(argv: list[str] | None = None) -> dict[str, float]:
    p = parser()
    cfg = Config(**vars(p.parse_args(dashed(sys.argv[1:] if argv is None else argv))))
    if cfg.verbose > 2:
        p.error(f"--verbose {cfg.verbose}: 0, 1 or 2")
    first = Path(cfg.checkpoint_dir) / f"ppo_{cfg.checkpoint_every}_steps.zip"  # writable, before any training
    for option, target in (("--checkpoint-dir", first if cfg.checkpoint_every else None), ("--save", cfg.save)):
        try:
            if target:
                check_output_file(target, option=option, replace=True)  # as stable-baselines3 does, replaced
        except InputError as exc:
            p.error(str(exc))
    model, venv = train(cfg)
    if cfg.save:
        model.save(cfg.save)
    out = {
        "total_steps": cfg.total_steps,
        "seed": cfg.seed,
        "threads": cfg.threads,
        "g_none_m": evaluate(None, cfg),
        "g_feedforward_m": evaluate(None, cfg, "feedforward"),
        "g_ppo_m": evaluate(model, cfg, venv=venv),
    }
    venv.close()
    shown = {k.removesuffix("_m") + "_um" if k.endswith("_m") else k: v for k, v in out.items()}
    print(json.dumps({k: round(v * 1e6, 2) if k.endswith("_um") else v for k, v in shown.items()}))  # G in um
    return out


if __name__ == "__main__":
    main()

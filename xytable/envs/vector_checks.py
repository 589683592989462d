"""The batched environment's own arguments, checked by name, and Gymnasium's layout of a vector info (its
masks, and the ``final_obs`` and ``final_info`` of a ``SAME_STEP`` autoreset)."""

from __future__ import annotations

import contextlib
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from xytable.core.budget import cores
from xytable.core.validate import InputError
from xytable.engine.compliant_plants import CompliantTwin
from xytable.engine.engines import pick
from xytable.engine.plants import AnalyticPlant
from xytable.sim.scenario import Scenario

MAX_ENVS = 4096
TWINS = ("analytic", "compliant-analytic")  # the plants the batched environment runs: the twins
MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)


def check_no_render(render_mode: Any) -> None:
    if render_mode is not None:
        raise InputError(
            f"render_mode {render_mode!r}: the batched environment does not render; render one "
            "table with XYTableEnv(render_mode='rgb_array')"
        )


def check_count(num_envs: Any) -> int:
    if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or not 1 <= num_envs <= MAX_ENVS:
        raise InputError(f"num_envs must be a whole number in 1..{MAX_ENVS}, got {num_envs!r}")
    return int(num_envs)


def seeds(seed: Any, n: int) -> list[int | None]:
    """Gymnasium's vector seeding: None (fresh entropy each), an int (seed + i for table i), or one per table."""
    whole = lambda v: isinstance(v, int | np.integer) and not isinstance(v, bool) and v >= 0  # noqa: E731
    if seed is None:
        return [None] * n
    if whole(seed):
        return [int(seed) + i for i in range(n)]
    if not isinstance(seed, list | tuple) or not all(v is None or whole(v) for v in seed):
        raise InputError(f"seed must be None, a whole number >= 0, or a list of one per table, got {seed!r}")
    if len(seed) != n:
        raise InputError(f"seed: {len(seed)} seeds for {n} tables")
    return [None if v is None else int(v) for v in seed]


def check_workers(workers: Any, n: int) -> int:
    """Threads a long call is split over: 1 by default, since on the 2-core machine this was measured on a
    second thread made every call slower (a pure compiled loop gained x1.17 from it, this step nothing)."""
    if workers is None:
        return 1
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or not 1 <= workers <= cores():
        raise InputError(f"workers must be a whole number in 1..{cores()} (the cores), got {workers!r}")
    return min(int(workers), n)


def check_mode(mode: Any) -> AutoresetMode:
    with contextlib.suppress(ValueError):
        mode = AutoresetMode(mode)
    if mode not in MODES:
        names = ", ".join(m.value for m in MODES)
        raise InputError(f"autoreset_mode must be one of {names}, got {mode!r}")
    return mode


def masked(out: dict[str, Any], values: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, Any]:
    """``values`` (per table) into the vector info ``out`` where ``mask`` holds, as Gymnasium lays it out: each
    key's array (zero, or None, elsewhere) beside its mask ``_key``."""
    if not mask.any():
        return out
    for key, v in values.items():
        if key not in out and mask.all():  # the common case: every table has it, as it is
            out[key], out[f"_{key}"] = v, mask.copy()
            continue
        if key not in out:
            out[key] = np.full(len(mask), None, dtype=object) if v.dtype == object else np.zeros_like(v)
            out[f"_{key}"] = np.zeros(len(mask), dtype=bool)
        out[key][mask] = v[mask]
        out[f"_{key}"] |= mask
    return out


def check_max_steps(max_episode_steps: Any) -> int | None:
    if max_episode_steps is not None and (
        isinstance(max_episode_steps, bool)
        or not isinstance(max_episode_steps, int | np.integer)
        or max_episode_steps < 1
    ):
        raise InputError(f"max_episode_steps must be a positive whole number, got {max_episode_steps!r}")
    return None if max_episode_steps is None else int(max_episode_steps)


def check_twin(scenario: Scenario) -> None:
    """Refuse a scenario on another plant than a twin, the only ones the batched environment runs."""
    if not (scenario.plant in TWINS or isinstance(scenario.plant, AnalyticPlant | CompliantTwin)):
        name = getattr(scenario.plant, "name", scenario.plant)
        twin = "compliant-analytic" if name == "compliant" else "analytic"
        raise InputError(
            f"plant.model {name!r}: the batched environment runs the twins ({', '.join(TWINS)}): "
            f"Scenario.from_names(..., plant={twin!r}), or s.replace(**{{'plant.model': {twin!r}}})"
        )


def check_compiled(engine_name: str) -> None:
    engine = pick(engine_name)
    if not engine.releases_gil:
        raise InputError(
            f"the batched environment runs the compiled twin, and engine {engine_name!r} gives "
            f"the {engine.name} engine here, which holds the GIL (if you asked for 'auto', the "
            "compiled one is unavailable: pip install numba)"
        )


def finals(obs: np.ndarray, info: dict[str, Any], ended: np.ndarray) -> dict[str, Any]:
    """SAME_STEP: the ended tables' last observation and info, as ``final_obs`` and ``final_info``."""
    final_obs = np.full(len(ended), None, dtype=object)
    for j in np.flatnonzero(ended):
        final_obs[j] = obs[j].copy()
    final_info: dict[str, Any] = {}
    for key in [k for k in info if not k.startswith("_")]:
        masked(final_info, {key: info[key]}, ended & info[f"_{key}"])
    return {"final_obs": final_obs, "_final_obs": ended.copy(), "final_info": final_info, "_final_info": ended.copy()}


def restarted(
    out: dict[str, Any], info: dict[str, Any], fresh: dict[str, np.ndarray], drawn: dict[str, np.ndarray], ended: Any
) -> dict[str, Any]:
    """SAME_STEP: the step's info ``out`` (its :func:`finals`) with the ended tables' fresh observation info,
    the other tables' as they were (their errors and draws where they had them), and the ended ones' draws."""
    for key, value in fresh.items():
        mixed = np.where(ended.reshape(-1, *[1] * (value.ndim - 1)), value, info[key])
        masked(out, {key: mixed}, np.ones(len(ended), dtype=bool))
    for key in ("error", *drawn):
        if key in info:
            masked(out, {key: info[key]}, info[f"_{key}"] & ~ended)
    return masked(out, drawn, ended)

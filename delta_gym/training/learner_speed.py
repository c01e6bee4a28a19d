"""Benchmark of the learners: SB3's torch SAC against sbx's JAX SAC on one of this project's recipes.

Both learn the same env with the same hyperparameters (the recipe's: network, batch, learning rate,
train frequency, one gradient step per train call) for ``steps`` env steps past the warm-up, and the
repeats are interleaved (one of each in turn) so that a busy machine slows them alike; the figure is
each learner's median wall time per 1,000 env steps (gradient steps included) and their ratio. sbx is
optional (``pip install sbx-rl``); without it only SB3 is timed.
"""

from __future__ import annotations

import importlib.util
import statistics
import time
from typing import Any

#: What the two learners share (SB3 and sbx take the same names).
SHARED_KEYS = ("learning_rate", "buffer_size", "batch_size", "learning_starts", "gamma", "tau", "train_freq")


def sbx_available() -> bool:
    return importlib.util.find_spec("sbx") is not None


def _make_env(env_id: str, env_kwargs: dict[str, Any], n_envs: int, seed: int):
    from stable_baselines3.common.env_util import make_vec_env

    from delta_gym.training.train import make_env_fn

    return make_vec_env(make_env_fn(env_id, env_kwargs), n_envs=n_envs, seed=seed)


def _learner(kind: str, env, hp: dict[str, Any], seed: int):
    net = list(hp.get("policy_kwargs", {}).get("net_arch", [256, 256]))
    common = {k: hp[k] for k in SHARED_KEYS if k in hp}
    if kind == "sb3":
        import torch as th
        from stable_baselines3 import SAC

        th.set_num_threads(1)
        return SAC("MlpPolicy", env, policy_kwargs={"net_arch": net}, seed=seed, device="cpu", **common)
    from sbx import SAC

    return SAC("MlpPolicy", env, policy_kwargs={"net_arch": net}, seed=seed, **common)


def run_learner_speed(
    env_id: str = "DeltaHaptic-v0",
    env_kwargs: dict[str, Any] | None = None,
    hyperparams: dict[str, Any] | None = None,
    steps: int = 2000,
    repeats: int = 3,
    seed: int = 0,
    progress=None,
) -> dict[str, Any]:
    """Median seconds per 1,000 env steps of each learner (``steps`` past the warm-up, ``repeats`` interleaved)."""
    from delta_gym.progress import report
    from delta_gym.training.train import folderless_logger, load_hyperparams

    hp = dict(hyperparams or load_hyperparams("sac", env_id))
    kinds = ["sb3"] + (["sbx"] if sbx_available() else [])
    n_envs = int(hp.get("n_envs", 1))
    kwargs = dict(env_kwargs if env_kwargs is not None else hp.get("env_kwargs") or {})
    times: dict[str, list[float]] = {k: [] for k in kinds}
    warm = int(hp.get("learning_starts", 100))
    done = 0
    for r in range(repeats):
        for kind in kinds:
            env = _make_env(env_id, kwargs, n_envs, seed + r)
            model = _learner(kind, env, hp, seed + r)
            model.set_logger(folderless_logger())
            model.learn(warm + n_envs)  # warm-up and the first compilation (sbx's jit), not timed
            t0 = time.perf_counter()
            model.learn(steps, reset_num_timesteps=False)
            times[kind].append(1000.0 * (time.perf_counter() - t0) / steps)
            env.close()
            done += 1
            report(progress, "learners", done, repeats * len(kinds))
    out: dict[str, Any] = {
        "env_id": env_id,
        "steps": steps,
        "repeats": repeats,
        "n_envs": n_envs,
        "net_arch": list(hp.get("policy_kwargs", {}).get("net_arch", [])),
        "s_per_1000_steps": {k: statistics.median(v) for k, v in times.items()},
        "all_s_per_1000_steps": times,
    }
    if "sbx" in times:
        out["sbx_over_sb3"] = out["s_per_1000_steps"]["sbx"] / out["s_per_1000_steps"]["sb3"]
    return out

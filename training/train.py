"""Train a residual policy on a delta_gym environment with stable-baselines3 (SAC or TD3).

    python training/train.py --env DeltaHaptic-v0 --algo sac --timesteps 200000 --seed 0

Hyperparameters come from training/hyperparams/<algo>.yml (per env id); command-line flags override
them. Writes to --out (default runs/<env>_<algo>_seed<seed>/): TensorBoard logs, checkpoints, the
best policy by periodic evaluation on held-out seeds (best_model.zip), the final policy
(policy.zip), the observation normalisation (vecnormalize.pkl) and policy.json (metadata).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from delta_gym.control.policy_file import save_policy

HERE = Path(__file__).resolve().parent
#: Seeds of the evaluation episodes during training; the benchmark's held-out seeds are others.
EVAL_SEED_BASE = 10_000


def load_hyperparams(algo: str, env_id: str) -> dict[str, Any]:
    """The YAML entry for ``env_id`` in training/hyperparams/<algo>.yml."""
    table = yaml.safe_load((HERE / "hyperparams" / f"{algo}.yml").read_text())
    if env_id not in table:
        raise SystemExit(f"no hyperparameters for {env_id} in {algo}.yml (have: {', '.join(table)})")
    return dict(table[env_id])


def zero_last_layer(model, log_std_init: float = -2.0) -> None:
    """Residual policy learning (Silver et al. 2018): make the actor's mean output exactly zero, so
    training starts at the base compensator. For SAC also start the exploration small: its log-std
    head is a linear layer whose random initial output gives std ~ 1, i.e. residual torques that
    saturate at +-residual_limit_nm at random (measured: early episodes 5-10x worse than the
    baseline, with failures); zero weights and a bias of ``log_std_init`` give std = e^-2 = 0.14."""
    import torch

    actor = model.policy.actor
    mu = actor.mu
    layer = [m for m in mu if isinstance(m, torch.nn.Linear)][-1] if isinstance(mu, torch.nn.Sequential) else mu
    with torch.no_grad():
        layer.weight.zero_()
        layer.bias.zero_()
        log_std = getattr(actor, "log_std", None)
        if isinstance(log_std, torch.nn.Linear):
            log_std.weight.zero_()
            log_std.bias.fill_(log_std_init)
    if hasattr(model.policy, "actor_target"):
        model.policy.actor_target.load_state_dict(actor.state_dict())


def make_env_fn(env_id: str, env_kwargs: dict):
    def _make():
        import gymnasium as gym

        import delta_gym  # noqa: F401  (registers the ids)

        return gym.make(f"delta_gym:{env_id}", **env_kwargs)

    return _make


def train(
    env_id: str = "DeltaHaptic-v0",
    algo: str = "sac",
    timesteps: int | None = None,
    seed: int = 0,
    out: str | Path | None = None,
    n_envs: int | None = None,
    eval_freq: int = 10_000,
    eval_episodes: int = 4,
    checkpoint_freq: int = 50_000,
    progress: bool = True,
    overrides: dict[str, Any] | None = None,
) -> Path:
    """Train and save; returns the output directory."""
    import torch
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.noise import NormalActionNoise
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    # One thread: on a 2-core machine two torch threads next to the env processes made each gradient
    # step 10x slower (62 ms against 5 ms, measured).
    torch.set_num_threads(1)
    hp = load_hyperparams(algo, env_id)
    hp.update(overrides or {})
    timesteps = int(timesteps or hp.pop("n_timesteps"))
    hp.pop("n_timesteps", None)
    n_envs = int(n_envs or hp.pop("n_envs", 1))
    hp.pop("n_envs", None)
    vec_cls = SubprocVecEnv if hp.pop("vec_env", "dummy") == "subproc" and n_envs > 1 else DummyVecEnv
    normalize = bool(hp.pop("normalize_obs", True))
    env_kwargs = hp.pop("env_kwargs", {}) or {}
    noise_std = hp.pop("action_noise_std", None)
    policy = hp.pop("policy", "MlpPolicy")
    out = Path(out or Path("runs") / f"{env_id}_{algo}_seed{seed}")
    out.mkdir(parents=True, exist_ok=True)

    venv = make_vec_env(make_env_fn(env_id, env_kwargs), n_envs=n_envs, seed=seed, vec_env_cls=vec_cls)
    eval_env = make_vec_env(make_env_fn(env_id, env_kwargs), n_envs=1, seed=EVAL_SEED_BASE + seed)
    if normalize:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=False, clip_obs=10.0)
        eval_env = VecNormalize(eval_env, norm_obs=True, norm_reward=False, clip_obs=10.0, training=False)
    cls = {"sac": SAC, "td3": TD3}[algo]
    if algo == "td3" and noise_std:
        hp["action_noise"] = NormalActionNoise(np.zeros(3), noise_std * np.ones(3))
    tb = None
    try:
        import tensorboard  # noqa: F401

        tb = str(out / "tb")
    except ImportError:
        pass
    model = cls(policy, venv, seed=seed, verbose=0, tensorboard_log=tb, device="cpu", **hp)
    zero_last_layer(model, float((hp.get("policy_kwargs") or {}).get("log_std_init", -2.0)))

    class HeldOutEval(EvalCallback):
        """Every evaluation replays the same held-out episodes (seeds EVAL_SEED_BASE + seed ...), so
        that successive evaluations, and the best-model choice, compare like with like."""

        def _on_step(self) -> bool:
            evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
            if evaluating:
                eval_env.seed(EVAL_SEED_BASE + seed)
            ok = super()._on_step()
            if evaluating:  # the learning curve against wall time (eval time excluded from nothing)
                with (out / "curve.csv").open("a") as f:
                    f.write(f"{self.num_timesteps},{time.perf_counter() - t0:.1f},{self.last_mean_reward:.3f}\n")
            return ok

    callbacks = [
        HeldOutEval(
            eval_env,
            n_eval_episodes=eval_episodes,
            eval_freq=max(1, eval_freq // n_envs),
            best_model_save_path=str(out),
            log_path=str(out / "eval"),
            deterministic=True,
        ),
        CheckpointCallback(
            max(1, checkpoint_freq // n_envs), str(out / "checkpoints"), name_prefix=algo, save_vecnormalize=normalize
        ),
    ]
    (out / "curve.csv").write_text("timesteps,wall_s,eval_mean_return\n")
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps, callback=callbacks, progress_bar=progress, tb_log_name=algo)
    wall = time.perf_counter() - t0
    meta = {
        "env_id": env_id,
        "algo": algo,
        "timesteps": timesteps,
        "seed": seed,
        "n_envs": n_envs,
        "wall_time_s": round(wall, 1),
        "compensator": env_kwargs.get("compensator", "analytic"),
        "env_kwargs": env_kwargs,
        "normalize_obs": normalize,
        "command": " ".join(sys.argv),
        "hyperparams": {k: v for k, v in hp.items() if k != "action_noise"},
    }
    save_policy(model, out / "policy.zip", meta, venv if normalize else None)
    venv.close()
    eval_env.close()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="DeltaHaptic-v0", help="registered id without the delta_gym: prefix")
    parser.add_argument("--algo", default="sac", choices=["sac", "td3"])
    parser.add_argument("--timesteps", type=int, default=None, help="override n_timesteps of the YAML")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-envs", type=int, default=None)
    parser.add_argument("--out", default=None)
    parser.add_argument("--eval-freq", type=int, default=10_000)
    parser.add_argument("--eval-episodes", type=int, default=4)
    parser.add_argument("--checkpoint-freq", type=int, default=50_000)
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument(
        "--set", nargs="*", default=[], metavar="KEY=VALUE", help="hyperparameter overrides (YAML values)"
    )
    args = parser.parse_args(argv)
    overrides = {k: yaml.safe_load(v) for k, v in (item.split("=", 1) for item in args.set)}
    out = train(
        args.env,
        args.algo,
        args.timesteps,
        args.seed,
        args.out,
        args.n_envs,
        args.eval_freq,
        args.eval_episodes,
        args.checkpoint_freq,
        not args.no_progress,
        overrides,
    )
    print(f"saved to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

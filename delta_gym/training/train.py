"""``delta-gym train``: stable-baselines3 (SAC or TD3) on a delta_gym env, from a hyperparameter file
in the rl-baselines3-zoo format (default: the shipped ``<algo>.yml``).

It interprets the zoo's keys as the zoo does (``normalize``, ``n_envs``, ``policy_kwargs``,
``env_kwargs``, ``env_wrapper``, ``frame_stack``, ``callback``, ``noise_type``/``noise_std``, ``lin_``
schedules) and adds what a residual benchmark needs: evaluation on fixed held-out seeds (so the
best-model choice compares like with like), the observation statistics of the best model saved
with it, and the policy file format of ``delta_gym.control.policy_file``. A run folder holds:

- ``policy.zip``, ``policy.json`` (metadata), ``vecnormalize.pkl``: the final policy;
- ``best_model.zip`` with ``best_model_vecnormalize.pkl``: the best evaluation's policy and *its*
  statistics;
- ``tb/``: TensorBoard logs (SB3's scalars and ``haptic/*``); ``eval/``, ``checkpoints/``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from delta_gym.control.policy_file import save_policy
from delta_gym.errors import DeltaInputError, check_int
from delta_gym.training.callbacks import TrainingFailures, zero_last_layer
from delta_gym.training.hyperparams_file import (
    EVAL_SEED_BASE,
    check_hyperparams,
    import_object,
    literal_kwargs,
    load_hyperparams,
    named_objects,
)

if TYPE_CHECKING:
    from stable_baselines3.common.logger import Logger

__all__ = [
    "EVAL_SEED_BASE",
    "Setup",
    "build",
    "check_env",
    "check_run_folder",
    "load_hyperparams",
    "make_env_fn",
    "train",
    "zero_last_layer",
]


def make_env_fn(env_id: str, env_kwargs: dict[str, Any], wrappers: list | None = None) -> Callable[[], Any]:
    """A picklable-enough factory of ``gym.make("delta_gym:<env_id>", **env_kwargs)`` (wrapped)."""

    def _make():
        import gymnasium as gym

        import delta_gym  # noqa: F401  (registers the ids)

        env = gym.make(f"delta_gym:{env_id.removeprefix('delta_gym:')}", **env_kwargs)
        for cls, kwargs in wrappers or []:
            env = cls(env, **kwargs)
        return env

    return _make


def check_env(env_id: str, env_kwargs: dict[str, Any], wrappers: list | None = None) -> None:
    """Make (and close) one env of ``env_id`` with ``env_kwargs`` in this process: an unknown id or a
    bad argument raises DeltaInputError here, before any worker process is started."""
    import gymnasium as gym

    try:
        env = make_env_fn(env_id, env_kwargs, wrappers)()
    except gym.error.Error as exc:
        raise DeltaInputError(f"env {env_id!r}: {exc}") from None
    except TypeError as exc:
        raise DeltaInputError(f"env_kwargs of {env_id}: {exc}") from None
    env.close()


def check_run_folder(out: str | Path, name: str = "out") -> Path:
    """``out`` as a run folder: created now, or a DeltaInputError if a file is in the way."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise DeltaInputError(f"{name} {str(out)!r} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DeltaInputError(f"{name} {str(out)!r} cannot be created ({exc.strerror or exc})") from None
    return out


def observation_kind(space: Any) -> str:
    """``"asymmetric"`` for the Dict of ``envs.privileged.PrivilegedObservation`` (the deployed actor
    reads its ``"device"`` key only), ``"flat"`` for a Box."""
    from gymnasium import spaces

    from delta_gym.envs.privileged import DEVICE_KEY

    if isinstance(space, spaces.Dict) and DEVICE_KEY in space.spaces:
        return "asymmetric"
    return "flat"


def _schedule(value: Any) -> Any:
    """The zoo's ``lin_<x>`` string: a linear schedule from x to 0."""
    if isinstance(value, str) and value.startswith("lin_"):
        start = float(value.split("_", 1)[1])
        return lambda progress_remaining: progress_remaining * start
    return value


@dataclass
class Setup:
    """A model ready to learn, with its envs and the callbacks its hyperparameters asked for."""

    model: Any
    venv: Any
    normalize: bool
    normalize_kwargs: dict[str, Any]
    env_kwargs: dict[str, Any]
    n_envs: int
    timesteps: int
    callbacks: list = field(default_factory=list)
    hyperparams: dict[str, Any] = field(default_factory=dict)
    wrappers: list = field(default_factory=list)
    frame_stack: int | None = None

    def make_eval_env(self, env_id: str, seed: int, env_kwargs: dict[str, Any] | None = None):
        """A one-env evaluation VecEnv wrapped like the training one (statistics frozen)."""
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

        kwargs = self.env_kwargs if env_kwargs is None else env_kwargs
        env = make_vec_env(make_env_fn(env_id, kwargs, self.wrappers), n_envs=1, seed=seed)
        if self.frame_stack:
            env = VecFrameStack(env, self.frame_stack)
        if self.normalize:
            env = VecNormalize(env, **{**self.normalize_kwargs, "norm_reward": False, "training": False})
        return env


def folderless_logger(verbose: int = 0) -> Logger:
    """An SB3 logger that writes to stdout when ``verbose``, and to no folder: without one, SB3 makes
    an empty ``SB3-<date>`` folder in the temporary directory at every ``learn``."""
    from stable_baselines3.common.logger import HumanOutputFormat, Logger

    return Logger(None, [HumanOutputFormat(sys.stdout)] if verbose else [])


def build(
    env_id: str,
    algo: str,
    hp: dict[str, Any],
    seed: int = 0,
    n_envs: int | None = None,
    timesteps: int | None = None,
    tensorboard_log: str | None = None,
    subproc: bool = True,
    verbose: int = 0,
) -> Setup:
    """Interpret a zoo-format entry ``hp`` and build the model (SB3's SAC or TD3, sb3-contrib's TQC)."""
    import torch
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecFrameStack, VecNormalize

    algorithms = {"sac": SAC, "td3": TD3}
    if algo == "tqc":
        from sb3_contrib import TQC

        algorithms["tqc"] = TQC
    if algo not in algorithms:
        raise DeltaInputError(f"algo must be one of {tuple(algorithms)}, got {algo!r}")
    # One thread: on a 2-core machine two torch threads next to the env processes made each gradient
    # step 10x slower (62 ms against 5 ms, measured).
    torch.set_num_threads(1)
    hp = dict(hp)
    check_hyperparams(hp)
    timesteps = int(timesteps or hp.pop("n_timesteps", 0))
    hp.pop("n_timesteps", None)
    if timesteps <= 0:
        raise DeltaInputError("the number of timesteps must be positive")
    n_envs = int(n_envs or hp.pop("n_envs", 1))
    hp.pop("n_envs", None)
    normalize_spec = hp.pop("normalize", False)
    normalize = bool(normalize_spec)
    normalize_kwargs = literal_kwargs(normalize_spec, "normalize") if not isinstance(normalize_spec, bool) else {}
    if normalize and "gamma" in hp:
        normalize_kwargs.setdefault("gamma", hp["gamma"])
    env_kwargs = dict(hp.pop("env_kwargs", None) or {})
    wrappers = named_objects(hp.pop("env_wrapper", None))
    frame_stack = hp.pop("frame_stack", None)
    callbacks = [cls(**kwargs) for cls, kwargs in named_objects(hp.pop("callback", None))]
    if "policy_kwargs" in hp:
        hp["policy_kwargs"] = literal_kwargs(hp["policy_kwargs"], "policy_kwargs")
    noise_type, noise_std = hp.pop("noise_type", None), hp.pop("noise_std", None)
    if isinstance(hp.get("train_freq"), list):
        hp["train_freq"] = tuple(hp["train_freq"])
    hp["learning_rate"] = _schedule(hp.get("learning_rate", 3e-4))
    policy = hp.pop("policy", "MlpPolicy")
    # a dotted name is a policy class (e.g. delta_gym.training.asymmetric.AsymmetricSACPolicy)
    policy_obj = import_object(policy) if isinstance(policy, str) and "." in policy else policy

    vec_cls = SubprocVecEnv if subproc and n_envs > 1 else DummyVecEnv
    if vec_cls is SubprocVecEnv:  # a bad env fails here, in one line, not as the workers' tracebacks
        check_env(env_id, env_kwargs, wrappers)
    venv = make_vec_env(make_env_fn(env_id, env_kwargs, wrappers), n_envs=n_envs, seed=seed, vec_env_cls=vec_cls)
    if frame_stack:
        venv = VecFrameStack(venv, int(frame_stack))
    if normalize:
        venv = VecNormalize(venv, **normalize_kwargs)
    if noise_type:
        n_act = venv.action_space.shape[0]
        noise_cls = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}.get(noise_type)
        if noise_cls is None:
            raise DeltaInputError(f"noise_type must be 'normal' or 'ornstein-uhlenbeck', got {noise_type!r}")
        hp["action_noise"] = noise_cls(np.zeros(n_act), float(noise_std or 0.1) * np.ones(n_act))
    try:
        model = algorithms[algo](
            policy_obj, venv, seed=seed, verbose=verbose, tensorboard_log=tensorboard_log, device="cpu", **hp
        )
    except (TypeError, ValueError, AssertionError) as exc:  # SB3 checks some arguments with assert
        venv.close()
        raise DeltaInputError(f"bad hyperparameter for {algo}: {' '.join(str(exc).split())}") from exc
    if tensorboard_log is None:
        model.set_logger(folderless_logger(verbose))
    saved = {k: v for k, v in hp.items() if k not in ("action_noise",)}
    if noise_type:
        saved.update(noise_type=noise_type, noise_std=noise_std)
    return Setup(
        model,
        venv,
        normalize,
        normalize_kwargs,
        env_kwargs,
        n_envs,
        timesteps,
        callbacks,
        {**saved, "policy": policy, "normalize": normalize_spec},
        wrappers,
        int(frame_stack) if frame_stack else None,
    )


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
    hyperparams: str | Path | None = None,
    max_wall_s: float | None = None,
) -> Path:
    """Train and save (see the module docstring); returns the run folder. ``max_wall_s`` stops
    learning after that much wall time (the policy is saved as at the end of a run, and
    ``policy.json`` records ``stopped_at_wall_s`` and the steps reached)."""
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback

    env_id = env_id.removeprefix("delta_gym:")
    hp = load_hyperparams(algo, env_id, hyperparams)
    hp.update(overrides or {})
    check_hyperparams(hp)
    check_int(eval_freq, "eval_freq", 1)
    check_int(eval_episodes, "eval_episodes", 1)
    check_int(checkpoint_freq, "checkpoint_freq", 1)
    out = check_run_folder(out or Path("runs") / f"{env_id}_{algo}_seed{seed}")
    tb = None
    try:
        import tensorboard  # noqa: F401

        tb = str(out / "tb")
    except ImportError:
        pass
    setup = build(env_id, algo, hp, seed, n_envs, timesteps, tb)
    eval_env = setup.make_eval_env(env_id, EVAL_SEED_BASE + seed)

    class SaveBestStatistics(BaseCallback):
        """On a new best evaluation, save the statistics that go with best_model.zip."""

        def _on_step(self) -> bool:
            vn = self.model.get_vec_normalize_env()
            if vn is not None:
                vn.save(str(out / "best_model_vecnormalize.pkl"))
            return True

    class HeldOutEval(EvalCallback):
        """Every evaluation replays the same held-out episodes (seeds EVAL_SEED_BASE + seed ...), so
        that successive evaluations, and the best-model choice, compare like with like."""

        def _on_step(self) -> bool:
            evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
            if evaluating:
                eval_env.seed(EVAL_SEED_BASE + seed)
            ok = super()._on_step()
            if evaluating:  # the learning curve against wall time (curve.csv, evaluation time included)
                with (out / "curve.csv").open("a") as f:
                    f.write(f"{self.num_timesteps},{time.perf_counter() - t0:.1f},{self.last_mean_reward:.3f}\n")
            return ok

    class WallClock(BaseCallback):
        """Stop learning once ``max_wall_s`` has passed (checked every step)."""

        stopped = False

        def _on_step(self) -> bool:
            if max_wall_s is not None and time.perf_counter() - t0 > max_wall_s:
                WallClock.stopped = True
                return False
            return True

    failures = TrainingFailures()
    callbacks = [
        WallClock(),
        *setup.callbacks,
        failures,
        HeldOutEval(
            eval_env,
            callback_on_new_best=SaveBestStatistics(),
            n_eval_episodes=eval_episodes,
            eval_freq=max(1, eval_freq // setup.n_envs),
            best_model_save_path=str(out),
            log_path=str(out / "eval"),
            deterministic=True,
        ),
        CheckpointCallback(
            max(1, checkpoint_freq // setup.n_envs),
            str(out / "checkpoints"),
            name_prefix=algo,
            save_vecnormalize=setup.normalize,
        ),
    ]
    (out / "curve.csv").write_text("timesteps,wall_s,eval_mean_return\n")
    t0 = time.perf_counter()
    setup.model.learn(total_timesteps=setup.timesteps, callback=callbacks, progress_bar=progress, tb_log_name=algo)
    wall = time.perf_counter() - t0
    meta = {
        "env_id": env_id,
        "algo": algo,
        "timesteps": setup.timesteps if not WallClock.stopped else setup.model.num_timesteps,
        "seed": seed,
        "n_envs": setup.n_envs,
        "wall_time_s": round(wall, 1),
        "compensator": setup.env_kwargs.get("compensator", "analytic"),
        "env_kwargs": setup.env_kwargs,
        "normalize_obs": setup.normalize,
        "observation": observation_kind(setup.venv.observation_space),
        "frame_stack": setup.frame_stack or 1,
        "command": " ".join(sys.argv),
        "hyperparams": setup.hyperparams,
        "training_failures": failures.summary(),
    }
    if WallClock.stopped:
        meta.update(stopped_at_wall_s=max_wall_s, planned_timesteps=setup.timesteps)
    save_policy(setup.model, out / "policy.zip", meta, setup.venv if setup.normalize else None)
    setup.venv.close()
    eval_env.close()
    return out

"""stable-baselines3 callbacks that rl-baselines3-zoo accepts by name (the ``callback`` key of a
hyperparameter file) and that ``delta-gym train`` uses too.

- ``ResidualZeroInit``: residual policy learning (Silver et al. 2018) starts at the base compensator.
- ``HapticMetrics``: the haptic measures of evaluation episodes in SB3's logger, so in TensorBoard
  (and in W&B with the zoo's ``--track``): ``haptic/felt_force_rms_n``, ``haptic/wall_rms_n``,
  ``haptic/failures``, ``haptic/drift_mmps``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecFrameStack, unwrap_vec_wrapper

from delta_gym.bench.compensation import run_episode
from delta_gym.control.residual import ResidualPolicyController
from delta_gym.envs.privileged import DEVICE_KEY
from delta_gym.training.hyperparams_file import EVAL_SEED_BASE


def zero_last_layer(model: Any, log_std_init: float = -2.0) -> None:
    """Make the actor's mean output exactly zero, so training starts at the base compensator. For
    SAC also start the exploration small: its log-std head is a linear layer whose random initial
    output gives std ~ 1, i.e. residual torques that saturate at +-residual_limit_nm at random
    (measured: early episodes 5-10x worse than the baseline, with failures); zero weights and a bias
    of ``log_std_init`` give std = e^-2 = 0.14. TD3's target actor is synchronised."""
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


class ResidualZeroInit(BaseCallback):
    """Zero the actor's mean layer (and set SAC's log-std head to ``log_std_init``) when training
    starts from scratch; a model that has already trained (``num_timesteps > 0``) is left alone."""

    def __init__(self, log_std_init: float = -2.0, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.log_std_init = float(log_std_init)
        self.applied = False

    def _on_training_start(self) -> None:
        if self.model.num_timesteps == 0 and not self.applied:
            zero_last_layer(self.model, self.log_std_init)
            self.applied = True
            if self.verbose:
                print("ResidualZeroInit: actor mean layer zeroed, training starts at the base compensator")

    def _on_step(self) -> bool:
        return True


def _env_kwargs_of(training_env: Any) -> dict[str, Any]:
    """The constructor arguments of the first training env (a DeltaHapticEnv under wrappers)."""
    try:
        kwargs = training_env.get_attr("_init_kwargs", [0])[0]
    except (AttributeError, Exception):  # not a delta_gym env
        return {}
    return {k: v for k, v in dict(kwargs).items() if k not in ("render_mode",)}


def _frame_stack_of(training_env: Any) -> int:
    """How many observations the policy reads at once: the n_stack of a VecFrameStack among the
    training env's wrappers, else 1."""
    stack = unwrap_vec_wrapper(training_env, VecFrameStack)
    return 1 if stack is None else int(stack.stacked_obs.n_stack)


class HapticMetrics(BaseCallback):
    """Every ``eval_freq`` environment steps, run the current policy deterministically (with the
    training run's observation normalisation) on fixed evaluation episodes and record:

    - ``haptic/felt_force_rms_n``: RMS of felt minus desired force over ``n_episodes`` of the
      training env's own task (N);
    - ``haptic/failures``: how many of them failed (left the workspace, simulation blew up);
    - ``haptic/wall_rms_n``: RMS force error in contact over one virtual-wall episode of
      ``wall_episode_s`` (N; NaN if the hand never reached the wall);
    - ``haptic/drift_mmps``: mean speed of the released handle over 1 s from rest (mm/s).

    The envs are built from the training env's own arguments (``env_kwargs`` to override).
    """

    def __init__(
        self,
        eval_freq: int = 20_000,
        n_episodes: int = 2,
        wall: bool = True,
        drift: bool = True,
        seed_base: int = EVAL_SEED_BASE,
        env_kwargs: dict[str, Any] | None = None,
        wall_episode_s: float = 4.0,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        self.wall_episode_s = float(wall_episode_s)
        self.eval_freq = int(eval_freq)
        self.n_episodes = int(n_episodes)
        self.wall, self.drift = bool(wall), bool(drift)
        self.seed_base = int(seed_base)
        self.env_kwargs = env_kwargs
        self.last: dict[str, float] = {}
        self._envs: dict[str, Any] = {}

    def _make(self, kind: str):
        from delta_gym.envs.haptic_env import DeltaHapticEnv
        from delta_gym.operator.tasks import WORKSPACE_CENTRE_M, FixedPointTask

        if kind not in self._envs:
            base = dict(self.env_kwargs) if self.env_kwargs is not None else _env_kwargs_of(self.training_env)
            if kind == "wall":
                base.update(task="wall", task_kwargs=None, randomize=False, episode_s=self.wall_episode_s)
            elif kind == "drift":
                base.update(task="hold", task_kwargs=None, operator=False, episode_s=1.0, randomize=False)
            env = DeltaHapticEnv(**base)
            if kind == "drift":
                env.task = FixedPointTask(WORKSPACE_CENTRE_M, env.params)
            self._envs[kind] = env
        return self._envs[kind]

    def _controller(self, env) -> ResidualPolicyController:
        vn = self.model.get_vec_normalize_env()
        asymmetric = isinstance(self.model.observation_space, spaces.Dict)
        rms = None if vn is None or not vn.norm_obs else vn.obs_rms
        if isinstance(rms, dict):  # an asymmetric policy: the actor's (device) key
            rms = rms[DEVICE_KEY]
        mean = None if rms is None else rms.mean.copy()
        var = None if rms is None else rms.var.copy()
        clip = 10.0 if vn is None else float(vn.clip_obs)
        return ResidualPolicyController(
            self.model,
            env.compensator_name,
            "current policy",
            mean,
            var,
            clip,
            env.force_sensor,
            observation="asymmetric" if asymmetric else "flat",
            frame_stack=_frame_stack_of(self.training_env),
        )

    def evaluate(self) -> dict[str, float]:
        """Run the evaluation episodes now; returns (and records) the metrics."""
        env = self._make("task")
        ctrl = self._controller(env)
        sq, n, failures = 0.0, 0, 0
        for k in range(self.n_episodes):
            r = run_episode(env, ctrl, self.seed_base + k)
            sq += float(np.sum(r["force_error_rms_n"] ** 2))
            n += len(r["force_error_rms_n"])
            failures += r["failed"] is not None
        out = {"felt_force_rms_n": math.sqrt(sq / max(n, 1)), "failures": float(failures)}
        if self.wall:
            r = run_episode(self._make("wall"), ctrl, self.seed_base + 500)
            steps = float(r["contact_steps"].sum())
            out["wall_rms_n"] = math.sqrt(float(r["contact_error_sq_sum"].sum()) / steps) if steps else float("nan")
        if self.drift:
            denv = self._make("drift")
            r = run_episode(denv, ctrl, self.seed_base)
            start = denv.task.point_m
            out["drift_mmps"] = 1e3 * float(np.linalg.norm(r["handle_pos_m"][-1] - start)) / max(r["time_s"][-1], 1e-9)
        for key, value in out.items():
            self.logger.record(f"haptic/{key}", value)
        self.last = out
        return out

    def _on_step(self) -> bool:
        period = max(1, self.eval_freq // max(1, self.training_env.num_envs))
        if self.eval_freq > 0 and self.n_calls % period == 0:
            self.evaluate()
            self.logger.dump(self.num_timesteps)
        return True

    def _on_training_end(self) -> None:
        for env in self._envs.values():
            env.close()
        self._envs.clear()


class TrainingFailures(BaseCallback):
    """Counts the training episodes and those that ended in a failure (``info["failure"]``: left the
    workspace, hit a singularity, blew up): the failure rate of exploration. Logged as
    ``haptic/train_failure_rate`` (cumulative) and kept in ``episodes`` / ``failures`` / ``by_cause``."""

    def __init__(self, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.episodes = 0
        self.failures = 0
        self.by_cause: dict[str, int] = {}

    def _on_step(self) -> bool:
        for done, info in zip(self.locals.get("dones", ()), self.locals.get("infos", ()), strict=False):
            if not done:
                continue
            self.episodes += 1
            failure = info.get("failure")
            if failure:
                self.failures += 1
                cause = str(failure).split(":", 1)[0]
                self.by_cause[cause] = self.by_cause.get(cause, 0) + 1
        if self.episodes:
            self.logger.record("haptic/train_failure_rate", self.failures / self.episodes)
        return True

    def summary(self) -> dict[str, Any]:
        rate = self.failures / self.episodes if self.episodes else float("nan")
        return {"episodes": self.episodes, "failures": self.failures, "rate": rate, "by_cause": dict(self.by_cause)}

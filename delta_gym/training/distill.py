"""Teacher and student: DAgger from a force-sensor residual into a sensorless one.

The teacher is a residual trained with a force sensor in the handle (``--recipe forcesensor-law``):
with the hand's force in its input it learns what a sensorless learner cannot. The student sees only
what a device without the sensor knows (the env's observation with the virtual force sensor's
estimate) and runs on the device controller the teacher ran on (its 1 kHz law, gates, soft boundary),
minus the sensor. DAgger (Ross, Gordon and Bagnell, 2011): at iteration ``i`` each control step is
driven by the teacher with probability ``beta_i`` (1 at the first, then halved), else by the student;
the teacher labels every state visited, the labels are aggregated and the student's actor (SB3's SAC
actor, so the student saves, loads and benchmarks like any trained policy) regresses its deterministic
action onto them. The teacher reads the true hand force, which it may: it only labels, in simulation.

The ``imitation`` package's DAgger would downgrade stable-baselines3 and Gymnasium; this loop runs on
SB3's own policy.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from delta_gym.errors import DeltaInputError, check_int, check_number
from delta_gym.progress import ProgressHook, report

#: Seeds of the episodes the student and teacher roll out (training seeds, below the benchmark's).
DISTILL_SEED_BASE = 30_000
#: Env options that only the teacher's device has.
TEACHER_ONLY_KEYS = ("force_sensor", "force_sensor_model")


@dataclass(frozen=True)
class DistillConfig:
    """Sizes of a DAgger run."""

    iterations: int = 6
    episodes_per_iteration: int = 12
    epochs: int = 30
    batch_size: int = 256
    learning_rate: float = 1e-3
    first_beta: float = 1.0
    beta_decay: float = 0.5
    seed: int = 0
    #: observations the student reads, oldest first (a short history: the device cannot see the hand's
    #: force, and a history shows what the observer's estimate and the encoders do over it)
    frame_stack: int = 1

    def __post_init__(self) -> None:
        check_int(self.iterations, "iterations", 1)
        check_int(self.episodes_per_iteration, "episodes_per_iteration", 1)
        check_int(self.epochs, "epochs", 1)
        check_int(self.batch_size, "batch_size", 1)
        check_number(self.learning_rate, "learning_rate", 0.0, 1.0, low_open=True)
        check_number(self.first_beta, "first_beta", 0.0, 1.0)
        check_number(self.beta_decay, "beta_decay", 0.0, 1.0)
        check_int(self.frame_stack, "frame_stack", 1)

    def beta(self, iteration: int) -> float:
        """Probability that the teacher drives a step at ``iteration``."""
        return self.first_beta * self.beta_decay**iteration


def student_env_kwargs(teacher_env_kwargs: dict[str, Any], overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The teacher's env options without its sensor, updated with ``overrides`` (the student's own
    gates, say, or the task it is distilled on): the device the student is deployed on."""
    kwargs = {k: v for k, v in teacher_env_kwargs.items() if k not in TEACHER_ONLY_KEYS}
    kwargs.update(overrides or {})
    if any(kwargs.get(k) for k in TEACHER_ONLY_KEYS):
        raise DeltaInputError("the student has no force sensor: leave force_sensor out of its env options")
    if not kwargs.get("observer"):
        raise DeltaInputError("the student needs the virtual force sensor: give it observer=True")
    return kwargs


class _TeacherView:
    """The teacher's observation of the student's env: the same fields plus the hand's force."""

    def __init__(self, env, teacher, teacher_env_kwargs: dict[str, Any]) -> None:
        from delta_gym.envs.observation import ObservationLayout
        from delta_gym.firmware.gate import as_gate

        base = env.unwrapped
        gate = as_gate(teacher_env_kwargs.get("contact_gate", False))
        if gate is not None and gate.observe and base.servo.contact_gate is None:
            raise DeltaInputError("the teacher observes a contact gate: give the student one too")
        self.env = base
        self.teacher = teacher
        self.layout = ObservationLayout(
            base.nominal_drive.joint_torque_limit_nm,
            True,
            bool(teacher_env_kwargs.get("observer", False)),
            gate is not None and gate.observe,
            bool(teacher_env_kwargs.get("observe_friction", False)),
        )

    def act(self, hand_force_n: np.ndarray) -> np.ndarray:
        obs = self.layout.build(self.env.servo.state, self.env._last_action, hand_force_n)
        return np.asarray(self.teacher.act(obs), dtype=np.float32)


def distill(
    teacher_path: str | Path,
    out: str | Path,
    env_id: str = "DeltaHapticMix-v0",
    config: DistillConfig = DistillConfig(),
    progress: ProgressHook | None = None,
    env_overrides: dict[str, Any] | None = None,
) -> Path:
    """Distil the teacher policy at ``teacher_path`` into a sensorless student saved in ``out``
    (``policy.zip``, ``policy.json``, ``vecnormalize.pkl``, ``distill.csv``); returns the zip's path.
    ``env_overrides`` are env options of the student beyond the teacher's (``student_env_kwargs``)."""
    import gymnasium as gym
    import torch as th
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack, VecNormalize

    import delta_gym  # noqa: F401  (registers the ids)
    from delta_gym.control.policy_file import load_policy, save_policy
    from delta_gym.control.residual import ResidualPolicyController
    from delta_gym.firmware.history import ObservationStack

    t0 = time.perf_counter()
    out = Path(out)
    teacher_file = load_policy(teacher_path)
    teacher_kwargs = dict(teacher_file.metadata.get("env_kwargs") or {})
    if not teacher_kwargs.get("force_sensor"):
        raise DeltaInputError(f"the teacher {teacher_path} has no force sensor: nothing to distil")
    kwargs = student_env_kwargs(teacher_kwargs, env_overrides)
    teacher = ResidualPolicyController.load(teacher_path)
    th.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    env = gym.make(f"delta_gym:{env_id.removeprefix('delta_gym:')}", **kwargs)
    view = _TeacherView(env, teacher, teacher_kwargs)
    student_venv = DummyVecEnv([lambda: gym.make(f"delta_gym:{env_id.removeprefix('delta_gym:')}", **kwargs)])
    if config.frame_stack > 1:
        student_venv = VecFrameStack(student_venv, config.frame_stack)
    history = ObservationStack(config.frame_stack)
    student = SAC(
        "MlpPolicy",
        student_venv,
        policy_kwargs={"net_arch": [128, 128], "log_std_init": -2.0},
        seed=config.seed,
        device="cpu",
    )
    actor = student.actor
    optim = th.optim.Adam(actor.parameters(), lr=config.learning_rate)
    obs_data: list[np.ndarray] = []
    labels: list[np.ndarray] = []
    mean = var = None
    rows = []
    total = config.iterations * config.episodes_per_iteration
    done_episodes = 0
    report(progress, "DAgger episodes", 0, total)
    for it in range(config.iterations):
        beta = config.beta(it)
        returns, forces = [], []
        for ep in range(config.episodes_per_iteration):
            seed = DISTILL_SEED_BASE + 1000 * config.seed + it * config.episodes_per_iteration + ep
            obs, _ = env.reset(seed=seed)
            history.reset()
            obs = history.push(obs)
            teacher.reset()
            hand = np.zeros(3)
            done, ret, sq, n = False, 0.0, 0.0, 0
            while not done:
                a_teacher = view.act(hand)
                obs_data.append(obs.copy())
                labels.append(np.clip(a_teacher, -1.0, 1.0))
                if rng.uniform() < beta or mean is None:
                    action = a_teacher
                else:
                    action = _student_act(actor, obs, mean, var)
                obs, reward, terminated, truncated, info = env.step(action)
                obs = history.push(obs)
                hand = -np.asarray(info["felt_force_n"], dtype=float)
                ret += float(reward)
                sq += float(info["force_error_rms_n"]) ** 2
                n += 1
                done = terminated or truncated
            returns.append(ret)
            forces.append(np.sqrt(sq / max(n, 1)))
            done_episodes += 1
            report(progress, "DAgger episodes", done_episodes, total)
        x = np.asarray(obs_data, dtype=np.float32)
        if mean is None:  # the statistics of the teacher's own states, then frozen
            mean, var = x.mean(axis=0), x.var(axis=0)
        loss = _regress(actor, optim, x, np.asarray(labels, dtype=np.float32), mean, var, config, rng)
        rows.append(
            {
                "iteration": it,
                "beta": beta,
                "samples": len(x),
                "mean_return": float(np.mean(returns)),
                "felt_force_rms_n": float(np.mean(forces)),
                "train_mse": loss,
                "wall_s": round(time.perf_counter() - t0, 1),
            }
        )
    env.close()
    out.mkdir(parents=True, exist_ok=True)
    norm = VecNormalize(student.get_env(), norm_obs=True, norm_reward=False, clip_obs=10.0, training=False)
    norm.obs_rms.mean, norm.obs_rms.var, norm.obs_rms.count = mean.astype(np.float64), var.astype(np.float64), len(x)
    meta = {
        "env_id": env_id,
        "algo": "sac",
        "seed": config.seed,
        "compensator": kwargs.get("compensator", "analytic"),
        "env_kwargs": kwargs,
        "observation": "flat",
        "frame_stack": config.frame_stack,
        "distilled_from": str(teacher_file.path),
        "teacher_env_kwargs": teacher_kwargs,
        "distill": asdict(config),
        "samples": len(x),
        "wall_time_s": round(time.perf_counter() - t0, 1),
        "iterations": rows,
    }
    path = save_policy(student, out / "policy.zip", meta, norm)
    student.get_env().close()
    header = list(rows[0])
    (out / "distill.csv").write_text(
        ",".join(header) + "\n" + "".join(",".join(str(r[k]) for k in header) + "\n" for r in rows)
    )
    (out / "distill.json").write_text(json.dumps(rows, indent=2))
    return path


def _normalise(x: np.ndarray, mean: np.ndarray, var: np.ndarray) -> np.ndarray:
    return np.clip((x - mean) / np.sqrt(var + 1e-8), -10.0, 10.0).astype(np.float32)


def _student_act(actor, obs: np.ndarray, mean: np.ndarray, var: np.ndarray) -> np.ndarray:
    import torch as th

    with th.no_grad():
        a = actor(th.as_tensor(_normalise(obs[None], mean, var)), deterministic=True)
    return a.numpy()[0]


def _regress(actor, optim, x, y, mean, var, config: DistillConfig, rng: np.random.Generator) -> float:
    """Fit the actor's deterministic action to the labels (MSE), ``epochs`` passes; the last pass's loss."""
    import torch as th

    xn = th.as_tensor(_normalise(x, mean, var))
    yt = th.as_tensor(y)
    n = len(xn)
    last = float("nan")
    for _ in range(config.epochs):
        order = th.as_tensor(rng.permutation(n))
        total = 0.0
        for start in range(0, n, config.batch_size):
            idx = order[start : start + config.batch_size]
            pred = actor(xn[idx], deterministic=True)
            loss = th.nn.functional.mse_loss(pred, yt[idx])
            optim.zero_grad()
            loss.backward()
            optim.step()
            total += float(loss.detach()) * len(idx)
        last = total / n
    return last

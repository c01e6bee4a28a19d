"""``delta-gym fit-law``: the structured residual law, fitted on the Mix world by Optuna.

The law is ``firmware.dynamics_law.IdentifiedDynamicsLaw`` (the identified inertia and friction fed
forward at 1 kHz) with its free parameters (``LAW_PARAMETERS``): the inertia and friction gains,
corrections to the static compensator's lumped masses, and release detection on the virtual force
sensor. It runs behind the contact gate and the soft boundary, on top of the analytic compensator,
in ``DeltaHapticMix-v0`` with the observer on and no control-rate action. Optuna's TPE sampler
maximises the mean return over fixed training episodes (seeds from ``FIT_SEED_BASE``, far from the
benchmark's); the first trial is the hand-chosen law (``FEEDFORWARD_GAINS``, no corrections, no
release detection), so the fit can only improve on it on those episodes.

A few parameters and a return that a policy-gradient learner sees through heavy operator noise:
black-box search on whole episodes is the learner that fits this residual (README, "The fitted law").
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.errors import check_int
from delta_gym.firmware.dynamics_law import FEEDFORWARD_GAINS, IdentifiedDynamicsLaw, write_law_file
from delta_gym.model.dynamics import load_dynamics
from delta_gym.progress import ProgressHook, report

#: Training episodes of the fit: seeds FIT_SEED_BASE, FIT_SEED_BASE + 1, ... (the benchmark's start at 1,000,000).
FIT_SEED_BASE = 20_000
#: The env the law is fitted in: the Mix world with the observer, the contact gate and the soft boundary.
#: The gate hands over to the rendering 30 mm from a surface (fully back at 80 mm), wider than its
#: default: whatever the law did in the default's approach zone raised the in-contact wall error on
#: training walls (the shipped law file's "refinement").
FIT_ENV_KWARGS: dict[str, Any] = {
    "task": "mix",
    "randomize": True,
    "observer": True,
    "contact_gate": {"off_m": 0.03, "on_m": 0.08},
    "soft_boundary": True,
}
#: Search ranges. Gravity corrections span the calibrated-minus-analytic masses (+0.001 kg m,
#: -0.034 kg, +0.075 kg) and the exact-minus-analytic ones (0, -0.014, +0.042) with room on each side.
RANGES: dict[str, tuple[float, float]] = {
    "inertia_gain": (0.0, 0.6),
    "friction_gain": (0.0, 1.0),
    "delta_disk_moment_kgm": (-0.004, 0.004),
    "delta_upper_mass_kg": (-0.05, 0.02),
    "delta_lower_mass_kg": (-0.05, 0.12),
    "release_force_n": (0.0, 0.6),
    "release_hold_s": (0.02, 0.2),
    "released_gain": (0.0, 1.0),
}


#: Law parameters held fixed in the fit: the Mix return is flat in the push gate (-473 to -481 over
#: 0.005-0.04 N m on 48 episodes), which was chosen on training let-go and free-space episodes
#: (the shipped law file's "refinement").
FIXED: dict[str, float] = {"push_torque_nm": 0.01}


@dataclass
class FitResult:
    law: dict[str, Any]
    best_return: float
    first_return: float
    trials: int
    episodes: int
    seed_base: int
    wall_time_s: float
    history: list[tuple[int, float]]

    def write(self, path: str | Path) -> Path:
        fit = {k: v for k, v in self.__dict__.items() if k not in ("law", "history")}
        return write_law_file(path, self.law, fit=fit, env_kwargs=FIT_ENV_KWARGS, command="delta-gym fit-law")


def law_kwargs(values: dict[str, float]) -> dict[str, Any]:
    """``IdentifiedDynamicsLaw`` keyword arguments of one point of ``RANGES``."""
    return {
        "inertia_gain": values["inertia_gain"],
        "friction_gain": values["friction_gain"],
        "gravity_delta": (
            values["delta_disk_moment_kgm"],
            values["delta_upper_mass_kg"],
            values["delta_lower_mass_kg"],
        ),
        "release_force_n": values["release_force_n"],
        "release_hold_s": values["release_hold_s"],
        "released_gain": values["released_gain"],
        **FIXED,
    }


def mean_return(law: IdentifiedDynamicsLaw, episodes: int, seed_base: int = FIT_SEED_BASE) -> float:
    """Mean return of the zero action with ``law`` in the fit's env over ``episodes`` fixed episodes."""
    env = DeltaHapticEnv(**FIT_ENV_KWARGS, residual_law=law)
    zero = np.zeros(3, dtype=np.float32)
    total = 0.0
    try:
        for k in range(episodes):
            env.reset(seed=seed_base + k)
            while True:
                _, reward, terminated, truncated, _ = env.step(zero)
                total += reward
                if terminated or truncated:
                    break
    finally:
        env.close()
    return total / episodes


def fit_law(trials: int = 80, episodes: int = 24, seed: int = 0, progress: ProgressHook | None = None) -> FitResult:
    """Fit the law's parameters by TPE (see the module docstring)."""
    import optuna

    trials = check_int(trials, "trials", 1, 100_000)
    episodes = check_int(episodes, "episodes", 1, 100_000)
    dynamics = load_dynamics()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="maximize", sampler=optuna.samplers.TPESampler(seed=seed))
    start = {
        **{k: 0.0 for k in RANGES},
        **FEEDFORWARD_GAINS,
        "release_hold_s": 0.05,
        "released_gain": 1.0,
    }
    study.enqueue_trial(start)
    history: list[tuple[int, float]] = []

    def objective(trial) -> float:
        values = {name: trial.suggest_float(name, lo, hi) for name, (lo, hi) in RANGES.items()}
        value = mean_return(IdentifiedDynamicsLaw(dynamics, **law_kwargs(values)), episodes)
        history.append((trial.number, value))
        report(progress, "fit-law", len(history), trials)
        return value if math.isfinite(value) else -1e12

    t0 = time.perf_counter()
    study.optimize(objective, n_trials=trials)
    best = study.best_trial
    return FitResult(
        law=law_kwargs(best.params),
        best_return=float(best.value),
        first_return=float(study.trials[0].value),
        trials=len(study.trials),
        episodes=episodes,
        seed_base=FIT_SEED_BASE,
        wall_time_s=round(time.perf_counter() - t0, 1),
        history=history,
    )

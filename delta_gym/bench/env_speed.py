"""Benchmark of the Gymnasium envs: control steps per second, the overhead over bare physics, and the
analytic baseline's force error (zero residual) on the timed episodes (seeds 0..repeats-1).

The overhead ratio is (wall time of env.step) / (wall time of the same number of DeltaSim.step_fast
calls with the same solver and drive), measured side by side in one run; it counts what the env adds
per physics step: encoder read-out and velocity estimates, FK, F_des, the compensator, the hand.
"""

from __future__ import annotations

import time

import numpy as np

from delta_gym.envs.registration import ENV_IDS
from delta_gym.model.params import DeltaParams


def _time_env(env_id: str, steps: int, repeats: int, params: DeltaParams | None = None) -> tuple[float, int, float]:
    import gymnasium as gym

    env = gym.make(f"delta_gym:{env_id}", **({"params": params} if params is not None else {}))
    times, errors = [], []
    for r in range(repeats):
        env.reset(seed=r)
        t0 = time.perf_counter()
        done = 0
        while done < steps:
            _, _, term, trunc, info = env.step(np.zeros(3, dtype=np.float32))
            errors.append(info["force_error_rms_n"])
            done += 1
            if term or trunc:
                env.reset(seed=100 + r + done)
        times.append((time.perf_counter() - t0) / steps)
    n_sub = env.unwrapped.n_substeps
    env.close()
    return float(np.median(times)), n_sub, float(np.sqrt(np.mean(np.square(errors))))


def _time_sim(n: int, repeats: int, params: DeltaParams | None = None) -> float:
    from delta_gym.device.sim import DeltaSim

    sim = DeltaSim() if params is None else DeltaSim(params)
    tau = sim.gravity_torque_truth(np.zeros(3))
    times = []
    for _ in range(repeats):
        sim.reset(np.zeros(3))
        t0 = time.perf_counter()
        for _ in range(n):
            sim.step_fast(tau)
        times.append((time.perf_counter() - t0) / n)
    sim.close()
    return float(np.median(times))


def run_env_benchmark(steps: int = 400, repeats: int = 5, params: DeltaParams | None = None) -> dict:
    """Median control steps/s of every registered id (on ``params``, default the paper's device), and
    its overhead over ``DeltaSim.step_fast``."""
    sim_step = _time_sim(steps * 10, repeats, params)
    rows = {}
    for env_id in ENV_IDS:
        per_step, n_sub, err = _time_env(env_id, steps, repeats, params)
        rows[env_id] = {
            "baseline_force_error_rms_n": err,
            "control_steps_per_s": 1.0 / per_step,
            "physics_steps_per_s": n_sub / per_step,
            "real_time_factor": (n_sub / 1000.0) / per_step,
            "overhead_ratio": per_step / (n_sub * sim_step),
        }
    return {"steps": steps, "repeats": repeats, "sim_step_fast_steps_per_s": 1.0 / sim_step, "envs": rows}

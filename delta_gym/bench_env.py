"""Benchmark of the Gymnasium envs: control steps per second, the overhead over bare physics, and the
analytic baseline's force error (zero residual) on the timed episodes (seeds 0..repeats-1).

The overhead ratio is (wall time of env.step) / (wall time of the same number of DeltaSim.step_fast
calls with the same solver and drive), measured side by side in one run; it counts what the env adds
per physics step: encoder read-out and velocity estimates, FK, F_des, the compensator, the hand.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from delta_gym.registration import ENV_IDS


def _time_env(env_id: str, steps: int, repeats: int) -> float:
    import gymnasium as gym

    env = gym.make(f"delta_gym:{env_id}")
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


def _time_sim(n: int, repeats: int) -> float:
    from delta_gym.sim import DeltaSim

    sim = DeltaSim()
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


def main(steps: int = 400, repeats: int = 5, json_path: str | None = None) -> dict:
    from rich.console import Console
    from rich.table import Table

    sim_step = _time_sim(steps * 10, repeats)
    rows = {}
    for env_id in ENV_IDS:
        per_step, n_sub, err = _time_env(env_id, steps, repeats)
        rows[env_id] = {
            "baseline_force_error_rms_n": err,
            "control_steps_per_s": 1.0 / per_step,
            "physics_steps_per_s": n_sub / per_step,
            "real_time_factor": (n_sub / 1000.0) / per_step,
            "overhead_ratio": per_step / (n_sub * sim_step),
        }
    table = Table(
        title=f"Env speed (median of {repeats} x {steps} control steps; bare sim {1 / sim_step:,.0f} steps/s)"
    )
    for col in ("env", "control steps/s", "physics steps/s", "x real time", "overhead vs sim", "analytic RMS N"):
        table.add_column(col, justify="right")
    for env_id, r in rows.items():
        table.add_row(
            env_id,
            f"{r['control_steps_per_s']:.0f}",
            f"{r['physics_steps_per_s']:,.0f}",
            f"{r['real_time_factor']:.2f}",
            f"{r['overhead_ratio']:.2f}",
            f"{r['baseline_force_error_rms_n']:.3f}",
        )
    Console(width=None if sys.stdout.isatty() else 200).print(table)
    result = {"sim_step_fast_steps_per_s": 1.0 / sim_step, "envs": rows}
    if json_path:
        Path(json_path).write_text(json.dumps(result, indent=2))
    return result

"""Benchmark of the Gymnasium envs: physics and control steps per second of DeltaHaptic-v0 on both
mechanisms beside the devices they run on, every registered id on the default mechanism, and the
analytic baseline's force error (zero residual) on the timed episodes (seeds 0..repeats-1).

Everything is measured in one run with the repeats interleaved (one repeat of each loop in turn), so
that a busy machine slows them alike and the ratios hold:

- ``device``: per mechanism, ``DeltaSim.step_fast`` (friction drive, holding the home pose) and
  ``ServoLoop.tick`` (the device with its 1 kHz controller: encoders, estimates, FK, compensator);
- ``envs``: per env, physics steps/s, its ratio to the full tree's ``step_fast``, and its overhead:
  env time per physics step over ``ServoLoop.tick`` (what the env adds to the device: the hand, the
  force error, the control step) and over ``step_fast`` (the older figure, controller included).
"""

from __future__ import annotations

import time

import numpy as np

from delta_gym.device.description import DEFAULT_MECHANISM
from delta_gym.envs.registration import ENV_IDS
from delta_gym.model.params import DeltaParams

#: The env measured on both mechanisms.
MAIN_ENV = "DeltaHaptic-v0"


def _env_loop(env_id: str, mechanism: str, steps: int, params: DeltaParams | None = None):
    import gymnasium as gym

    env = gym.make(f"delta_gym:{env_id}", mechanism=mechanism, **({"params": params} if params is not None else {}))
    errors: list[float] = []
    zero = np.zeros(3, dtype=np.float32)
    state = {"r": 0}

    def reset() -> None:
        env.reset(seed=state["r"])
        state["r"] += 1

    def loop() -> float:
        done = 0
        t0 = time.perf_counter()
        while done < steps:
            _, _, term, trunc, info = env.step(zero)
            errors.append(info["force_error_rms_n"])
            done += 1
            if term or trunc:
                env.reset(seed=100 + state["r"] + done)
        return (time.perf_counter() - t0) / (steps * env.unwrapped.n_substeps)

    return env, reset, loop, errors


def _device_loops(mechanism: str, steps: int, params: DeltaParams | None = None):
    from delta_gym.device.sim import DeltaSim
    from delta_gym.firmware.servo import ServoLoop
    from delta_gym.model.statics import make_compensator

    sim = DeltaSim(mechanism=mechanism) if params is None else DeltaSim(params, mechanism=mechanism)
    servo = ServoLoop(sim, make_compensator("analytic", sim.params))
    tau = sim.gravity_torque_truth(np.zeros(3)).tolist()

    def reset() -> None:
        sim.reset(np.zeros(3))
        servo.reset()

    def fast() -> float:
        t0 = time.perf_counter()
        for _ in range(steps):
            sim.step_fast(tau)
        return (time.perf_counter() - t0) / steps

    def tick() -> float:
        t0 = time.perf_counter()
        for _ in range(steps):
            servo.tick()
        return (time.perf_counter() - t0) / steps

    return sim, {"step_fast": (reset, fast), "servo": (reset, tick)}


def run_env_benchmark(steps: int = 400, repeats: int = 5, params: DeltaParams | None = None) -> dict:
    """Every loop of the module docstring, interleaved, on ``params`` (default: the paper's device);
    medians of ``repeats``."""
    loops: dict[str, tuple] = {}
    closers = []
    for mech in ("full", "reduced"):
        sim, dev = _device_loops(mech, steps * 10, params)
        closers.append(sim)
        loops |= {f"{mech}/{k}": v for k, v in dev.items()}
    errors: dict[str, list[float]] = {}
    n_sub: dict[str, int] = {}
    env_keys = [(MAIN_ENV, "full")] + [(e, DEFAULT_MECHANISM) for e in ENV_IDS]
    for env_id, mech in env_keys:
        env, reset, loop, errs = _env_loop(env_id, mech, steps, params)
        closers.append(env)
        key = f"{env_id}/{mech}"
        loops[key] = (reset, loop)
        errors[key] = errs
        n_sub[key] = env.unwrapped.n_substeps
    times: dict[str, list[float]] = {k: [] for k in loops}
    for reset, loop in loops.values():  # warm-up
        reset()
        loop()
    for _ in range(repeats):
        for key, (reset, loop) in loops.items():
            reset()
            times[key].append(loop())
    for c in closers:
        c.close()
    med = {k: float(np.median(v)) for k, v in times.items()}
    full_fast = med["full/step_fast"]
    device = {
        k: {"steps_per_s": 1.0 / v, "x_full_step_fast": full_fast / v, "repeats_steps_per_s": [1 / t for t in times[k]]}
        for k, v in med.items()
        if "/" in k and k.split("/")[1] in ("step_fast", "servo") and k.split("/")[0] in ("full", "reduced")
    }
    rows = {}
    for env_id, mech in env_keys:
        key = f"{env_id}/{mech}"
        per_physics = med[key]
        rows[key] = {
            "env": env_id,
            "mechanism": mech,
            "baseline_force_error_rms_n": float(np.sqrt(np.mean(np.square(errors[key])))),
            "control_steps_per_s": 1.0 / (per_physics * n_sub[key]),
            "physics_steps_per_s": 1.0 / per_physics,
            "real_time_factor": (1.0 / per_physics) / 1000.0,
            "x_full_step_fast": full_fast / per_physics,
            "overhead_vs_servo": per_physics / med[f"{mech}/servo"] - 1.0,
            "overhead_vs_step_fast": per_physics / med[f"{mech}/step_fast"] - 1.0,
            "repeats_physics_steps_per_s": [1 / t for t in times[key]],
        }
    return {
        "steps": steps,
        "repeats": repeats,
        "default_mechanism": DEFAULT_MECHANISM,
        "sim_step_fast_steps_per_s": 1.0 / med[f"{DEFAULT_MECHANISM}/step_fast"],
        "device": device,
        "envs": rows,
    }

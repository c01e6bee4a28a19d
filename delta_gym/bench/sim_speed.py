"""Benchmark of the PyBullet device: steps per second, where a step's time goes, and the solver's
accuracy-versus-speed trade-off.

Not a test: it measures (``delta-gym bench-sim`` prints the tables). All at 1 kHz physics,
single-threaded (the process is pinned to one core while it runs, where the OS allows). Speed, as
medians of several repeats of a few thousand steps after a warm-up, with the mechanism held still against gravity:

- ``bare``: only ``pybullet.setJointMotorControlArray(TORQUE_CONTROL)`` and ``pybullet.stepSimulation``
  (friction off), the floor that any Python wrapper is measured against;
- ``step_fast``: ``DeltaSim.step_fast`` with the default drive (saturation, viscous and Coulomb
  friction, encoders read every step, state read-out and the loop-closure check);
- ``step``: ``DeltaSim.step`` (input checks and a ``SimState`` copy on top of ``step_fast``).

A breakdown times each piece of one full step inside the loop (``perf_counter`` around each call).

Trade-off table: for each (numSolverIterations, numNonContactInnerIterations), the loop-closure error
during fast minimum-jerk reaches (``validate.closure_in_motion``), the static holding error against
``gravity_torque_truth`` (``validate.statics_check``) and bare steps/s. The row of ``SolverSettings()``
is marked as the default.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field

import numpy as np

from delta_gym.device.bullet import pb
from delta_gym.device.drive import DriveParams
from delta_gym.device.sim import DeltaSim, SolverSettings
from delta_gym.device.validation import closure_in_motion, statics_check
from delta_gym.errors import SimulationError
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.progress import ProgressHook, report

#: A pose off the symmetric home, so all three joints carry different loads (rad).
BENCH_POSE_RAD = np.array([0.2, -0.1, 0.35])

DEFAULT_SWEEP: tuple[tuple[int, int], ...] = ((5, 4), (10, 1), (10, 2), (10, 4), (20, 4), (25, 4), (30, 4), (50, 4))


@dataclass(frozen=True)
class BenchSimConfig:
    """Sizes of the benchmark; ``quick()`` is a seconds-long smoke run whose numbers mean little."""

    steps: int = 2000
    repeats: int = 5
    warmup_steps: int = 500
    breakdown_steps: int = 3000
    sweep: tuple[tuple[int, int], ...] = DEFAULT_SWEEP
    sweep_speed_steps: int = 2000
    sweep_speed_repeats: int = 3
    closure_duration_s: float = 2.0
    statics_poses: int = 8
    statics_settle_s: float = 0.4
    physics_hz: float = 1000.0

    @classmethod
    def quick(cls) -> BenchSimConfig:
        return cls(
            steps=200,
            repeats=2,
            warmup_steps=50,
            breakdown_steps=200,
            sweep=((10, 4), (20, 4)),
            sweep_speed_steps=200,
            sweep_speed_repeats=1,
            closure_duration_s=0.3,
            statics_poses=1,
            statics_settle_s=0.2,
        )


@dataclass
class SweepRow:
    iterations: int
    inner_iterations: int
    default: bool
    closure_max_mm: float | None
    closure_median_mm: float | None
    max_handle_speed_mps: float | None
    statics_max_mnm: float | None
    statics_median_mnm: float | None
    bare_steps_per_s: float
    note: str = ""


@dataclass
class BenchSimResult:
    config: dict
    cpu_affinity: list[int] | None
    load_average: list[float] | None
    speed_steps_per_s: dict[str, float] = field(default_factory=dict)
    speed_repeats_steps_per_s: dict[str, list[float]] = field(default_factory=dict)
    breakdown_us: dict[str, float] = field(default_factory=dict)
    sweep: list[SweepRow] = field(default_factory=list)


@contextmanager
def _one_core():
    """Pin this process to one CPU for the duration (restored afterwards); a no-op where unsupported."""
    if not hasattr(os, "sched_getaffinity"):
        yield None
        return
    before = os.sched_getaffinity(0)
    cpu = max(before)
    try:
        os.sched_setaffinity(0, {cpu})
    except OSError:
        yield sorted(before)
        return
    try:
        yield [cpu]
    finally:
        os.sched_setaffinity(0, before)


def _rate(loop: Callable[[int], None], steps: int, repeats: int, warmup: int, reset: Callable[[], None]) -> list[float]:
    """Steps per second of ``loop(steps)`` for each repeat, after ``reset`` and a warm-up."""
    reset()
    loop(warmup)
    rates = []
    for _ in range(repeats):
        reset()
        t0 = time.perf_counter()
        loop(steps)
        rates.append(steps / (time.perf_counter() - t0))
    return rates


def _bare_loop(sim: DeltaSim, tau: np.ndarray) -> Callable[[int], None]:
    """Only the torque command and the physics step (no read-out, no checks)."""
    cid, body, joints = sim.client_id, sim.body_id, sim.disk_joints
    forces = tau.tolist()
    torque_control, set_motors, step = pb.TORQUE_CONTROL, pb.setJointMotorControlArray, pb.stepSimulation

    def loop(n: int) -> None:
        for _ in range(n):
            set_motors(body, joints, torque_control, forces=forces, physicsClientId=cid)
            step(physicsClientId=cid)

    return loop


def bare_steps_per_s(sim: DeltaSim, steps: int, repeats: int, warmup: int) -> list[float]:
    """Bare physics steps/s of ``sim`` (holding ``BENCH_POSE_RAD`` with its gravity torque)."""
    tau = sim.gravity_torque_truth(BENCH_POSE_RAD)
    return _rate(_bare_loop(sim, tau), steps, repeats, warmup, lambda: sim.reset(BENCH_POSE_RAD))


def _breakdown(sim: DeltaSim, tau: np.ndarray, steps: int, full_us: float) -> dict[str, float]:
    """Median time (us) of each piece of one step, timed inside the loop. ``python_drive_and_glue``
    is the rest of a ``step_fast`` (saturation, friction, array handling, attribute access):
    the full step's median minus the pieces."""
    cid, body, joints = sim.client_id, sim.body_id, sim.disk_joints
    sim.reset(BENCH_POSE_RAD)
    pieces: dict[str, list[float]] = {k: [] for k in ("torque_command", "stepSimulation", "read_out", "closure_check")}
    enc: list[float] = []
    copy: list[float] = []
    clock = time.perf_counter
    for _ in range(steps):
        t0 = clock()
        pb.setJointMotorControlArray(body, joints, pb.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=cid)
        t1 = clock()
        pb.stepSimulation(physicsClientId=cid)
        t2 = clock()
        sim._read()
        t3 = clock()
        sim._check()
        t4 = clock()
        sim.encoder_alpha_rad()
        t5 = clock()
        sim.state  # noqa: B018 - the SimState copy that step() returns
        t6 = clock()
        copy.append(t6 - t5)
        for key, dt in zip(pieces, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
            pieces[key].append(dt)
        enc.append(t5 - t4)
    out = {k: 1e6 * statistics.median(v) for k, v in pieces.items()}
    out["encoder_read"] = 1e6 * statistics.median(enc)
    out["state_copy"] = 1e6 * statistics.median(copy)
    out["full_step_fast"] = full_us
    out["python_drive_and_glue"] = max(
        0.0, full_us - sum(out[k] for k in ("torque_command", "stepSimulation", "read_out", "closure_check"))
    )
    return out


def sweep_row(iterations: int, inner: int, config: BenchSimConfig, params: DeltaParams = DEFAULT_PARAMS) -> SweepRow:
    """Accuracy and speed of one solver setting (friction-free drive, as in validation)."""
    solver = SolverSettings(iterations=iterations, inner_iterations=inner)
    default = SolverSettings()
    is_default = (iterations, inner) == (default.iterations, default.inner_iterations)
    # A loose closure tolerance: cheap settings are measured, not stopped, unless they really blow up.
    sim = DeltaSim(params, DriveParams().ideal(), solver=solver, physics_hz=config.physics_hz, closure_tol_m=0.05)
    note = ""
    c_max = c_med = speed = s_max = s_med = None
    try:
        try:
            c = closure_in_motion(sim, duration_s=config.closure_duration_s)
            c_max, c_med, speed = 1e3 * c.max_closure_error_m, 1e3 * c.median_closure_error_m, c.max_handle_speed_mps
        except SimulationError as exc:
            note = f"motion: {exc}"
        try:
            s = statics_check(sim, n_poses=config.statics_poses, settle_s=config.statics_settle_s)
            s_max, s_med = 1e3 * s.max_error_nm, 1e3 * s.median_error_nm
        except SimulationError as exc:
            note = (note + "; " if note else "") + f"statics: {exc}"
        rate = statistics.median(
            bare_steps_per_s(sim, config.sweep_speed_steps, config.sweep_speed_repeats, config.warmup_steps)
        )
    finally:
        sim.close()
    return SweepRow(iterations, inner, is_default, c_max, c_med, speed, s_max, s_med, rate, note)


def run_sim_benchmark(
    config: BenchSimConfig = BenchSimConfig(),
    progress: ProgressHook | None = None,
    params: DeltaParams = DEFAULT_PARAMS,
) -> BenchSimResult:
    """Every measurement; pins the process to one core while it runs."""
    load = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    with _one_core() as cpus:
        result = BenchSimResult(asdict(config), cpus, load)
        n, rep, warm = config.steps, config.repeats, config.warmup_steps

        bare = DeltaSim(params, DriveParams().ideal(), physics_hz=config.physics_hz)
        rates = {"bare": bare_steps_per_s(bare, n, rep, warm)}
        bare.close()

        sim = DeltaSim(params, DriveParams(), physics_hz=config.physics_hz)
        tau = sim.gravity_torque_truth(BENCH_POSE_RAD)

        def fast_loop(k: int) -> None:
            for _ in range(k):
                sim.step_fast(tau)
                sim.encoder_alpha_rad()

        def step_loop(k: int) -> None:
            for _ in range(k):
                sim.step(tau)

        def reset() -> None:
            sim.reset(BENCH_POSE_RAD)

        rates["step_fast"] = _rate(fast_loop, n, rep, warm, reset)
        rates["step"] = _rate(step_loop, n, rep, warm, reset)
        result.speed_repeats_steps_per_s = rates
        result.speed_steps_per_s = {k: statistics.median(v) for k, v in rates.items()}
        full_us = 1e6 / result.speed_steps_per_s["step_fast"]
        result.breakdown_us = _breakdown(sim, tau, config.breakdown_steps, full_us)
        result.breakdown_us["bare_step"] = 1e6 / result.speed_steps_per_s["bare"]
        result.breakdown_us["state_copy_and_checks_of_step"] = max(
            0.0, 1e6 / result.speed_steps_per_s["step"] - full_us
        )
        sim.close()

        sweep = list(config.sweep)
        d = SolverSettings()
        if (d.iterations, d.inner_iterations) not in sweep:
            sweep.append((d.iterations, d.inner_iterations))
        for k, (it, inner) in enumerate(sweep):
            report(progress, f"solver sweep: iterations {it}, inner {inner}", k, len(sweep))
            result.sweep.append(sweep_row(it, inner, config, params))
        report(progress, "solver sweep", len(sweep), len(sweep))
    return result


def as_json(result: BenchSimResult) -> dict:
    return asdict(result)

"""Benchmark of the PyBullet device: steps per second of both mechanisms side by side, where a step's
time goes, the solver's accuracy-versus-speed trade-off, and a closure soak.

Not a test: it measures (``delta-gym bench-sim`` prints the tables). All at 1 kHz physics,
single-threaded (the process is pinned to one core while it runs, where the OS allows). Speed, as
medians of several repeats of a few thousand steps after a warm-up, with the mechanism held still
against gravity; the repeats of every loop are interleaved (one repeat of each in turn), so that a
busy machine slows them alike and the ratios hold. For each mechanism ("full", "reduced"):

- ``bare``: only ``pybullet.setJointMotorControlArray(TORQUE_CONTROL)`` and ``pybullet.stepSimulation``
  (friction off), the floor that any Python wrapper is measured against;
- ``step_fast``: ``DeltaSim.step_fast`` with the default drive (saturation, viscous and Coulomb
  friction, encoders read every step, state read-out and the loop-closure check);
- ``step``: ``DeltaSim.step`` (input checks and a ``SimState`` copy on top of ``step_fast``);
- ``servo``: ``ServoLoop.tick``: the device with its 1 kHz controller (encoders, estimates, FK, the
  compensator) around ``step_fast``.

Ratios are against the full tree's ``step_fast``. A breakdown times each piece of one step of the
default mechanism inside the loop (``perf_counter`` around each call).

Trade-off table: for each solver setting of a mechanism, the loop-closure error during fast
minimum-jerk reaches (``validation.closure_in_motion``), the static holding error against
``gravity_torque_truth`` (``validation.statics_check``), the 1 ms response-inertia error against
M(alpha) (``dynamics.response_check``, a few poses) and bare steps/s.

``closure_soak``: DeltaHaptic-v0 on a friction-free drive with uniform random actions for a million
physics steps, the loop-closure error of every step recorded.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field

import numpy as np

from delta_gym.checks.validation import closure_in_motion, statics_check
from delta_gym.device.bullet import pb
from delta_gym.device.description import DEFAULT_MECHANISM, MECHANISMS
from delta_gym.device.drive import DriveParams
from delta_gym.device.dynamics import response_check
from delta_gym.device.sim import DeltaSim, SolverSettings
from delta_gym.errors import SimulationError
from delta_gym.firmware.servo import ServoLoop
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import make_compensator
from delta_gym.model.workspace import random_workspace_poses
from delta_gym.progress import ProgressHook, report

#: A pose off the symmetric home, so all three joints carry different loads (rad).
BENCH_POSE_RAD = np.array([0.2, -0.1, 0.35])

#: (mechanism, iterations, inner iterations, solverResidualThreshold or None for PyBullet's default)
DEFAULT_SWEEP: tuple[tuple[str, int, int, float | None], ...] = (
    ("reduced", 1, 8, 0.0),
    ("reduced", 2, 4, 0.0),
    ("reduced", 1, 16, 0.0),
    ("reduced", 2, 8, 0.0),
    ("reduced", 2, 12, 0.0),
    ("reduced", 3, 8, 0.0),
    ("reduced", 4, 8, 0.0),
    ("reduced", 2, 16, 0.0),
    ("reduced", 5, 4, 0.0),
    ("reduced", 8, 4, 0.0),
    ("reduced", 5, 4, 1e-5),
    ("full", 10, 4, None),
    ("full", 25, 4, None),
)


@dataclass(frozen=True)
class BenchSimConfig:
    """Sizes of the benchmark; ``quick()`` is a seconds-long smoke run whose numbers mean little."""

    steps: int = 2000
    repeats: int = 5
    warmup_steps: int = 500
    breakdown_steps: int = 3000
    sweep: tuple[tuple[str, int, int, float | None], ...] = DEFAULT_SWEEP
    sweep_speed_steps: int = 2000
    sweep_speed_repeats: int = 3
    closure_duration_s: float = 2.0
    statics_poses: int = 8
    statics_settle_s: float = 0.4
    response_poses: int = 3
    physics_hz: float = 1000.0

    @classmethod
    def quick(cls) -> BenchSimConfig:
        return cls(
            steps=200,
            repeats=2,
            warmup_steps=50,
            breakdown_steps=200,
            sweep=(("reduced", 2, 16, 0.0), ("full", 25, 4, None)),
            sweep_speed_steps=200,
            sweep_speed_repeats=1,
            closure_duration_s=0.3,
            statics_poses=1,
            statics_settle_s=0.2,
            response_poses=1,
        )


@dataclass
class SweepRow:
    mechanism: str
    iterations: int
    inner_iterations: int
    residual_threshold: float | None
    default: bool
    closure_max_mm: float | None
    closure_median_mm: float | None
    max_handle_speed_mps: float | None
    statics_max_mnm: float | None
    statics_median_mnm: float | None
    response_1ms_max: float | None  # relative Frobenius error of the 1 ms response inertia
    bare_steps_per_s: float
    note: str = ""


@dataclass
class BenchSimResult:
    config: dict
    cpu_affinity: list[int] | None
    load_average: list[float] | None
    speed_steps_per_s: dict[str, float] = field(default_factory=dict)  # "mechanism/loop" -> median
    speed_repeats_steps_per_s: dict[str, list[float]] = field(default_factory=dict)
    ratio_to_full_step_fast: dict[str, float] = field(default_factory=dict)
    breakdown_us: dict[str, float] = field(default_factory=dict)
    sweep: list[SweepRow] = field(default_factory=list)
    default_mechanism: str = DEFAULT_MECHANISM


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
    return _rates({"loop": (loop, reset)}, steps, repeats, warmup)["loop"]


def _rates(
    loops: dict[str, tuple[Callable[[int], None], Callable[[], None]]], steps: int, repeats: int, warmup: int
) -> dict[str, list[float]]:
    """Steps per second of each ``(loop, reset)`` for each repeat, the repeats interleaved."""
    for loop, reset in loops.values():
        reset()
        loop(warmup)
    rates: dict[str, list[float]] = {k: [] for k in loops}
    for _ in range(repeats):
        for key, (loop, reset) in loops.items():
            reset()
            t0 = time.perf_counter()
            loop(steps)
            rates[key].append(steps / (time.perf_counter() - t0))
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
        sim.encoder_floats()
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


def sweep_row(
    mechanism: str,
    iterations: int,
    inner: int,
    threshold: float | None,
    config: BenchSimConfig,
    params: DeltaParams = DEFAULT_PARAMS,
) -> SweepRow:
    """Accuracy and speed of one solver setting (friction-free drive, as in validation)."""
    solver = SolverSettings(iterations=iterations, inner_iterations=inner, residual_threshold=threshold)
    is_default = solver == SolverSettings.for_mechanism(mechanism)
    # A loose closure tolerance: cheap settings are measured, not stopped, unless they really blow up.
    sim = DeltaSim(
        params,
        DriveParams().ideal(),
        solver=solver,
        physics_hz=config.physics_hz,
        closure_tol_m=0.05,
        mechanism=mechanism,
    )
    note = ""
    c_max = c_med = speed = s_max = s_med = resp = None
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
        poses = np.vstack([BENCH_POSE_RAD, random_workspace_poses(config.response_poses, 3, sim.params)])
        resp = max(response_check(sim, a, 1, 0.01).frobenius_error for a in poses[: config.response_poses])
        rate = statistics.median(
            bare_steps_per_s(sim, config.sweep_speed_steps, config.sweep_speed_repeats, config.warmup_steps)
        )
    finally:
        sim.close()
    return SweepRow(
        mechanism, iterations, inner, threshold, is_default, c_max, c_med, speed, s_max, s_med, resp, rate, note
    )


def _loops(sim: DeltaSim, servo: ServoLoop) -> dict[str, tuple[Callable[[int], None], Callable[[], None]]]:
    """The step_fast, step and servo loops of one device (with friction), holding BENCH_POSE_RAD."""
    tau = sim.gravity_torque_truth(BENCH_POSE_RAD).tolist()

    def fast_loop(k: int) -> None:
        for _ in range(k):
            sim.step_fast(tau)
            sim.encoder_floats()

    def step_loop(k: int) -> None:
        for _ in range(k):
            sim.step(tau)

    def servo_loop(k: int) -> None:
        for _ in range(k):
            servo.tick()

    def reset() -> None:
        sim.reset(BENCH_POSE_RAD)

    def reset_servo() -> None:
        sim.reset(BENCH_POSE_RAD)
        servo.reset()

    return {"step_fast": (fast_loop, reset), "step": (step_loop, reset), "servo": (servo_loop, reset_servo)}


def run_sim_benchmark(
    config: BenchSimConfig = BenchSimConfig(),
    progress: ProgressHook | None = None,
    params: DeltaParams = DEFAULT_PARAMS,
) -> BenchSimResult:
    """Every measurement on the device of ``params``; pins the process to one core while it runs."""
    load = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    with _one_core() as cpus:
        result = BenchSimResult(asdict(config), cpus, load)
        n, rep, warm = config.steps, config.repeats, config.warmup_steps
        loops: dict[str, tuple[Callable[[int], None], Callable[[], None]]] = {}
        sims = []
        for mech in MECHANISMS[::-1]:  # full first
            bare = DeltaSim(params, DriveParams().ideal(), physics_hz=config.physics_hz, mechanism=mech)
            tau = bare.gravity_torque_truth(BENCH_POSE_RAD)
            loops[f"{mech}/bare"] = (_bare_loop(bare, tau), lambda s=bare: s.reset(BENCH_POSE_RAD))
            sim = DeltaSim(params, DriveParams(), physics_hz=config.physics_hz, mechanism=mech)
            servo = ServoLoop(sim, make_compensator("exact", sim.params))
            loops |= {f"{mech}/{k}": v for k, v in _loops(sim, servo).items()}
            sims += [bare, sim]
        report(progress, "speed", 0, 1)
        rates = _rates(loops, n, rep, warm)
        result.speed_repeats_steps_per_s = rates
        result.speed_steps_per_s = {k: statistics.median(v) for k, v in rates.items()}
        base = result.speed_steps_per_s["full/step_fast"]
        result.ratio_to_full_step_fast = {k: v / base for k, v in result.speed_steps_per_s.items()}
        default_sim = sims[-1]
        full_us = 1e6 / result.speed_steps_per_s[f"{DEFAULT_MECHANISM}/step_fast"]
        tau = default_sim.gravity_torque_truth(BENCH_POSE_RAD)
        result.breakdown_us = _breakdown(default_sim, tau, config.breakdown_steps, full_us)
        result.breakdown_us["bare_step"] = 1e6 / result.speed_steps_per_s[f"{DEFAULT_MECHANISM}/bare"]
        result.breakdown_us["state_copy_and_checks_of_step"] = max(
            0.0, 1e6 / result.speed_steps_per_s[f"{DEFAULT_MECHANISM}/step"] - full_us
        )
        for sim in sims:
            sim.close()
        sweep = list(config.sweep)
        for k, (mech, it, inner, thr) in enumerate(sweep):
            report(progress, f"solver sweep: {mech} tree, iterations {it}, inner {inner}", k, len(sweep))
            result.sweep.append(sweep_row(mech, it, inner, thr, config, params))
        report(progress, "solver sweep", len(sweep), len(sweep))
    return result


def closure_soak(
    n_physics_steps: int = 1_000_000,
    seed: int = 0,
    mechanism: str = DEFAULT_MECHANISM,
    threshold_m: float = 1e-5,
    progress: ProgressHook | None = None,
    solver: SolverSettings | None = None,
    soft_boundary: bool = False,
) -> dict:
    """DeltaHaptic-v0 on a friction-free drive under uniform random actions (seeded) for
    ``n_physics_steps`` physics steps; the loop-closure error of every step is recorded by the
    device (``DeltaSim.closure_max_m``, ``closure_count``). Episodes end at the registered time
    limit (400 control steps) or on termination and are reset (seeds from ``seed``); simulation
    errors count as failures. ``solver`` replaces the mechanism's default settings; ``soft_boundary``
    runs the servo loop's soft boundary (``firmware.safety``), which keeps the random residual off the
    joint limits, where the largest closure errors were."""
    from delta_gym.envs.haptic_env import DeltaHapticEnv

    env = DeltaHapticEnv(drive=DriveParams().ideal(), mechanism=mechanism, solver=solver, soft_boundary=soft_boundary)
    sim = env.sim
    sim.closure_count_above_m = threshold_m
    rng = np.random.default_rng(seed)
    episode_steps = round(env.episode_s * env.control_hz)  # the registered time limit
    episodes = terminated = failures = steps = k = 0
    t0 = time.perf_counter()
    try:
        env.reset(seed=seed)
        sim.closure_max_m, sim.closure_count = 0.0, 0
        while steps < n_physics_steps:
            _, _, term, trunc, info = env.step(rng.uniform(-1.0, 1.0, 3).astype(np.float32))
            steps += env.n_substeps
            k += 1
            if term or trunc or k == episode_steps:
                k = 0
                episodes += 1
                terminated += bool(term)
                failures += "failure" in info and str(info["failure"]).startswith("simulation")
                env.reset(seed=seed + episodes)
            if progress is not None and steps % 100_000 < env.n_substeps:
                report(progress, "closure soak", steps, n_physics_steps)
    finally:
        env.close()
    settings = env.sim.solver
    return {
        "mechanism": mechanism,
        "solver": f"{settings.iterations} x {settings.inner_iterations}",
        "soft_boundary": bool(soft_boundary),
        "physics_steps": steps,
        "episodes": episodes,
        "terminated_episodes": terminated,
        "simulation_failures": failures,
        "closure_max_m": sim.closure_max_m,
        "steps_above_threshold": sim.closure_count,
        "threshold_m": threshold_m,
        "fraction_above_threshold": sim.closure_count / steps,
        "wall_s": time.perf_counter() - t0,
    }


def as_json(result: BenchSimResult) -> dict:
    return asdict(result)

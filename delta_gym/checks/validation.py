"""Validation of the simulated device against the analytic model (the paper's ADAMS check, with
PyBullet in ADAMS's place): loop closure in motion, static holding torques against the exact
gravity torque, the paper's Figs. 7-9, and the analytic-versus-simulated gap over the workspace.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.device.description import gravity_torque_truth
from delta_gym.device.sim import DeltaSim
from delta_gym.firmware.calibration import hold_pose
from delta_gym.model.kinematics import forward_kinematics, inverse_kinematics, jacobian
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import GravityCompensator
from delta_gym.model.trajectory import reaching_motion
from delta_gym.model.workspace import random_workspace_poses


def holding_torque(
    sim: DeltaSim,
    alpha: ArrayLike,
    handle_force_n: ArrayLike | None = None,
    settle_s: float = 0.6,
    average_s: float = 0.2,
) -> np.ndarray:
    """The disk torques (N m) that hold the simulated device still at ``alpha`` while the handle
    pushes on the hand with ``handle_force_n`` (the hand then pushes back with minus that force).

    A PID on the disk angles with the exact gravity torque as feed-forward settles the device; its
    mean command over the last ``average_s`` is the holding torque. With friction on, the result is
    only defined within the friction band: compare with friction off.
    """
    return holding_torque_from(sim, alpha, alpha, handle_force_n, settle_s, average_s, feed_forward=True)


def holding_torque_from(
    sim: DeltaSim,
    alpha: ArrayLike,
    start_alpha: ArrayLike,
    handle_force_n: ArrayLike | None = None,
    settle_s: float = 0.6,
    average_s: float = 0.2,
    feed_forward: bool = False,
) -> np.ndarray:
    """As ``holding_torque``, starting at rest at ``start_alpha`` and moving to ``alpha``; without
    ``feed_forward`` the PID knows nothing of gravity (``firmware.calibration.hold_pose``)."""
    alpha = np.asarray(alpha, dtype=float)
    force = np.zeros(3) if handle_force_n is None else np.asarray(handle_force_n, dtype=float)
    feed = sim.gravity_torque_truth(alpha) + jacobian(alpha, sim.params).T @ force if feed_forward else None
    push = (lambda: sim.apply_handle_force(-force)) if force.any() else None
    return hold_pose(sim, alpha, start_alpha, settle_s, average_s, feed, push)


@dataclass
class ClosureResult:
    max_closure_error_m: float
    median_closure_error_m: float
    max_handle_speed_mps: float
    duration_s: float


def closure_in_motion(
    sim: DeltaSim, seed: int = 0, duration_s: float = 4.0, amplitude_m=(0.05, 0.10), reach_time_s=(0.25, 0.4)
) -> ClosureResult:
    """Drive the device along fast minimum-jerk reaches (PD on the IK of the path plus the exact
    gravity torque) and record the distance between the simulated handle and the FK of the
    simulated disk angles at every step."""
    rng = np.random.default_rng(seed)
    home = forward_kinematics(np.zeros(3), sim.params)
    path = reaching_motion(rng, home, duration_s, sim.params, amplitude_m, reach_time_s, pause_s=(0.05, 0.15))
    n = round(duration_s / sim.dt_s)
    t = np.arange(1, n + 1) * sim.dt_s
    pos, vel, _ = path.sample_many(t)
    alpha_ref = inverse_kinematics(pos, sim.params)
    jac = jacobian(alpha_ref, sim.params)
    alpha_dot_ref = np.linalg.solve(jac, vel[..., None])[..., 0]
    sim.reset(alpha_ref[0])
    errs = np.empty(n)
    speeds = np.empty(n)
    kp, kd = 60.0, 1.5
    for k in range(n):
        a = sim.alpha_rad
        tau = sim.gravity_torque_truth(a) + kp * (alpha_ref[k] - a) + kd * (alpha_dot_ref[k] - sim.alpha_dot_radps)
        sim.step_fast(tau)
        errs[k] = sim.closure_error_m()
        speeds[k] = np.linalg.norm(sim.handle_vel_mps)
    return ClosureResult(float(errs.max()), float(np.median(errs)), float(speeds.max()), duration_s)


@dataclass
class StaticsResult:
    n_poses: int
    max_error_nm: float
    median_error_nm: float
    max_truth_vs_analytic_nm: float


def statics_check(sim: DeltaSim, n_poses: int = 50, seed: int = 1, settle_s: float = 0.6) -> StaticsResult:
    """Holding torque of the simulation against ``gravity_torque_truth`` at random poses."""
    poses = random_workspace_poses(n_poses, seed, sim.params)
    comp = GravityCompensator(sim.params)
    errs, gaps = [], []
    for a in poses:
        truth = sim.gravity_torque_truth(a)
        errs.append(np.abs(holding_torque(sim, a, settle_s=settle_s) - truth).max())
        gaps.append(np.abs(comp.torque(a) - truth).max())
    return StaticsResult(n_poses, float(np.max(errs)), float(np.median(errs)), float(np.max(gaps)))


@dataclass
class PaperComparison:
    """Figs. 7-9: analytic compensator against simulated holding torques (N m)."""

    alpha_deg: list[float]
    forces_n: list[float]
    analytic_nm: list[list[list[float]]]  # [force][angle][joint]
    simulated_nm: list[list[list[float]]]
    max_diff_per_joint_nm: dict[str, list[float]] = field(default_factory=dict)  # force -> per joint


def paper_comparison(
    sim: DeltaSim, alpha_deg: ArrayLike = tuple(range(11)), forces_n: ArrayLike = (0.0, 3.0, 5.0)
) -> PaperComparison:
    """alpha_1 = alpha_2 = alpha_3 over ``alpha_deg``, the handle pushing on the hand with F along
    +Z: the paper's compensator (eq. 19) against the torque that holds the simulated device."""
    comp = GravityCompensator(sim.params)
    angles = np.asarray(alpha_deg, dtype=float)
    ana, simu, diffs = [], [], {}
    for f in forces_n:
        force = np.array([0.0, 0.0, float(f)])
        a_rows, s_rows = [], []
        for deg in angles:
            alpha = np.deg2rad([deg, deg, deg])
            a_rows.append(comp.torque(alpha, force).tolist())
            s_rows.append(holding_torque(sim, alpha, force).tolist())
        ana.append(a_rows)
        simu.append(s_rows)
        diffs[f"{float(f):g}"] = np.abs(np.array(a_rows) - np.array(s_rows)).max(axis=0).tolist()
    return PaperComparison(angles.tolist(), [float(f) for f in forces_n], ana, simu, diffs)


def workspace_gap(
    sim: DeltaSim | None, n_sim: int = 100, n_model: int = 20000, seed: int = 2, params: DeltaParams = DEFAULT_PARAMS
) -> dict[str, np.ndarray]:
    """Analytic compensator minus exact gravity torque over the workspace (N m, per joint): densely
    from the model, and at ``n_sim`` poses from simulated holding (skipped if ``sim`` is None)."""
    comp = GravityCompensator(params)
    poses = random_workspace_poses(n_model, seed, params)
    out = {"model_poses": poses, "model_gap_nm": comp.torque(poses) - gravity_torque_truth(poses, params)}
    if sim is not None:
        sp = poses[:n_sim]
        held = np.array([holding_torque(sim, a) for a in sp])
        out["sim_poses"] = sp
        out["sim_gap_nm"] = comp.torque(sp) - held
    return out

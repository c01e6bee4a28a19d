"""Calibration of the compensator's lumped masses from static holding data, as on a real device.

The paper's model is linear in its three lumped parameters (disk moment m_disk r, upper mass,
lower mass): T = Y(alpha) theta (``GravityCompensator.regressor``). A user holds the device still at
a set of poses, records the motor torques, and solves the least-squares problem for theta. On a
device with Coulomb friction a held torque lies anywhere inside the friction band, so each pose is
approached once from below and once from above and the two holding torques are averaged: the
friction cancels to first order. The procedure runs on any ``firmware.protocol.BenchDevice``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.errors import DeltaInputError
from delta_gym.firmware.protocol import BenchDevice
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import GravityCompensator, LumpedMasses, write_calibration_file
from delta_gym.model.workspace import random_workspace_poses
from delta_gym.progress import ProgressHook, report

#: Seed of the calibration poses (distinct from training and benchmark seeds).
CALIBRATION_SEED = 777
#: Gains of the holding controller (PID on the disk angles).
HOLD_KP_NM_PER_RAD = 20.0
HOLD_KD_NMS_PER_RAD = 0.3
HOLD_KI_NM_PER_RAD_S = 300.0


def hold_pose(
    device: BenchDevice,
    alpha: ArrayLike,
    start_alpha: ArrayLike,
    settle_s: float = 0.6,
    average_s: float = 0.2,
    feed_nm: np.ndarray | None = None,
    before_tick: Callable[[], None] | None = None,
) -> np.ndarray:
    """The mean command (N m) over the last ``average_s`` of a PID on the disk angles that moves the
    device from rest at ``start_alpha`` to ``alpha`` and holds it there, given ``settle_s`` to settle.

    ``feed_nm`` is fed forward (None: nothing, a PID that knows nothing of gravity, as a user
    calibrating a device has); ``before_tick`` runs before every tick (a hand pushing on a simulated
    handle, say)."""
    alpha = np.asarray(alpha, dtype=float)
    device.reset(np.asarray(start_alpha, dtype=float))
    feed = np.zeros(3) if feed_nm is None else feed_nm
    integral = np.zeros(3)
    dt = device.dt_s
    n_settle, n_avg = round(settle_s / dt), round(average_s / dt)
    total = np.zeros(3)
    for k in range(n_settle + n_avg):
        err = alpha - device.alpha_rad
        integral += err * dt
        damping = HOLD_KD_NMS_PER_RAD * device.alpha_dot_radps
        tau = feed + HOLD_KP_NM_PER_RAD * err - damping + HOLD_KI_NM_PER_RAD_S * integral
        if before_tick is not None:
            before_tick()
        device.command_torques(tau)
        device.advance()
        if k >= n_settle:
            total += tau
    return total / n_avg


@dataclass
class CalibrationResult:
    masses: LumpedMasses
    n_poses: int
    residual_rms_nm: float
    paper_masses: LumpedMasses
    exact_masses: LumpedMasses

    def write(self, path: str | Path) -> Path:
        """Write the calibration file that ``compensator="calibrated"`` reads."""
        return write_calibration_file(
            path,
            self.masses,
            n_poses=self.n_poses,
            residual_rms_nm=self.residual_rms_nm,
            paper_masses=self.paper_masses,
            exact_masses=self.exact_masses,
        )


def fit_lumped_masses(
    alpha: ArrayLike, torque_nm: ArrayLike, params: DeltaParams = DEFAULT_PARAMS
) -> tuple[LumpedMasses, float]:
    """Least-squares lumped masses from holding torques (N m, (n, 3)) at poses alpha (rad, (n, 3)).

    Returns the masses and the RMS residual (N m)."""
    alpha = np.asarray(alpha, dtype=float)
    tau = np.asarray(torque_nm, dtype=float)
    if alpha.shape != tau.shape or alpha.ndim != 2 or alpha.shape[1] != 3:
        raise DeltaInputError(f"alpha and torque_nm must both have shape (n, 3), got {alpha.shape} and {tau.shape}")
    if len(alpha) < 2:
        raise DeltaInputError("calibration needs at least two poses (three parameters, three torques each)")
    y = GravityCompensator(params).regressor(alpha).reshape(-1, 3)
    theta, *_ = np.linalg.lstsq(y, tau.reshape(-1), rcond=None)
    resid = y @ theta - tau.reshape(-1)
    return LumpedMasses(*map(float, theta)), float(np.sqrt(np.mean(resid**2)))


def record_holding_data(
    device: BenchDevice,
    n_poses: int = 40,
    seed: int = CALIBRATION_SEED,
    offset_rad: float = 0.02,
    settle_s: float = 1.2,
    progress: ProgressHook | None = None,
):
    """Holding torques at ``n_poses`` random workspace poses, each the mean of an approach from
    below and one from above (``offset_rad`` away), by a PID that knows nothing of gravity and is
    given ``settle_s`` to settle. Returns (alpha (n, 3), torque (n, 3))."""
    poses = random_workspace_poses(n_poses, seed, device.params)
    torques = []
    for k, a in enumerate(poses):
        report(progress, "calibrating", k, len(poses))
        below = hold_pose(device, a, a - offset_rad, settle_s=settle_s, average_s=0.3)
        above = hold_pose(device, a, a + offset_rad, settle_s=settle_s, average_s=0.3)
        torques.append(0.5 * (below + above))
    report(progress, "calibrating", len(poses), len(poses))
    return poses, np.array(torques)


def calibrate(
    device: BenchDevice,
    n_poses: int = 40,
    seed: int = CALIBRATION_SEED,
    progress: ProgressHook | None = None,
) -> CalibrationResult:
    """Record holding data on ``device`` (e.g. the nominal simulated device, friction on) and fit."""
    alpha, tau = record_holding_data(device, n_poses, seed, progress=progress)
    params = device.params
    masses, rms = fit_lumped_masses(alpha, tau, params)
    return CalibrationResult(masses, n_poses, rms, LumpedMasses.from_params(params), LumpedMasses.exact_split(params))

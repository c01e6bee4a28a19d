"""Calibration of the compensator's lumped masses from static holding data, as on a real device.

The paper's model is linear in its three lumped parameters (disk moment m_disk r, upper mass,
lower mass): T = Y(alpha) theta (``GravityCompensator.regressor``). A user holds the device still at
a set of poses, records the motor torques, and solves the least-squares problem for theta. On a
device with Coulomb friction a held torque lies anywhere inside the friction band, so each pose is
approached once from below and once from above and the two holding torques are averaged: the
friction cancels to first order.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.device.sim import DeltaSim
from delta_gym.device.validation import holding_torque_from, random_workspace_poses
from delta_gym.errors import DeltaInputError
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import GravityCompensator, LumpedMasses, write_calibration_file
from delta_gym.progress import ProgressHook, report

#: Seed of the calibration poses (distinct from training and benchmark seeds).
CALIBRATION_SEED = 777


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
    sim,
    n_poses: int = 40,
    seed: int = CALIBRATION_SEED,
    offset_rad: float = 0.02,
    settle_s: float = 1.2,
    progress: ProgressHook | None = None,
):
    """Holding torques at ``n_poses`` random workspace poses, each the mean of an approach from
    below and one from above (``offset_rad`` away), by a PID that knows nothing of gravity and is
    given ``settle_s`` to settle. Returns (alpha (n, 3), torque (n, 3))."""
    poses = random_workspace_poses(n_poses, seed, sim.params)
    torques = []
    for k, a in enumerate(poses):
        report(progress, "calibrating", k, len(poses))
        below = holding_torque_from(sim, a, a - offset_rad, settle_s=settle_s, average_s=0.3)
        above = holding_torque_from(sim, a, a + offset_rad, settle_s=settle_s, average_s=0.3)
        torques.append(0.5 * (below + above))
    report(progress, "calibrating", len(poses), len(poses))
    return poses, np.array(torques)


def calibrate(
    sim: DeltaSim | None = None,
    n_poses: int = 40,
    seed: int = CALIBRATION_SEED,
    progress: ProgressHook | None = None,
) -> CalibrationResult:
    """Record holding data on ``sim`` (default: the nominal simulated device, friction on) and fit."""
    own = sim is None
    sim = sim or DeltaSim()
    alpha, tau = record_holding_data(sim, n_poses, seed, progress=progress)
    masses, rms = fit_lumped_masses(alpha, tau, sim.params)
    if own:
        sim.close()
    return CalibrationResult(
        masses, n_poses, rms, LumpedMasses.from_params(sim.params), LumpedMasses.exact_split(sim.params)
    )

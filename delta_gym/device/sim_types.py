"""State record of ``DeltaSim``: one step's state. (The solver's settings, ``SolverSettings``, live in
``delta_gym.device.solver``; ``delta_gym.device.sim`` exports both.)"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SimState:
    """What one physics step leaves behind (SI units, base frame)."""

    time_s: float
    alpha_rad: np.ndarray  # true disk angles
    alpha_dot_radps: np.ndarray
    encoder_alpha_rad: np.ndarray  # what the encoders report
    handle_pos_m: np.ndarray
    handle_vel_mps: np.ndarray
    joint_torque_nm: np.ndarray  # torque the drive delivered at the disks after saturation (excl. friction)
    saturated: np.ndarray  # per joint: the command was clipped

"""Settings and state records of ``DeltaSim``: the constraint solver's settings and one step's state."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from delta_gym.errors import check_int, check_number, check_positive


@dataclass(frozen=True)
class SolverSettings:
    """PyBullet constraint-solver settings; the trade-off of accuracy against speed is measured by
    ``delta-gym bench-sim``. ``erp`` is the global error reduction of the point-to-point closures,
    ``gear_erp`` that of the parallelogram gears. The defaults are the cheapest measured setting
    that keeps the loop-closure error under 0.01 mm with margin during 4 s of fast reaches at up to
    0.7 m/s (max 0.004 mm at 25 iterations with 4 inner; 0.010 mm at 20, 0.034 mm at 10)."""

    iterations: int = 25
    inner_iterations: int = 4
    erp: float = 0.8
    closure_max_force_n: float = 1e5
    gear_erp: float = 0.8

    def __post_init__(self) -> None:
        check_int(self.iterations, "SolverSettings.iterations", 1, 10_000)
        check_int(self.inner_iterations, "SolverSettings.inner_iterations", 1, 1_000)
        check_number(self.erp, "SolverSettings.erp", 0.0, 1.0, low_open=True)
        check_positive(self.closure_max_force_n, "SolverSettings.closure_max_force_n")
        check_number(self.gear_erp, "SolverSettings.gear_erp", 0.0, 1.0, low_open=True)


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

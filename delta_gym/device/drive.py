"""The capstan cable drive and encoders: motor torque limits, friction, rotor inertia, compliance.

Each half disk (radius R, the capstan drum) is driven by a DC motor whose pulley of radius
``pulley_radius_m`` winds the cable: the ratio is N = R / r_pulley. Commands are joint torques at
the disk (N m); the drive converts them to motor torque (tau / N), saturates them at the motor's
limit, and adds friction. Defaults describe a Maxon RE 35 class motor (90 W graphite-brush DC motor
with a 500-count HEDL 5540 encoder), rounded from maxon's catalogue: rotor inertia 65 g cm^2,
continuous torque about 0.1 N m, no-load current about 0.13 A at a torque constant of about
0.03 N m/A, i.e. about 4 mN m of motor friction. A 10 mm pulley on the 120 mm disk gives N = 12,
within the 10-20 of delta-class haptic devices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from delta_gym.errors import DeltaInputError, check_int, check_nonnegative, check_positive


@dataclass(frozen=True)
class DriveParams:
    """Capstan drive, motor and encoder of one joint (all three joints share them).

    ``*_coulomb_nm`` are friction torques at their own shaft (motor or disk bearing, N m),
    ``*_viscous_nms`` viscous coefficients (N m s/rad); ``cable_stiffness_nm_per_rad`` is the
    torsional stiffness of the cable loop seen at the disk (None: a rigid cable).
    ``motor_torque_limit_nm`` is the motor's peak torque that the amplifier's current limit allows.
    """

    disk_radius_m: float = 0.120
    pulley_radius_m: float = 0.010
    rotor_inertia_kgm2: float = 6.5e-6
    motor_torque_limit_nm: float = 0.15
    motor_coulomb_nm: float = 4.0e-3
    motor_viscous_nms: float = 5.0e-6
    bearing_coulomb_nm: float = 5.0e-3
    bearing_viscous_nms: float = 2.0e-4
    cable_stiffness_nm_per_rad: float | None = None
    cable_damping_nms: float = 0.05
    encoder_counts_per_rev: int = 2000  # 500 CPT, quadrature x4
    friction: bool = True

    def __post_init__(self) -> None:
        for name in ("disk_radius_m", "pulley_radius_m", "motor_torque_limit_nm"):
            check_positive(getattr(self, name), f"DriveParams.{name}")
        for name in (
            "rotor_inertia_kgm2",
            "motor_coulomb_nm",
            "motor_viscous_nms",
            "bearing_coulomb_nm",
            "bearing_viscous_nms",
            "cable_damping_nms",
        ):
            check_nonnegative(getattr(self, name), f"DriveParams.{name}")
        if self.cable_stiffness_nm_per_rad is not None:
            check_positive(self.cable_stiffness_nm_per_rad, "DriveParams.cable_stiffness_nm_per_rad (or None)")
        check_int(self.encoder_counts_per_rev, "DriveParams.encoder_counts_per_rev", 1)
        if not isinstance(self.friction, bool | np.bool_):
            raise DeltaInputError(f"DriveParams.friction must be True or False, got {self.friction!r}")

    @property
    def ratio(self) -> float:
        """Capstan ratio N: disk turns 1/N for each motor turn."""
        return self.disk_radius_m / self.pulley_radius_m

    @property
    def joint_torque_limit_nm(self) -> float:
        """Largest joint torque the drive can give at the disk (N m)."""
        return self.motor_torque_limit_nm * self.ratio

    @property
    def reflected_inertia_kgm2(self) -> float:
        """Rotor inertia seen at the disk, N^2 J_rotor (kg m^2)."""
        return self.ratio**2 * self.rotor_inertia_kgm2

    @property
    def joint_coulomb_nm(self) -> float:
        """Coulomb friction seen at the disk: motor (times N) plus bearing (N m); 0 if friction off."""
        return (self.ratio * self.motor_coulomb_nm + self.bearing_coulomb_nm) if self.friction else 0.0

    @property
    def joint_viscous_nms(self) -> float:
        """Viscous friction seen at the disk (N m s/rad); 0 if friction off."""
        return (self.ratio**2 * self.motor_viscous_nms + self.bearing_viscous_nms) if self.friction else 0.0

    @property
    def joint_resolution_rad(self) -> float:
        """Encoder resolution at the disk (rad per count)."""
        return 2 * math.pi / (self.encoder_counts_per_rev * self.ratio)

    def ideal(self) -> DriveParams:
        """The same drive without friction or compliance (for comparison with the analytic model)."""
        return replace(self, friction=False, cable_stiffness_nm_per_rad=None)

    def replace(self, **changes) -> DriveParams:
        """A copy with some fields changed (validated again); unknown names raise DeltaInputError."""
        unknown = sorted(set(changes) - {f.name for f in fields(self)})
        if unknown:
            raise DeltaInputError(f"DriveParams has no field {', '.join(unknown)}")
        return replace(self, **changes)


class Encoders:
    """Quadrature encoders on the motor shafts, homed so that count 0 is alpha = 0.

    Reports the disk angle that a controller would compute, floor(N alpha / res) * res / N.
    """

    def __init__(self, drive: DriveParams) -> None:
        self.res = drive.joint_resolution_rad

    def read(self, motor_side_angle_rad: np.ndarray) -> np.ndarray:
        """Quantised disk angles (rad) from the true motor-side angles expressed at the disk."""
        return np.floor(motor_side_angle_rad / self.res) * self.res


class CableRotor:
    """The motor rotor as its own degree of freedom behind a compliant cable (optional).

    State: the rotor angle and velocity expressed at the disk (theta = motor angle / N). The cable
    transmits k (theta - alpha) + c (theta_dot - alpha_dot) to the disk. The rotor is advanced
    implicitly in the spring (stable for any stiffness at 1 kHz), with stick-slip Coulomb friction.
    """

    def __init__(self, drive: DriveParams) -> None:
        assert drive.cable_stiffness_nm_per_rad is not None
        self.k = drive.cable_stiffness_nm_per_rad
        self.c = drive.cable_damping_nms
        self.inertia = drive.reflected_inertia_kgm2
        self.coulomb = drive.ratio * drive.motor_coulomb_nm if drive.friction else 0.0
        self.viscous = drive.ratio**2 * drive.motor_viscous_nms if drive.friction else 0.0
        self.theta = np.zeros(3)
        self.omega = np.zeros(3)

    def reset(self, alpha: np.ndarray, alpha_dot: np.ndarray) -> None:
        self.theta = np.array(alpha, dtype=float)
        self.omega = np.array(alpha_dot, dtype=float)

    def cable_torque(self, alpha: np.ndarray, alpha_dot: np.ndarray) -> np.ndarray:
        """Torque the cable applies to the disks now (N m)."""
        return self.k * (self.theta - alpha) + self.c * (self.omega - alpha_dot)

    def step(self, motor_torque_at_disk: np.ndarray, alpha: np.ndarray, alpha_dot: np.ndarray, dt_s: float) -> None:
        """Advance the rotor by dt with the disk held at (alpha, alpha_dot) over the step."""
        j, k, c = self.inertia, self.k, self.c
        # Implicit Euler in the cable spring and damper: solve for the new velocity.
        rhs = j * self.omega + dt_s * (motor_torque_at_disk - k * (self.theta - alpha) + c * alpha_dot)
        denom = j + dt_s * (c + self.viscous) + dt_s**2 * k
        omega_free = rhs / denom
        # Coulomb friction: stop the rotor if the friction impulse can, else oppose the motion.
        fric = self.coulomb * dt_s / denom
        self.omega = np.where(np.abs(omega_free) <= fric, 0.0, omega_free - np.sign(omega_free) * fric)
        self.theta = self.theta + dt_s * self.omega

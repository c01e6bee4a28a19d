"""Geometry and masses of the delta device (paper Section 4 and Table 2), in SI units."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from delta_gym.errors import DeltaInputError, check_nonnegative, check_number, check_positive

#: Largest cond(J) accepted at the home pose alpha = 0 (the paper's device: 1.19). The envs end an
#: episode at cond(J) = 10 (``delta_gym.envs.reward.MAX_CONDITION``).
MAX_HOME_CONDITION = 10.0

#: Limb frame rotations about X (paper eq. 1), rad.
LIMB_ANGLES_RAD = np.deg2rad([0.0, 120.0, 240.0])


def limb_rotations() -> np.ndarray:
    """R(phi_i) of paper eq. (1), shape (3, 3, 3): limb i's frame in the base frame."""
    c, s = np.cos(LIMB_ANGLES_RAD), np.sin(LIMB_ANGLES_RAD)
    rot = np.zeros((3, 3, 3))
    rot[:, 0, 0] = 1.0
    rot[:, 1, 1], rot[:, 1, 2] = c, -s
    rot[:, 2, 1], rot[:, 2, 2] = s, c
    return rot


@dataclass(frozen=True)
class DeltaParams:
    """Immutable description of a cable-driven delta; defaults are the paper's device.

    Lengths in m, masses in kg, angles in rad, gravity in m/s^2. ``disk_centroid_m`` (the paper's r)
    defaults to the centroid of a homogeneous half disk, 4R/(3 pi). ``parallelogram_width_m`` (the
    length of the short links) is not in the paper's kinematics; it only places the bars in the
    simulation. ``alpha_min_rad``/``alpha_max_rad`` are the joint limits used by the workspace
    sweep: the paper gives none. [-45, 90] deg keeps 135 deg of travel on the half disk's 180 deg
    cable arc (the cable's two anchors need some wrap left at each end) and stays clear of the
    inverse singularity v_i . w_i = 0 that the symmetric poses meet at -56 and +102 deg.
    """

    disk_radius_m: float = 0.120  # R = |AB|
    base_radius_m: float = 0.140  # a = |OA|
    bar_length_m: float = 0.255  # l
    platform_radius_m: float = 0.065  # b = |CP|
    disk_mass_kg: float = 0.255
    long_link_mass_kg: float = 0.0338
    short_link_mass_kg: float = 0.0085
    platform_mass_kg: float = 0.7688
    gravity_mps2: float = 9.81
    disk_centroid_m: float | None = None
    parallelogram_width_m: float = 0.040
    alpha_min_rad: float = math.radians(-45.0)
    alpha_max_rad: float = math.radians(90.0)
    _r: float = field(init=False, repr=False, compare=False, default=0.0)

    def __post_init__(self) -> None:
        for name in ("disk_radius_m", "base_radius_m", "bar_length_m", "parallelogram_width_m"):
            check_positive(getattr(self, name), f"DeltaParams.{name}")
        for name in (
            "platform_radius_m",
            "disk_mass_kg",
            "long_link_mass_kg",
            "short_link_mass_kg",
            "platform_mass_kg",
            "gravity_mps2",
        ):
            check_nonnegative(getattr(self, name), f"DeltaParams.{name}")
        if self.disk_centroid_m is None:
            r = 4.0 * self.disk_radius_m / (3.0 * math.pi)
        else:
            r = check_number(self.disk_centroid_m, "DeltaParams.disk_centroid_m", 0.0, self.disk_radius_m)
        object.__setattr__(self, "_r", float(r))
        lo = check_number(self.alpha_min_rad, "DeltaParams.alpha_min_rad", -math.pi, 0.0, low_open=True, high_open=True)
        hi = check_number(self.alpha_max_rad, "DeltaParams.alpha_max_rad", 0.0, math.pi, low_open=True, high_open=True)
        if hi - lo > math.pi:
            raise DeltaInputError(
                f"DeltaParams joint travel alpha_max_rad - alpha_min_rad = {hi - lo:.4f} rad exceeds pi: the "
                "half disk's cable arc spans 180 deg"
            )
        rho = self.base_radius_m - self.platform_radius_m + self.disk_radius_m
        if not rho > 0:
            raise DeltaInputError(
                f"DeltaParams: a - b + R = base_radius_m - platform_radius_m + disk_radius_m must be > 0 (the "
                f"elbows B'_i of the home pose would meet on the X axis or cross it), got {rho:.4f} m"
            )
        if self.bar_length_m <= rho:
            raise DeltaInputError(
                f"the parallelogram cannot reach: bar_length_m = {self.bar_length_m} must exceed "
                f"a - b + R = {rho:.4f} m for the handle to exist at the home pose alpha = 0"
            )
        cond = self.home_condition
        if not cond <= MAX_HOME_CONDITION:
            raise DeltaInputError(
                f"DeltaParams: the home pose alpha = 0 is nearly singular (cond(J) = {cond:.1f}, allowed <= "
                f"{MAX_HOME_CONDITION:g}; handle at x = {1e3 * self.home_x_m:.1f} mm): bar_length_m = "
                f"{self.bar_length_m} against a - b + R = {rho:.4f} m; the usable range is "
                f"{rho * math.sqrt(1 + 1 / (2 * MAX_HOME_CONDITION**2)):.4f} < l < "
                f"{rho * math.sqrt(1 + MAX_HOME_CONDITION**2 / 2):.4f} m"
            )

    @property
    def home_x_m(self) -> float:
        """x of the handle at the home pose alpha = 0, sqrt(l^2 - (a - b + R)^2) (m)."""
        rho = self.base_radius_m - self.platform_radius_m + self.disk_radius_m
        return math.sqrt(self.bar_length_m**2 - rho**2)

    @property
    def home_condition(self) -> float:
        """cond(J) at the home pose, in closed form: V's singular values there are sqrt(3) x and
        sqrt(3/2) (a - b + R) (twice), and diag(v_i . w_i) = R x is a multiple of the identity."""
        rho = self.base_radius_m - self.platform_radius_m + self.disk_radius_m
        ratio = math.sqrt(2.0) * self.home_x_m / rho
        return max(ratio, 1.0 / ratio) if ratio > 0 else math.inf

    @property
    def r_m(self) -> float:
        """Distance |AE| from the disk pivot to the half disk's centroid (m)."""
        return self._r

    @property
    def parallelogram_mass_kg(self) -> float:
        """m_para: two long and two short links of one limb (kg)."""
        return 2.0 * (self.long_link_mass_kg + self.short_link_mass_kg)

    @property
    def total_mass_kg(self) -> float:
        """Mass of every moving part of the device (kg)."""
        return 3.0 * (self.disk_mass_kg + self.parallelogram_mass_kg) + self.platform_mass_kg

    def replace(self, **changes: float) -> DeltaParams:
        """A copy with some fields changed (validated again); unknown names raise DeltaInputError."""
        unknown = sorted(set(changes) - {f.name for f in fields(self) if f.init})
        if unknown:
            raise DeltaInputError(f"DeltaParams has no field {', '.join(unknown)}")
        return replace(self, **changes)


DEFAULT_PARAMS = DeltaParams()

"""A soft virtual boundary near the joint limits: what a real device's firmware does to keep an
exploring controller, or an operator, from driving the mechanism into its stops.

Inside the joint limits by ``margin_rad`` each joint meets a one-sided spring-damper on the encoder
angle, ``-k (alpha - edge) - b alpha_dot`` while past the edge, and nothing elsewhere. Within the
joint limits the usable workspace of this device keeps cond(J) below 4.5 (``delta-gym workspace``),
so the boundary near the limits also keeps the mechanism away from its singular poses, which lie
beyond them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from delta_gym.errors import DeltaInputError
from delta_gym.model.params import DeltaParams


@dataclass(frozen=True)
class SoftBoundary:
    """Joint-space virtual walls ``margin_rad`` inside the joint limits (module docstring)."""

    margin_rad: float = math.radians(6.0)
    stiffness_nm_per_rad: float = 10.0
    damping_nms_per_rad: float = 0.1

    def __post_init__(self) -> None:
        for name in ("margin_rad", "stiffness_nm_per_rad", "damping_nms_per_rad"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise DeltaInputError(f"SoftBoundary.{name} must be finite and >= 0, got {value!r}")

    def torque(self, alpha_rad: np.ndarray, alpha_dot_radps: np.ndarray, params: DeltaParams) -> np.ndarray:
        """The boundary's torque (N m, (3,)) at the encoder angles and speed estimate."""
        lo = params.alpha_min_rad + self.margin_rad
        hi = params.alpha_max_rad - self.margin_rad
        below = np.minimum(alpha_rad - lo, 0.0)  # negative past the lower edge
        above = np.maximum(alpha_rad - hi, 0.0)  # positive past the upper edge
        past = below + above
        inside = past == 0.0
        moving_out = np.where(past > 0, np.maximum(alpha_dot_radps, 0.0), np.minimum(alpha_dot_radps, 0.0))
        tau = -self.stiffness_nm_per_rad * past - self.damping_nms_per_rad * moving_out
        return np.where(inside, 0.0, tau)

"""A soft virtual boundary near the joint limits: what a real device's firmware does to keep an
exploring controller, or a released handle, from driving the mechanism into its stops.

Each joint has a static edge ``margin_rad`` inside its limits and a moving one: while the joint runs
towards a limit at speed v, its edge moves in by the stopping distance v^2 / (2 a), with ``a`` the
deceleration the drive can count on (``brake_accel_radps2``). Past its edge a joint is taken from the
residual (the control-rate action and the 1 kHz law) and given a one-sided spring-damper instead,

    tau = -k (alpha - edge) - b alpha_dot   (only while moving out, or past the static edge),

on top of the static compensator. A boundary at a fixed angle cannot do this: a full-scale residual
with no hand on the handle reaches the edge at about 12 rad/s and needs some 24 deg to stop at the
drive's 1.8 N m. Within the joint limits the usable workspace of this device keeps cond(J) below 4.5
(``delta-gym workspace``), so the boundary also keeps the mechanism away from its singular poses,
which lie beyond them. ``torque_floats`` is the servo loop's path; ``torque`` its array form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from delta_gym.errors import DeltaInputError
from delta_gym.model.config import as_option
from delta_gym.model.params import DeltaParams


@dataclass(frozen=True)
class SoftBoundary:
    """Joint-space virtual walls inside the joint limits whose edges move in with the stopping
    distance (module docstring). The deceleration counted on, 25 rad/s^2, is well inside what 1.8 N m
    gives the nominal device at its heaviest pose (reduced inertia up to ~0.0105 kg m^2); a 100 rad/s^2
    edge left 8 of 16 full-scale runaway residuals to hit the limits (README, "The soft boundary")."""

    margin_rad: float = math.radians(3.0)
    brake_accel_radps2: float = 25.0
    stiffness_nm_per_rad: float = 20.0
    damping_nms_per_rad: float = 0.3

    def __post_init__(self) -> None:
        for name in ("margin_rad", "brake_accel_radps2", "stiffness_nm_per_rad", "damping_nms_per_rad"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise DeltaInputError(f"SoftBoundary.{name} must be finite and >= 0, got {value!r}")
        if not self.brake_accel_radps2 > 0:
            raise DeltaInputError("SoftBoundary.brake_accel_radps2 must be positive")

    def joint_torque(self, alpha: float, alpha_dot: float, lo: float, hi: float) -> float | None:
        """The boundary's torque on one joint (N m), or None where the joint is inside its edges."""
        stop = alpha_dot * alpha_dot / (2.0 * self.brake_accel_radps2)
        k, b = self.stiffness_nm_per_rad, self.damping_nms_per_rad
        edge_hi, edge_lo = hi - self.margin_rad, lo + self.margin_rad
        if alpha_dot > 0.0 and alpha > edge_hi - stop:
            return -k * max(0.0, alpha - edge_hi) - b * alpha_dot
        if alpha_dot < 0.0 and alpha < edge_lo + stop:
            return -k * min(0.0, alpha - edge_lo) - b * alpha_dot
        if alpha > edge_hi:
            return -k * (alpha - edge_hi)
        if alpha < edge_lo:
            return -k * (alpha - edge_lo)
        return None

    def torque_floats(self, alpha, alpha_dot, params: DeltaParams) -> tuple[float | None, float | None, float | None]:
        """``joint_torque`` of the three joints (three floats or None each)."""
        lo, hi = params.alpha_min_rad, params.alpha_max_rad
        jt = self.joint_torque
        return (
            jt(alpha[0], alpha_dot[0], lo, hi),
            jt(alpha[1], alpha_dot[1], lo, hi),
            jt(alpha[2], alpha_dot[2], lo, hi),
        )

    def torque(self, alpha_rad: np.ndarray, alpha_dot_radps: np.ndarray, params: DeltaParams) -> np.ndarray:
        """The boundary's torque (N m, (3,)), zero where a joint is inside its edges."""
        out = self.torque_floats([float(v) for v in alpha_rad], [float(v) for v in alpha_dot_radps], params)
        return np.array([0.0 if t is None else t for t in out])


def as_boundary(spec) -> SoftBoundary | None:
    """A ``SoftBoundary`` from True (the defaults), False/None (none), a dict of fields or a boundary."""
    return as_option(spec, SoftBoundary, "soft_boundary")

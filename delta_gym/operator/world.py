"""The virtual world the device renders: F_des, the force the handle should apply to the hand.

Base frame, SI units. Every environment maps handle positions and velocities of shape (..., 3) to
forces of shape (..., 3) (N), so one call can evaluate a whole trajectory or a workspace grid.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.errors import DeltaInputError, as_vec3, check_nonnegative, check_positive

#: Default wall stiffness (N/m). CHAI3D's device tables give K_max = 5000 N/m for the delta.3 and
#: omega.3 and 3000 N/m for the Falcon at a 1 kHz loop. This device carries a heavier moving mass
#: (0.77 kg platform plus disks) through cables, so we keep a margin: 1500 N/m, 30 % of the
#: delta-class limit, feels clearly stiff (1.5 N per mm) and needs only K T / 2 = 0.75 N s/m of
#: physical damping by Colgate and Brown's passivity bound b > K T / 2 + |B| at T = 1 ms.
DEFAULT_WALL_STIFFNESS_NPM = 1500.0

#: Default wall damping (N s/m): a small viscous term that takes the bounce out of contact, far
#: below the delta.3's B_max = 30 N s/m so the wall stays well inside the device's Z-width.
DEFAULT_WALL_DAMPING_NSPM = 2.0


class VirtualEnvironment(ABC):
    """Interface of a virtual world: the desired handle force and whether a position is in contact."""

    @abstractmethod
    def force(self, position_m: ArrayLike, velocity_mps: ArrayLike) -> np.ndarray:
        """F_des (N), shape (..., 3): the force the handle should apply to the hand."""

    @abstractmethod
    def in_contact(self, position_m: ArrayLike) -> bool | np.ndarray:
        """Whether the handle touches a virtual object: a bool for one position (3,), else a mask (...)."""


def _contact_result(mask: np.ndarray) -> bool | np.ndarray:
    return bool(mask) if mask.ndim == 0 else mask


class FreeSpace(VirtualEnvironment):
    """No virtual objects: F_des = 0, the device should feel like nothing (transparency)."""

    def force(self, position_m: ArrayLike, velocity_mps: ArrayLike) -> np.ndarray:
        pos = as_vec3(position_m, "position_m")
        vel = as_vec3(velocity_mps, "velocity_mps")
        return np.zeros(np.broadcast_shapes(pos.shape, vel.shape))

    def in_contact(self, position_m: ArrayLike) -> bool | np.ndarray:
        pos = as_vec3(position_m, "position_m")
        return _contact_result(np.zeros(pos.shape[:-1], dtype=bool))

    def force_floats(self, x: float, y: float, z: float, vx: float, vy: float, vz: float) -> tuple[float, float, float]:
        """``force`` of one handle state on plain floats (the servo loop's path)."""
        return (0.0, 0.0, 0.0)

    def clearance_floats(self, x: float, y: float, z: float) -> float:
        """Distance to the nearest virtual surface (m): none here."""
        return math.inf

    def __repr__(self) -> str:
        return "FreeSpace()"


class VirtualWall(VirtualEnvironment):
    """A half-space wall rendered as a spring-damper on the penetration.

    The free side is (x - point) . n > 0, with n the unit ``normal`` (normalised here). Penetration
    d = max(0, -(x - point) . n). In contact (d > 0)

        F_des = max(0, k d - b (v . n)) n,

    so the damping opposes motion into the wall and the total normal force is clipped at zero: the
    wall pushes the hand out but never pulls it in (a damper that pulls feels sticky on release).
    Outside the wall F_des = 0.
    """

    def __init__(
        self,
        point_m: ArrayLike,
        normal: ArrayLike,
        stiffness_npm: float = DEFAULT_WALL_STIFFNESS_NPM,
        damping_nspm: float = DEFAULT_WALL_DAMPING_NSPM,
    ) -> None:
        point = as_vec3(point_m, "point_m")
        n = as_vec3(normal, "normal")
        if point.shape != (3,) or n.shape != (3,):
            raise DeltaInputError(f"point_m and normal must have shape (3,), got {point.shape} and {n.shape}")
        biggest = float(np.abs(n).max())
        if not biggest > 0:
            raise DeltaInputError(f"normal must be a non-zero vector, got {n.tolist()}")
        if not 1e-100 < biggest < 1e100:
            n = n / biggest  # a normal's length does not matter; keep its norm finite
        norm = float(np.linalg.norm(n))
        if not norm > 1e-12:
            raise DeltaInputError(f"normal must be a non-zero vector, got {n.tolist()}")
        k = check_positive(stiffness_npm, "stiffness_npm")
        b = check_nonnegative(damping_nspm, "damping_nspm")
        self._point = point.copy()
        self._normal = n / norm
        self._point.setflags(write=False)
        self._normal.setflags(write=False)
        self._k = k
        self._b = b
        self._pf = tuple(float(v) for v in self._point)
        self._nf = tuple(float(v) for v in self._normal)

    @property
    def point_m(self) -> np.ndarray:
        """A point on the wall surface (m), read-only."""
        return self._point

    @property
    def normal(self) -> np.ndarray:
        """Unit normal pointing to the free side, read-only."""
        return self._normal

    @property
    def stiffness_npm(self) -> float:
        return self._k

    @property
    def damping_nspm(self) -> float:
        return self._b

    def signed_distance_m(self, position_m: ArrayLike) -> np.ndarray:
        """(x - point) . n (m), shape (...): positive on the free side, minus the penetration inside."""
        pos = as_vec3(position_m, "position_m")
        return (pos - self._point) @ self._normal

    def penetration_m(self, position_m: ArrayLike) -> np.ndarray:
        """d = max(0, -(x - point) . n) (m), shape (...)."""
        return np.maximum(0.0, -self.signed_distance_m(position_m))

    def force(self, position_m: ArrayLike, velocity_mps: ArrayLike) -> np.ndarray:
        vel = as_vec3(velocity_mps, "velocity_mps")
        depth = self.penetration_m(position_m)
        f_n = np.where(depth > 0.0, np.maximum(0.0, self._k * depth - self._b * (vel @ self._normal)), 0.0)
        return f_n[..., None] * self._normal

    def force_floats(self, x: float, y: float, z: float, vx: float, vy: float, vz: float) -> tuple[float, float, float]:
        """``force`` of one handle state on plain floats (the servo loop's path, the same arithmetic)."""
        p, n = self._pf, self._nf
        d = -((x - p[0]) * n[0] + (y - p[1]) * n[1] + (z - p[2]) * n[2])
        if not d > 0.0:
            return (0.0, 0.0, 0.0)
        f = self._k * d - self._b * (vx * n[0] + vy * n[1] + vz * n[2])
        if not f > 0.0:
            return (0.0, 0.0, 0.0)
        return (f * n[0], f * n[1], f * n[2])

    def clearance_floats(self, x: float, y: float, z: float) -> float:
        """Distance from the handle to the wall's surface on the free side (m), 0 inside."""
        p, n = self._pf, self._nf
        return max(0.0, (x - p[0]) * n[0] + (y - p[1]) * n[1] + (z - p[2]) * n[2])

    def in_contact(self, position_m: ArrayLike) -> bool | np.ndarray:
        return _contact_result(np.asarray(self.signed_distance_m(position_m) < 0.0))

    def __repr__(self) -> str:
        return (
            f"VirtualWall(point_m={self._point.tolist()}, normal={self._normal.tolist()}, "
            f"stiffness_npm={self._k}, damping_nspm={self._b})"
        )

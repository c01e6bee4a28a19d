"""A virtual force sensor: an observer of the hand's force from what a real device knows.

Inputs: the encoder angles, the torque the device commanded, its inertia M(alpha) (the closed form of
``model.dynamics.mass_matrix``, 0.01 % from the link table's), its gravity model (a static
compensator) and its friction model (identified, ``model.dynamics.LumpedDynamics``). Per joint, a
steady-state Kalman filter tracks the state [alpha, alpha_dot, a_d] of

    alpha_ddot = M^-1 (tau - g(alpha) - f(alpha_dot)) + a_d,    a_d a random walk,

measuring the encoder angle directly (its quantisation is the measurement noise), so that nothing
is differentiated. The external joint torque is M a_d and the hand's force on the handle
F = J^-T M a_d. A generalised-momentum observer (De Luca) was tried first: it needs the velocity,
whose estimate from 0.26 mrad encoder counts makes r = K (p - ...) swing by +-0.5 N at K = 2 pi 30
Hz with a constant force on a friction-free device; the filter here holds it to a few hundredths.

M, g and J change slowly with the pose: they are refreshed every ``model_every`` ticks (10 by
default, 100 Hz at 1 kHz); the filter and its output run every tick on the cached matrices.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from delta_gym.errors import check_number
from delta_gym.model.dynamics import LumpedDynamics, load_dynamics, mass_matrix
from delta_gym.model.kinematics import jacobian_inv_t_product_floats, make_fk_floats
from delta_gym.model.params import DeltaParams
from delta_gym.model.statics import GravityCompensator

#: The largest ``observer_friction_scale``: twice the identified friction.
MAX_FRICTION_SCALE = 2.0
#: Random-walk intensity of the acceleration disturbance (rad/s^3 per sqrt(Hz)): sets the bandwidth.
DISTURBANCE_NOISE = 10.0
#: Process noise on the joint speed (rad/s^2 per sqrt(Hz)): unmodelled friction and inertia.
VELOCITY_NOISE = 0.01


def steady_state_gain(dt_s: float, resolution_rad: float, q_dist: float, q_vel: float) -> np.ndarray:
    """The Kalman gain (3,) of the [angle, speed, disturbance] filter, by iterating the Riccati update."""
    f = np.array([[1.0, dt_s, 0.5 * dt_s**2], [0.0, 1.0, dt_s], [0.0, 0.0, 1.0]])
    h = np.array([[1.0, 0.0, 0.0]])
    q = np.diag([0.0, q_vel**2 * dt_s, q_dist**2 * dt_s])
    r = resolution_rad**2 / 12.0
    p = np.eye(3)
    for _ in range(20000):
        p_pred = f @ p @ f.T + q
        k = p_pred @ h.T / (h @ p_pred @ h.T + r)
        p_new = (np.eye(3) - k @ h) @ p_pred
        if np.abs(p_new - p).max() < 1e-18:
            break
        p = p_new
    return k[:, 0]


class ForceObserver:
    """Estimates the external joint torque and the hand's force on the handle, once per servo tick.

    Args:
        params: the device's geometry and masses.
        gravity: the gravity model (a static compensator; only its F = 0 torque is used).
        friction: the joint friction model (its inertia parameters are not used: M comes from params).
        rotor_inertia_kgm2: the motor's inertia reflected to each disk.
        torque_limit_nm: the drive's limit at the disk (commands beyond it are clipped, as delivered).
        resolution_rad: the encoder resolution at the disk.
        dt_s: the servo period.
        model_every: ticks between refreshes of M, g and J.
    """

    def __init__(
        self,
        params: DeltaParams,
        gravity: GravityCompensator,
        friction: LumpedDynamics,
        rotor_inertia_kgm2: float,
        torque_limit_nm: float,
        resolution_rad: float,
        dt_s: float,
        model_every: int = 10,
        disturbance_noise: float = DISTURBANCE_NOISE,
        velocity_noise: float = VELOCITY_NOISE,
    ) -> None:
        self.params = params
        self.gravity = gravity
        self.friction = friction
        self._friction0 = friction
        self.rotor_inertia_kgm2 = float(rotor_inertia_kgm2)
        self.torque_limit_nm = float(torque_limit_nm)
        self.dt_s = float(dt_s)
        self.model_every = max(1, int(model_every))
        self.gain = steady_state_gain(self.dt_s, resolution_rad, disturbance_noise, velocity_noise)
        self._k = tuple(float(v) for v in self.gain)
        self._fk = make_fk_floats(params)
        self._angle = self._speed = self._dist = self._ext = self._force = _ZERO3  # per joint
        self._tick = 0

    def _refresh_model(self, alpha) -> None:
        alpha = np.asarray(alpha, dtype=float)
        m = mass_matrix(alpha, self.params, self.rotor_inertia_kgm2)
        self._m = _rows(m)
        self._m_inv = _rows(np.linalg.inv(m))
        self._g = tuple(float(v) for v in self.gravity.torque(alpha))
        ca, sa = tuple(math.cos(a) for a in alpha), tuple(math.sin(a) for a in alpha)
        self._pose = (ca, sa, self._fk(*ca, *sa)[:3])

    def set_coulomb_scale(self, scale: float) -> None:
        """Hold ``scale`` times the Coulomb friction the observer was built with: a device's
        friction identified again (on another unit, or after wear)."""
        scale = check_number(scale, "coulomb scale", 0.0, MAX_FRICTION_SCALE)
        self.friction = replace(self._friction0, coulomb_nm=scale * self._friction0.coulomb_nm)

    def reset(self, alpha) -> None:
        """At rest at the encoder angles ``alpha``, no external torque."""
        self._angle = (float(alpha[0]), float(alpha[1]), float(alpha[2]))
        self._speed = self._dist = _ZERO3
        self._tick = 0
        self._refresh_model(self._angle)
        self._ext = self._force = _ZERO3

    def update(self, alpha_enc, applied_nm) -> np.ndarray:
        """One tick: the new encoder angles and the torque commanded over the step that just ended
        (three values each); returns the estimated hand force on the handle (N, base frame)."""
        self.update_floats(alpha_enc, applied_nm)
        return np.array(self._force)

    def update_floats(self, alpha_enc, applied_nm) -> tuple[float, float, float]:
        """``update`` on plain floats (the servo loop's path, the same filter)."""
        dt, lim = self.dt_s, self.torque_limit_nm
        k0, k1, k2 = self._k
        f = self.friction
        fc, vs, b = f.coulomb_nm, f.stiction_speed_radps, f.viscous_nms
        angle, speed, dist, g = self._angle, self._speed, self._dist, self._g
        r = [0.0, 0.0, 0.0]
        for j in range(3):
            tau = min(lim, max(-lim, float(applied_nm[j])))
            r[j] = tau - g[j] - (fc * math.tanh(speed[j] / vs) + b * speed[j])
        mi = self._m_inv
        new_angle, new_speed, new_dist = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        for j in range(3):
            row = mi[j]
            acc = row[0] * r[0] + row[1] * r[1] + row[2] * r[2] + dist[j]
            p_angle = angle[j] + speed[j] * dt + 0.5 * acc * dt * dt
            innovation = float(alpha_enc[j]) - p_angle
            new_angle[j] = p_angle + k0 * innovation
            new_speed[j] = speed[j] + acc * dt + k1 * innovation
            new_dist[j] = dist[j] + k2 * innovation
        self._angle, self._speed, self._dist = tuple(new_angle), tuple(new_speed), tuple(new_dist)
        self._tick += 1
        if self._tick % self.model_every == 0:
            self._refresh_model(self._angle)
        self._ext = _matvec(self._m, self._dist)
        ca, sa, xyz = self._pose
        self._force = jacobian_inv_t_product_floats(ca, sa, xyz, self._ext, self.params)
        return self._force

    @property
    def external_torque_nm(self) -> np.ndarray:
        """The estimated external joint torque M a_d (N m)."""
        return np.array(self._ext)

    @property
    def hand_force_n(self) -> np.ndarray:
        """The estimated force of the hand on the handle (N, base frame)."""
        return np.array(self._force)

    @property
    def speed_radps(self) -> np.ndarray:
        """The filter's joint speed estimate (rad/s)."""
        return np.array(self._speed)

    @staticmethod
    def bandwidth_hz(gain: np.ndarray, dt_s: float) -> float:
        """Rough bandwidth of the disturbance estimate: the cube root of the gain's last entry."""
        return float((gain[2] / dt_s**2) ** (1 / 3) / (2 * math.pi))


_ZERO3 = (0.0, 0.0, 0.0)


def _rows(m: np.ndarray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in m)


def _matvec(m, v) -> tuple[float, float, float]:
    return tuple(row[0] * v[0] + row[1] * v[1] + row[2] * v[2] for row in m)


def identified_observer(
    params: DeltaParams, gravity: GravityCompensator, drive, dt_s: float, friction_scale: float = 1.0
) -> ForceObserver:
    """The virtual force sensor of what a device's controller knows: its gravity model, the shipped
    identified friction (``model.dynamics.load_dynamics``; its Coulomb and viscous parts times
    ``friction_scale``, a margin for a device with less friction than identified), M(alpha) from its
    geometry, and its drive's datasheet (``drive``: ``reflected_inertia_kgm2``, ``joint_torque_limit_nm``
    and ``joint_resolution_rad``, as a ``DriveParams`` has them)."""
    friction = load_dynamics()
    if friction_scale != 1.0:
        friction = replace(
            friction,
            coulomb_nm=friction_scale * friction.coulomb_nm,
            viscous_nms=friction_scale * friction.viscous_nms,
        )
    return ForceObserver(
        params,
        gravity,
        friction,
        drive.reflected_inertia_kgm2,
        drive.joint_torque_limit_nm,
        drive.joint_resolution_rad,
        dt_s,
    )

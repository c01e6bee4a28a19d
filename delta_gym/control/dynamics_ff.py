"""The identified-dynamics baseline: the best a practitioner does without learning.

``IdentifiedDynamicsLaw`` feeds the identified lumped inertia and friction (``model.dynamics``,
identified by ``delta-gym identify``) forward at 1 kHz, as a residual law in the servo loop, on the
servo's own estimates: joint speed and acceleration, and the handle's acceleration (the derivative
of its velocity estimate through a low-pass). It switches off in contact, where the rendered force
is the wall's business and a feed-forward along the motion would fight it. Only part of the inertia
can be cancelled from estimated accelerations before the coupled loop rings (the estimate lags), and
the Coulomb term stays below the identified value so that a released handle is still braked by
what friction is left; both gains were chosen on training seeds (see ``FEEDFORWARD_GAINS``).
"""

from __future__ import annotations

import math

import numpy as np

from delta_gym.device.servo import ServoState
from delta_gym.model.dynamics import LumpedDynamics, load_dynamics
from delta_gym.model.kinematics import jacobian
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams

#: Inertia and friction fractions fed forward, chosen by a sweep on training seeds (free-space episodes
#: 0-2, walls 500-501; see the README), never on the benchmark's.
FEEDFORWARD_GAINS = {"inertia_gain": 0.7, "friction_gain": 0.6}
#: |F_des| above which the law is off (N): the handle is in contact with a virtual object.
CONTACT_FORCE_N = 1e-6
#: After the last contact the law fades back in linearly over this time (s): an impact's bounces
#: make and break contact within tens of milliseconds, and a feed-forward switched on between them
#: on the impact's acceleration estimate kicks the handle.
CONTACT_FADE_S = 0.15
#: Cutoff of the handle-acceleration estimate (Hz), that of the servo's joint acceleration.
HANDLE_ACCEL_CUTOFF_HZ = 20.0


class IdentifiedDynamicsLaw:
    """A 1 kHz residual law: ``inertia_gain`` (m_P J^T a_P + I_d alpha_ddot) + ``friction_gain``
    (F_c tanh(alpha_dot / v_s) + b alpha_dot), zero while the world renders a force and faded back in
    over ``CONTACT_FADE_S`` after the last contact."""

    def __init__(
        self,
        dynamics: LumpedDynamics,
        params: DeltaParams = DEFAULT_PARAMS,
        inertia_gain: float = FEEDFORWARD_GAINS["inertia_gain"],
        friction_gain: float = FEEDFORWARD_GAINS["friction_gain"],
    ) -> None:
        self.dynamics = dynamics
        self.params = params
        self.inertia_gain = float(inertia_gain)
        self.friction_gain = float(friction_gain)
        self.reset()

    def reset(self) -> None:
        self._prev_time_s: float | None = None
        self._prev_vel = np.zeros(3)
        self._acc = np.zeros(3)
        self._last_contact_s = -math.inf

    def torque(self, state: ServoState) -> np.ndarray:
        vel = state.handle_vel_mps
        if self._prev_time_s is not None and state.time_s > self._prev_time_s:
            dt = state.time_s - self._prev_time_s
            gain = 1.0 - math.exp(-2 * math.pi * HANDLE_ACCEL_CUTOFF_HZ * dt)
            self._acc = self._acc + gain * ((vel - self._prev_vel) / dt - self._acc)
        self._prev_time_s, self._prev_vel = state.time_s, vel
        f = state.f_des_n
        if f[0] * f[0] + f[1] * f[1] + f[2] * f[2] > CONTACT_FORCE_N**2:
            self._last_contact_s = state.time_s
            return np.zeros(3)
        fade = min(1.0, (state.time_s - self._last_contact_s) / CONTACT_FADE_S)
        if fade <= 0.0:
            return np.zeros(3)
        d = self.dynamics
        qd = state.alpha_dot_radps
        inertia = d.platform_mass_kg * (jacobian(state.alpha_rad, self.params).T @ self._acc)
        inertia = inertia + d.disk_inertia_kgm2 * state.alpha_ddot_radps2
        friction = d.coulomb_nm * np.tanh(qd / d.stiction_speed_radps) + d.viscous_nms * qd
        return fade * (self.inertia_gain * inertia + self.friction_gain * friction)


class IdentifiedDynamicsController:
    """A static compensator plus ``IdentifiedDynamicsLaw`` in the servo loop; no control-rate action."""

    def __init__(
        self,
        compensator: str = "calibrated",
        dynamics: LumpedDynamics | str | None = None,
        params: DeltaParams = DEFAULT_PARAMS,
        name: str | None = None,
        **gains: float,
    ) -> None:
        dyn = dynamics if isinstance(dynamics, LumpedDynamics) else load_dynamics(dynamics)
        self.compensator = compensator
        self.force_sensor = False
        self.residual_law = IdentifiedDynamicsLaw(dyn, params, **gains)
        self.name = name or f"{compensator}+identified dynamics (1 kHz)"

    def act(self, observation: np.ndarray) -> np.ndarray:
        return np.zeros(3, dtype=np.float32)

    def reset(self) -> None:
        self.residual_law.reset()

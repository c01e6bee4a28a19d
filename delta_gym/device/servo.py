"""The device controller's 1 kHz servo loop: what runs on a real haptic device between the encoders
and the motor drivers.

Each tick (one physics step of the simulated device) the loop commands the drive with the torque it
computed at the last reading, steps the device, and reads it again:

1. read the encoders (quantised disk angles, rad);
2. estimate joint velocity and acceleration: backward differences through first-order low-passes
   (the encoders' 0.26 mrad counts make raw differences useless);
3. the handle position from the FK of the encoder angles and its velocity estimate;
4. F_des, the force the virtual world renders at that estimated handle state (zero without one);
5. the static compensator T = dU/dalpha + J^T F_des;
6. the command: compensator + the held residual (the control-rate action, N m) + the 1 kHz
   residual law's torque, if there is a law.

A *residual law* is any object with ``reset()`` and ``torque(state) -> (3,) N m``, called once per
tick with the loop's ``ServoState``: a structured feed-forward or an observer-based controller lives
there, as on a real device. The loop knows nothing of Gymnasium, of the operator or of learning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from delta_gym.device.sim import DeltaSim
from delta_gym.errors import DeltaInputError, check_number
from delta_gym.model.kinematics import fk_components
from delta_gym.model.params import DeltaParams
from delta_gym.model.statics import GravityCompensator

#: Default cutoff of the velocity estimates (Hz).
VELOCITY_CUTOFF_HZ = 50.0
#: Default cutoff of the acceleration estimate (Hz).
ACCEL_CUTOFF_HZ = 20.0


class ForceField(Protocol):
    """A virtual world as the servo loop sees it: F_des (N) at an estimated handle state."""

    def force(self, position_m: np.ndarray, velocity_mps: np.ndarray) -> np.ndarray: ...


@dataclass(slots=True)
class ServoState:
    """What the device controller knows after its latest reading (SI units, base frame).

    Updated in place every tick; copy what you keep."""

    time_s: float
    alpha_rad: np.ndarray  # encoder angles
    alpha_dot_radps: np.ndarray  # velocity estimate
    alpha_ddot_radps2: np.ndarray  # acceleration estimate
    handle_pos_m: np.ndarray  # FK of the encoder angles
    handle_vel_mps: np.ndarray  # velocity estimate of the FK
    f_des_n: np.ndarray  # force the virtual world renders (on the operator's hand)
    compensator_torque_nm: np.ndarray
    residual_torque_nm: np.ndarray  # the held control-rate residual
    law_torque_nm: np.ndarray  # the 1 kHz residual law's share of the command
    command_torque_nm: np.ndarray  # what the next tick sends to the drive


class ResidualLaw(Protocol):
    """A residual torque computed at the servo rate from the loop's state."""

    def reset(self) -> None: ...

    def torque(self, state: ServoState) -> np.ndarray: ...


class VelocityEstimator:
    """Backward difference of a quantised signal through a first-order low-pass (cutoff in Hz)."""

    def __init__(self, dt_s: float, cutoff_hz: float) -> None:
        self.dt_s = dt_s
        self.gain = 1.0 - math.exp(-2 * math.pi * cutoff_hz * dt_s)
        self.prev = np.zeros(3)
        self.value = np.zeros(3)

    def reset(self, x: np.ndarray) -> None:
        self.prev = np.array(x, dtype=float)
        self.value = np.zeros(3)

    def update(self, x: np.ndarray) -> np.ndarray:
        raw = (x - self.prev) / self.dt_s
        self.prev = x
        self.value = self.value + self.gain * (raw - self.value)
        return self.value


def encoder_fk(alpha: np.ndarray, params: DeltaParams) -> np.ndarray:
    """Handle position (m) of three disk angles: the scalar closed-form FK (a few microseconds)."""
    ca = [math.cos(alpha[0]), math.cos(alpha[1]), math.cos(alpha[2])]
    sa = [math.sin(alpha[0]), math.sin(alpha[1]), math.sin(alpha[2])]
    (x, y, z), _, _ = fk_components(ca, sa, params, math)
    return np.array([x, y, z])


class ServoLoop:
    """The device controller around one ``DeltaSim`` (see the module docstring).

    Args:
        sim: the device; one tick is one of its physics steps (the servo rate is its physics rate).
        compensator: the static compensator of step 5.
        velocity_cutoff_hz, accel_cutoff_hz: cutoffs of the velocity and acceleration estimates.
        residual_law: an optional 1 kHz residual law (see ``ResidualLaw``).
    """

    def __init__(
        self,
        sim: DeltaSim,
        compensator: GravityCompensator,
        velocity_cutoff_hz: float = VELOCITY_CUTOFF_HZ,
        accel_cutoff_hz: float = ACCEL_CUTOFF_HZ,
        residual_law: ResidualLaw | None = None,
    ) -> None:
        if not isinstance(sim, DeltaSim):
            raise DeltaInputError(f"sim must be a DeltaSim, got {type(sim).__name__}")
        if not isinstance(compensator, GravityCompensator):
            raise DeltaInputError(f"compensator must be a GravityCompensator, got {type(compensator).__name__}")
        nyquist = 0.5 / sim.dt_s
        for name, value in (("velocity_cutoff_hz", velocity_cutoff_hz), ("accel_cutoff_hz", accel_cutoff_hz)):
            check_number(value, name, 0.0, nyquist, low_open=True)
        if residual_law is not None and not (
            callable(getattr(residual_law, "torque", None)) and callable(getattr(residual_law, "reset", None))
        ):
            raise DeltaInputError(f"residual_law needs reset() and torque(state), got {type(residual_law).__name__}")
        self.sim = sim
        self.compensator = compensator
        self.residual_law = residual_law
        dt = sim.dt_s
        self.alpha_filter = VelocityEstimator(dt, velocity_cutoff_hz)
        self.pos_filter = VelocityEstimator(dt, velocity_cutoff_hz)
        self.accel_filter = VelocityEstimator(dt, accel_cutoff_hz)
        self.force_field: ForceField | None = None
        zero = np.zeros(3)
        self.state = ServoState(0.0, zero, zero, zero, zero, zero, zero, zero, zero, zero, zero)

    @property
    def dt_s(self) -> float:
        return self.sim.dt_s

    def reset(self, force_field: ForceField | None = None) -> ServoState:
        """Start from the device's current (just reset) state: filters at rest, no residual.
        ``force_field`` renders F_des from now on (None: F_des = 0)."""
        self.force_field = force_field
        self.accel_filter.reset(np.zeros(3))
        a = self.sim.encoder_alpha_rad()
        self.alpha_filter.reset(a)
        self.pos_filter.reset(encoder_fk(a, self.sim.params))
        self.state.residual_torque_nm = np.zeros(3)
        self.state.law_torque_nm = np.zeros(3)
        if self.residual_law is not None:
            self.residual_law.reset()
        self._sense()
        return self.state

    def set_residual(self, torque_nm: np.ndarray) -> None:
        """Hold ``torque_nm`` (3,) as the control-rate residual from the next tick on."""
        s = self.state
        s.residual_torque_nm = torque_nm
        s.command_torque_nm = self._command()

    def tick(self) -> None:
        """Command the drive, step the device once, read it and compute the next command."""
        self.sim.step_fast(self.state.command_torque_nm)
        self._sense()

    def _command(self) -> np.ndarray:
        s = self.state
        tau = s.compensator_torque_nm + s.residual_torque_nm
        return tau if self.residual_law is None else tau + s.law_torque_nm

    def _sense(self) -> None:
        s, sim = self.state, self.sim
        a = sim.encoder_alpha_rad()
        pos = encoder_fk(a, sim.params)
        s.time_s = sim.time_s
        s.alpha_rad = a
        s.alpha_dot_radps = self.alpha_filter.update(a)
        s.alpha_ddot_radps2 = self.accel_filter.update(s.alpha_dot_radps)
        s.handle_pos_m = pos
        s.handle_vel_mps = self.pos_filter.update(pos)
        field = self.force_field
        s.f_des_n = field.force(pos, s.handle_vel_mps) if field is not None else np.zeros(3)
        s.compensator_torque_nm = self.compensator.torque_fast(a, s.f_des_n)
        if self.residual_law is not None:
            s.law_torque_nm = np.asarray(self.residual_law.torque(s), dtype=float)
        s.command_torque_nm = self._command()

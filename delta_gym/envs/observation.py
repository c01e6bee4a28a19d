"""The observation layout: the one place that knows which slice of an observation is what.

Everything a real device's controller can know, as float32, each entry clipped to a symmetric
physical bound. Build observations with ``ObservationLayout.build`` and read them back, by name and
in SI units, with ``ObservationLayout.decode``; never index an observation by hand.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from delta_gym.errors import DeltaInputError
from delta_gym.firmware.servo import ServoState

#: Scale of the acceleration estimate in the observation (brings rad/s^2 to the order of the rest).
ACCEL_OBS_SCALE = 0.01


@dataclass(frozen=True)
class ObsField:
    """One named 3-vector of the observation: ``value * scale`` is stored, clipped to +-``bound``."""

    name: str
    bound: float
    unit: str
    doc: str
    scale: float = 1.0


#: Clearance at which the gate field's second entry saturates (m).
CLEARANCE_OBS_M = 0.05


#: Bound of the friction-model field (N m; the shipped identified Coulomb friction is 0.06 N m).
FRICTION_OBS_NM = 1.0


def _fields(
    torque_bound_nm: float,
    force_sensor: bool,
    observer: bool = False,
    contact_gate: bool = False,
    friction: bool = False,
) -> tuple[ObsField, ...]:
    fields = (
        ObsField("alpha_rad", np.pi, "rad", "encoder angles"),
        ObsField("alpha_dot_radps", 50.0, "rad/s", "joint speed estimate (50 Hz low-pass)"),
        ObsField(
            "alpha_ddot_radps2", 100.0, "rad/s^2", "joint acceleration estimate (20 Hz), stored x0.01", ACCEL_OBS_SCALE
        ),
        ObsField("handle_pos_m", 1.0, "m", "handle position from the FK of the encoder angles"),
        ObsField("handle_vel_mps", 10.0, "m/s", "handle velocity estimate"),
        ObsField("compensator_torque_nm", torque_bound_nm, "N m", "the static compensator's torque"),
        ObsField("f_des_n", 100.0, "N", "the force the virtual world renders"),
        ObsField("last_action", 1.0, "", "the previous action, in [-1, 1]"),
    )
    if force_sensor:
        fields += (ObsField("hand_force_n", 100.0, "N", "measured force of the hand on the handle"),)
    if observer:
        fields += (ObsField("hand_force_est_n", 100.0, "N", "the virtual force sensor's estimate of that force"),)
    if contact_gate:
        fields += (
            ObsField(
                "contact_gate",
                1.0,
                "",
                "the contact gate's weight, the clearance to the nearest virtual surface over 5 cm (at most 1), 0",
            ),
        )
    if friction:
        fields += (
            ObsField(
                "friction_model",
                FRICTION_OBS_NM,
                "N m, N m s",
                "the virtual force sensor's joint friction, as identified on the device: Coulomb, viscous, 0",
            ),
        )
    return fields


class ObservationLayout:
    """The named layout of a ``DeltaHapticEnv`` observation (24 values; 3 more with a force sensor,
    3 more with the virtual force sensor, 3 more with the contact gate, 3 more with the friction model).

    Args:
        torque_limit_nm: the drive's torque limit at the disks; the compensator entry is bounded at
            twice that.
        force_sensor: add the measured hand force.
        observer: add the virtual force sensor's estimate (``firmware.observer``).
        contact_gate: add the contact gate's weight and the clearance (``firmware.gate``).
        friction: add the friction model the virtual force sensor holds (``ServoState.friction_model``):
            what identifying the device's friction gave it, so that one policy can serve devices whose
            friction differs.
    """

    def __init__(
        self,
        torque_limit_nm: float,
        force_sensor: bool = False,
        observer: bool = False,
        contact_gate: bool = False,
        friction: bool = False,
    ) -> None:
        self.force_sensor = bool(force_sensor)
        self.observer = bool(observer)
        self.contact_gate = bool(contact_gate)
        self.friction = bool(friction)
        if self.friction and not self.observer:
            raise DeltaInputError(
                "observe_friction needs observer=True: the friction-model field is the virtual force sensor's"
            )
        self.fields = _fields(
            2.0 * float(torque_limit_nm), self.force_sensor, self.observer, self.contact_gate, self.friction
        )
        self.slices = {f.name: slice(3 * k, 3 * k + 3) for k, f in enumerate(self.fields)}
        self.size = 3 * len(self.fields)
        self.bound = np.asarray([f.bound for f in self.fields for _ in range(3)], dtype=np.float32)
        self._neg_bound = -self.bound
        self._plan = tuple((f.name, f.scale) for f in self.fields)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    def build(self, servo: ServoState, last_action: np.ndarray, hand_force_n: np.ndarray | None = None) -> np.ndarray:
        """The observation of the servo's latest reading, the last action and the hand force: each
        field is the ``ServoState`` attribute of its name, or one of the two arguments."""
        extra = {
            "last_action": np.asarray(last_action, dtype=float).tolist(),
            "hand_force_n": [0.0, 0.0, 0.0] if hand_force_n is None else np.asarray(hand_force_n, dtype=float).tolist(),
        }
        if self.contact_gate:
            extra["contact_gate"] = [servo.contact_gate_weight, min(1.0, servo.clearance_m / CLEARANCE_OBS_M), 0.0]
        if self.friction:
            extra["friction_model"] = list(servo.friction_model)
        values: list[float] = []
        for name, scale in self._plan:
            value = extra[name] if name in extra else servo.floats(name)
            values += value if scale == 1.0 else (scale * value[0], scale * value[1], scale * value[2])
        obs = np.array(values, dtype=np.float32)
        return np.clip(obs, self._neg_bound, self.bound, out=obs)

    def zeros(self) -> np.ndarray:
        return np.zeros(self.size, dtype=np.float32)

    def decode(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        """Each field of one observation (or a batch (..., size)) by name, in its SI unit (float64)."""
        obs = np.asarray(observation, dtype=float)
        if obs.ndim == 0 or obs.shape[-1] != self.size:
            raise DeltaInputError(f"observation must have {self.size} values, got shape {obs.shape}")
        return {
            f.name: obs[..., self.slices[f.name]] / f.scale if f.scale != 1.0 else obs[..., self.slices[f.name]]
            for f in self.fields
        }

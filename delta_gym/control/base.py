"""The one controller interface, so that one evaluator scores every controller, analytic or learned.

A device controller has up to three parts, as on a real haptic device:

- ``compensator``: the name of a static model (``delta_gym.model.statics.make_compensator``) run in
  the 1 kHz servo loop on the encoder angles, returning T = dU/dalpha + J^T F_des (N m): ``none``,
  ``analytic`` (the paper's eq. 19), ``calibrated`` (masses identified from holding data) or
  ``exact`` (the simulated device's own mass split: an oracle no real device has);
- ``act(observation) -> action``: the residual in [-1, 1]^3 at the control rate, scaled by the env's
  residual limit (or, with ``action_mode="law-gain"``, the scales of the 1 kHz law's gains). Zero for
  the static controllers; a trained policy for the learned ones;
- ``residual_law``: an optional 1 kHz law run in the servo loop (``delta_gym.firmware.servo.ResidualLaw``),
  for structured feed-forwards and observers; None for the others;
- ``env_kwargs``: optional, the other device-controller options of the env it runs in
  (``CONTROLLER_ENV_KEYS``: ``observer``, ``contact_gate``, ``soft_boundary``, ``residual_limit_nm``,
  ``control_hz``, ...); a trained policy's come from its metadata.

``controller_env_kwargs`` is the one place that turns a controller into those env keyword arguments.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from delta_gym.errors import DeltaInputError
from delta_gym.firmware.servo import ResidualLaw
from delta_gym.model.statics import COMPENSATORS


class Controller(Protocol):
    """What the evaluator needs of any controller."""

    name: str
    compensator: str
    force_sensor: bool  # the policy observes the hand force (a device with a force sensor)
    residual_law: ResidualLaw | None  # run every servo tick, or None

    def act(self, observation: np.ndarray) -> np.ndarray:
        """Residual action in [-1, 1]^3 for one control step."""
        ...

    def reset(self) -> None: ...


#: The env options that belong to the device controller (and so travel with a trained policy).
CONTROLLER_ENV_KEYS = (
    "observer",
    "observer_friction_scale",
    "observe_friction",
    "force_sensor_model",
    "contact_gate",
    "soft_boundary",
    "hand_gate",
    "oscillation_gate",
    "dither",
    "action_mode",
    "residual_limit_nm",
    "control_hz",
    "velocity_cutoff_hz",
    "accel_cutoff_hz",
)


def controller_env_kwargs(controller: Controller) -> dict:
    """The ``DeltaHapticEnv`` keyword arguments a controller runs with: its compensator, force sensor,
    1 kHz law and its ``env_kwargs`` (``CONTROLLER_ENV_KEYS``)."""
    extra = dict(getattr(controller, "env_kwargs", None) or {})
    unknown = set(extra) - set(CONTROLLER_ENV_KEYS)
    if unknown:
        raise DeltaInputError(f"controller env_kwargs may only set {CONTROLLER_ENV_KEYS}, got {sorted(unknown)}")
    return {
        "compensator": controller.compensator,
        "force_sensor": bool(getattr(controller, "force_sensor", False)),
        "residual_law": getattr(controller, "residual_law", None),
        **extra,
    }


@dataclass
class StaticController:
    """A static compensator with no residual (``none``, ``analytic``, ``calibrated``, ``exact``)."""

    compensator: str
    name: str = ""
    force_sensor: bool = False
    residual_law: ResidualLaw | None = None

    def __post_init__(self) -> None:
        if self.compensator not in COMPENSATORS:
            raise DeltaInputError(f"unknown compensator {self.compensator!r}; choose one of {COMPENSATORS}")
        self.name = self.name or self.compensator

    def act(self, observation: np.ndarray) -> np.ndarray:
        return np.zeros(3, dtype=np.float32)

    def reset(self) -> None:
        pass

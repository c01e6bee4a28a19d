"""Force feedback at 1 kHz as a controller: a static compensator plus ``ForceFeedbackLaw`` on the
handle's force sensor, behind the gates. No control-rate action."""

from __future__ import annotations

import numpy as np

from delta_gym.firmware.force_feedback import FORCE_FEEDBACK_GAIN, ForceFeedbackLaw
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams

#: The device options force feedback runs with: the Nano17 sensor model; the hand gate on its reading
#: (0.1 N for 20 ms, three times the sensor's typical offset, as the force-sensor residual's); the
#: contact gate (kept out of the observation) and the soft boundary.
FORCE_FEEDBACK_ENV_KWARGS: dict = {
    "force_sensor_model": "nano17",
    "hand_gate": {"release_force_n": 0.1, "hold_s": 0.02, "start_released": True},
    "contact_gate": {"observe": False},
    "soft_boundary": True,
}


class ForceFeedbackController:
    """A static compensator plus J^T (gain F_s) at 1 kHz (``firmware.force_feedback``)."""

    def __init__(
        self,
        compensator: str = "calibrated",
        gain: float = FORCE_FEEDBACK_GAIN,
        params: DeltaParams = DEFAULT_PARAMS,
        name: str | None = None,
    ) -> None:
        self.compensator = compensator
        self.force_sensor = True
        self.residual_law = ForceFeedbackLaw(gain, params)
        self.env_kwargs = dict(FORCE_FEEDBACK_ENV_KWARGS)
        self.name = name or f"{compensator}+force feedback (1 kHz, gain {gain:g})"

    def act(self, observation: np.ndarray) -> np.ndarray:
        return np.zeros(3, dtype=np.float32)

    def reset(self) -> None:
        self.residual_law.reset()

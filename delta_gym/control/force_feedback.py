"""Force feedback at 1 kHz as a controller: a static compensator plus ``ForceFeedbackLaw`` on the
handle's force sensor (or on the virtual force sensor's estimate), behind the gates. No control-rate
action."""

from __future__ import annotations

import numpy as np

from delta_gym.firmware.force_feedback import FEEDBACK_LAWS, ForceFeedbackLaw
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
#: The same on the virtual force sensor: the sensorless residuals' device options (the observer, a hand
#: gate on its estimate at 0.4 N for 86 ms that does not read the residual's own push as a hand).
OBSERVER_FEEDBACK_ENV_KWARGS: dict = {
    "observer": True,
    "hand_gate": {"release_force_n": 0.4, "hold_s": 0.086, "start_released": True, "explain_residual": True},
    "contact_gate": {"observe": False},
    "soft_boundary": True,
}


#: How a controller's name says which force is fed back, by the law's name (``RESIDUAL_LAWS``); a
#: residual over the law says it the same way.
LAW_TAGS = {"force-feedback": "force feedback", "force-feedback-observer": "observer feedback"}


class ForceFeedbackController:
    """A static compensator plus J^T (gain F) at 1 kHz (``firmware.force_feedback``), F the force
    sensor's reading (``source="sensor"``) or the virtual force sensor's estimate (``"observer"``;
    ``gain`` None: the source's default)."""

    def __init__(
        self,
        compensator: str = "calibrated",
        gain: float | None = None,
        params: DeltaParams = DEFAULT_PARAMS,
        name: str | None = None,
        source: str = "sensor",
    ) -> None:
        sensor = source == "sensor"
        self.compensator = compensator
        self.residual_law = ForceFeedbackLaw(gain, params, source)
        self.force_sensor = sensor
        self.env_kwargs = dict(FORCE_FEEDBACK_ENV_KWARGS if sensor else OBSERVER_FEEDBACK_ENV_KWARGS)
        law_name = next(n for n, s in FEEDBACK_LAWS.items() if s == source)
        self.name = name or f"{compensator}+{LAW_TAGS[law_name]} (1 kHz, gain {self.residual_law.gain:g})"

    def act(self, observation: np.ndarray) -> np.ndarray:
        return np.zeros(3, dtype=np.float32)

    def reset(self) -> None:
        self.residual_law.reset()

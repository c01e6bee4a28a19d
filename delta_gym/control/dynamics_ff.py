"""The identified-dynamics baseline as a controller: a static compensator plus the identified
inertia and friction fed forward at 1 kHz (``device.dynamics_law.IdentifiedDynamicsLaw``)."""

from __future__ import annotations

import numpy as np

from delta_gym.device.dynamics_law import IdentifiedDynamicsLaw
from delta_gym.model.dynamics import LumpedDynamics, load_dynamics
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams


class IdentifiedDynamicsController:
    """A static compensator plus ``IdentifiedDynamicsLaw`` in the servo loop; no control-rate action.
    ``contact_gate`` runs it behind the servo loop's contact gate (``device.gate``)."""

    def __init__(
        self,
        compensator: str = "calibrated",
        dynamics: LumpedDynamics | str | None = None,
        params: DeltaParams = DEFAULT_PARAMS,
        name: str | None = None,
        contact_gate: bool | dict = False,
        **gains: float,
    ) -> None:
        dyn = dynamics if isinstance(dynamics, LumpedDynamics) else load_dynamics(dynamics)
        self.compensator = compensator
        self.force_sensor = False
        self.residual_law = IdentifiedDynamicsLaw(dyn, params, **gains)
        self.env_kwargs = {"contact_gate": contact_gate} if contact_gate else {}
        gated = ", contact gate" if contact_gate else ""
        self.name = name or f"{compensator}+identified dynamics (1 kHz{gated})"

    def act(self, observation: np.ndarray) -> np.ndarray:
        return np.zeros(3, dtype=np.float32)

    def reset(self) -> None:
        self.residual_law.reset()

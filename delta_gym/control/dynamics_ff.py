"""The identified-dynamics baseline as a controller: a static compensator plus the identified
inertia and friction fed forward at 1 kHz (``firmware.dynamics_law.IdentifiedDynamicsLaw``)."""

from __future__ import annotations

import numpy as np

from delta_gym.control.base import CONTROLLER_ENV_KEYS
from delta_gym.firmware.dynamics_law import IdentifiedDynamicsLaw, law_file_data
from delta_gym.model.dynamics import LumpedDynamics, load_dynamics
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams


class IdentifiedDynamicsController:
    """A static compensator plus ``IdentifiedDynamicsLaw`` in the servo loop; no control-rate action.
    ``contact_gate`` runs it behind the servo loop's contact gate (``firmware.gate``)."""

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


class FittedLawController(IdentifiedDynamicsController):
    """The structured residual fitted on the Mix world (``delta-gym fit-law``): a static compensator
    plus ``IdentifiedDynamicsLaw`` with the parameters of a law file (default: the shipped
    ``delta_gym/data/fitted_law.json``), run with the device-controller options it was fitted with
    (the virtual force sensor, the contact gate, the soft boundary). ``dynamics`` (a ``LumpedDynamics``
    or a file of ``delta-gym identify``; default: the shipped one) is the device's identified inertia and
    friction, which the law feeds forward: identified on the device it runs on."""

    def __init__(
        self,
        law_file: str | None = None,
        compensator: str = "analytic",
        name: str | None = None,
        dynamics: LumpedDynamics | str | None = None,
    ) -> None:
        data = law_file_data(law_file)
        name = name or f"{compensator}+fitted law (1 kHz, observer)"
        super().__init__(compensator, dynamics, name=name, **data["law"])
        fitted_with = data.get("env_kwargs") or {}
        self.env_kwargs = {k: fitted_with[k] for k in CONTROLLER_ENV_KEYS if k in fitted_with}

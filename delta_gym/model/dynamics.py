"""A lumped dynamic model of the delta for feed-forward: a point mass at the handle, a rotary inertia
per disk, and Coulomb plus viscous friction per joint.

    tau_dyn = m_P J^T a_P + I_d alpha_ddot + F_c tanh(alpha_dot / v_s) + b alpha_dot

``a_P`` is the handle's acceleration (m/s^2), which carries the velocity-product (Coriolis) terms
of the point mass exactly; ``I_d`` lumps each half disk, the upper parts of its parallelogram and
the motor's reflected rotor inertia; ``tanh`` smooths the Coulomb friction below the stiction speed
``v_s`` so that a feed-forward fades out at rest. The model is linear in (m_P, I_d, F_c, b), which is
what a practitioner identifies by least squares from excitation data (``device.identification``).
Gravity is the static compensator's business (``model.statics``), not this model's.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.errors import DeltaInputError
from delta_gym.model.kinematics import jacobian
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams

#: Default stiction speed of the smoothed Coulomb term (rad/s).
STICTION_SPEED_RADPS = 0.2
#: Parameter names, in the order of ``regressor``'s columns.
PARAMETERS = ("platform_mass_kg", "disk_inertia_kgm2", "coulomb_nm", "viscous_nms")


@dataclass(frozen=True)
class LumpedDynamics:
    """The four lumped parameters of the model (module docstring), SI units, all >= 0."""

    platform_mass_kg: float
    disk_inertia_kgm2: float
    coulomb_nm: float
    viscous_nms: float
    stiction_speed_radps: float = STICTION_SPEED_RADPS

    def __post_init__(self) -> None:
        for name in (*PARAMETERS, "stiction_speed_radps"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise DeltaInputError(f"LumpedDynamics.{name} must be finite and >= 0, got {value!r}")
        if self.stiction_speed_radps == 0:
            raise DeltaInputError("LumpedDynamics.stiction_speed_radps must be positive")

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, name) for name in PARAMETERS])

    def torque(
        self,
        alpha: ArrayLike,
        alpha_dot: ArrayLike,
        alpha_ddot: ArrayLike,
        handle_acc_mps2: ArrayLike,
        params: DeltaParams = DEFAULT_PARAMS,
    ) -> np.ndarray:
        """tau_dyn (N m), shape (..., 3), for the joint state and handle acceleration (..., 3)."""
        return regressor(alpha, alpha_dot, alpha_ddot, handle_acc_mps2, self.stiction_speed_radps, params) @ (
            self.as_array()
        )

    def write(self, path: str | Path, **extra: object) -> Path:
        """A JSON file ``{"dynamics": {...}, <extra>}`` that ``load_dynamics`` reads."""
        import json

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"dynamics": asdict(self), **extra}, indent=2) + "\n")
        return path


def load_dynamics(path: str | Path | None = None) -> LumpedDynamics:
    """Lumped dynamics of a file written by ``LumpedDynamics.write`` (default: the shipped
    ``delta_gym/data/dynamics.json``, identified by ``delta-gym identify``)."""
    import json

    if path is None:
        from importlib import resources

        text = (resources.files("delta_gym") / "data" / "dynamics.json").read_text()
    else:
        text = Path(path).read_text()
    try:
        data = json.loads(text)["dynamics"]
        return LumpedDynamics(**data)
    except (KeyError, TypeError, json.JSONDecodeError) as exc:
        raise DeltaInputError(f"not a dynamics file ({exc}): {path or 'the shipped dynamics.json'}") from exc


def regressor(
    alpha: ArrayLike,
    alpha_dot: ArrayLike,
    alpha_ddot: ArrayLike,
    handle_acc_mps2: ArrayLike,
    stiction_speed_radps: float = STICTION_SPEED_RADPS,
    params: DeltaParams = DEFAULT_PARAMS,
) -> np.ndarray:
    """Y of shape (..., 3, 4) with tau_dyn = Y theta, theta = (m_P, I_d, F_c, b) (``PARAMETERS``)."""
    alpha = np.asarray(alpha, dtype=float)
    qd = np.asarray(alpha_dot, dtype=float)
    qdd = np.asarray(alpha_ddot, dtype=float)
    acc = np.asarray(handle_acc_mps2, dtype=float)
    jac = jacobian(alpha, params)
    jt_a = np.einsum("...ki,...k->...i", jac, acc)
    return np.stack([jt_a, qdd, np.tanh(qd / stiction_speed_radps), qd], axis=-1)

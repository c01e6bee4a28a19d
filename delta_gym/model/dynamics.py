"""A lumped dynamic model of the delta for feed-forward: a point mass at the handle, a rotary inertia
per disk, and Coulomb plus viscous friction per joint.

    tau_dyn = m_P J^T a_P + I_d alpha_ddot + F_c tanh(alpha_dot / v_s) + b alpha_dot

``a_P`` is the handle's acceleration (m/s^2), which carries the velocity-product (Coriolis) terms
of the point mass exactly; ``I_d`` lumps each half disk, the upper parts of its parallelogram and
the motor's reflected rotor inertia; ``tanh`` smooths the Coulomb friction below the stiction speed
``v_s`` so that a feed-forward fades out at rest. The model is linear in (m_P, I_d, F_c, b), which is
what a practitioner identifies by least squares from excitation data (``firmware.identification``).
Gravity is the static compensator's business (``model.statics``), not this model's.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.errors import DeltaInputError
from delta_gym.model.kinematics import disk_tangents, jacobian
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


def mass_matrix(alpha: ArrayLike, params: DeltaParams = DEFAULT_PARAMS, rotor_inertia_kgm2: float = 0.0) -> np.ndarray:
    """The closed chain's joint-space inertia M(alpha) (kg m^2, (..., 3, 3)) in closed form.

    Each half disk (a thin plate, m_d R^2 / 2 about its pivot) and its upper short link (m_s at B_i,
    R from the pivot) turn with their joint; the platform and the lower short links translate with
    the handle (m J^T J); each parallelogram's two bars move as one uniform rod from B_i to C_i, whose
    kinetic energy is exactly m/6 (|v_B|^2 + v_B . v_C + |v_C|^2), with v_B = w_i alpha_dot_i and v_C
    = J alpha_dot. ``rotor_inertia_kgm2`` (the motor's, reflected to the disk) adds to the diagonal.
    Only the bars' spin about their own axes (slender rods) is left out."""
    alpha = np.asarray(alpha, dtype=float)
    p = params
    jac = jacobian(alpha, p)
    w = disk_tangents(alpha, p)  # (..., 3 limbs, 3 xyz)
    m_rod = 2.0 * p.long_link_mass_kg
    R2 = p.disk_radius_m**2
    diag = p.disk_mass_kg * R2 / 2 + p.short_link_mass_kg * R2 + m_rod * R2 / 3 + rotor_inertia_kgm2
    m_trans = p.platform_mass_kg + 3 * p.short_link_mass_kg + 3 * m_rod / 3
    jtj = np.einsum("...ki,...kj->...ij", jac, jac)
    wj = np.einsum("...ik,...kj->...ij", w, jac)  # row i: w_i^T J
    return diag * np.eye(3) + m_trans * jtj + (m_rod / 6) * (wj + np.swapaxes(wj, -1, -2))


def kinetic_energy_gradient(
    alpha: ArrayLike,
    alpha_dot: ArrayLike,
    params: DeltaParams = DEFAULT_PARAMS,
    rotor_inertia_kgm2: float = 0.0,
    step_rad: float = 1e-6,
) -> np.ndarray:
    """dT/dalpha (N m, (3,)) at one pose, T = 1/2 alpha_dot^T M(alpha) alpha_dot: the velocity-product
    term of the generalised momentum's rate, by central differences of ``mass_matrix``."""
    alpha = np.asarray(alpha, dtype=float).reshape(3)
    qd = np.asarray(alpha_dot, dtype=float).reshape(3)
    poses = np.concatenate([alpha + step_rad * np.eye(3), alpha - step_rad * np.eye(3)])
    m = mass_matrix(poses, params, rotor_inertia_kgm2)
    t = 0.5 * np.einsum("i,nij,j->n", qd, m, qd)
    return (t[:3] - t[3:]) / (2 * step_rad)

"""A practitioner's hand-made residual: friction and inertia feed-forward from a model."""

from __future__ import annotations

import numpy as np

from delta_gym.device.drive import DriveParams
from delta_gym.envs.observation import ObservationLayout
from delta_gym.model.kinematics import jacobian
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams


class FeedforwardController:
    """What a practitioner would add by hand: friction and inertia feed-forward from a model.

    Residual = Coulomb friction (``tanh`` of the estimated joint speed, so that it fades out at rest)
    plus viscous friction, both from the drive's datasheet values, plus ``inertia_gain`` times a
    lumped joint-space inertia M(alpha) = J^T m J + I_disk (+ rotor) applied to the estimated joint
    acceleration. Only part of the inertia can be cancelled from encoder-derived accelerations before
    the loop goes unstable (the estimate lags and is noisy), hence the gain below one: a sweep on
    training seeds 0-3 of DeltaHaptic-v0 gave free-space RMS 0.92 N (calibrated alone), 0.96 (friction
    only), 0.83 / 0.75 / 0.67 / 0.89 N at gains 0.3 / 0.6 / 0.8 / 1.0; 0.7 keeps a margin from the edge.
    """

    def __init__(
        self,
        compensator: str = "calibrated",
        inertia_gain: float = 0.7,
        residual_limit_nm: float = 0.5,
        params: DeltaParams = DEFAULT_PARAMS,
        name: str | None = None,
    ) -> None:
        drive = DriveParams()
        self.compensator = compensator
        self.force_sensor = False
        self.residual_law = None
        self.layout = ObservationLayout(drive.joint_torque_limit_nm)
        self.inertia_gain = inertia_gain
        self.residual_limit_nm = residual_limit_nm
        self.params = params
        self.coulomb_nm = drive.joint_coulomb_nm
        self.viscous_nms = drive.joint_viscous_nms
        self.stiction_speed_radps = 0.2
        self.moving_mass_kg = params.platform_mass_kg + 3 * params.parallelogram_mass_kg / 2
        self.disk_inertia_kgm2 = params.disk_mass_kg * params.disk_radius_m**2 / 2 + drive.reflected_inertia_kgm2
        self.name = name or f"{compensator}+feedforward"

    def act(self, observation: np.ndarray) -> np.ndarray:
        obs = self.layout.decode(observation)
        alpha, alpha_dot, alpha_ddot = obs["alpha_rad"], obs["alpha_dot_radps"], obs["alpha_ddot_radps2"]
        tau = self.coulomb_nm * np.tanh(alpha_dot / self.stiction_speed_radps) + self.viscous_nms * alpha_dot
        jac = jacobian(alpha, self.params)
        inertia = self.moving_mass_kg * jac.T @ jac + self.disk_inertia_kgm2 * np.eye(3)
        tau = tau + self.inertia_gain * inertia @ alpha_ddot
        return np.clip(tau / self.residual_limit_nm, -1.0, 1.0).astype(np.float32)

    def reset(self) -> None:
        pass

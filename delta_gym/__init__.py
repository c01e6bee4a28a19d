"""delta_gym: simulator and learning benchmark for cable-driven delta haptic devices."""

from delta_gym.errors import DeltaInputError, SimulationError, SingularPoseError, UnreachablePoseError
from delta_gym.model.kinematics import forward_kinematics, inverse_kinematics, jacobian, passive_angles
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import GravityCompensator, LumpedMasses

__all__ = [
    "DEFAULT_PARAMS",
    "ENV_IDS",
    "DeltaInputError",
    "DeltaParams",
    "GravityCompensator",
    "LumpedMasses",
    "SimulationError",
    "SingularPoseError",
    "UnreachablePoseError",
    "forward_kinematics",
    "inverse_kinematics",
    "jacobian",
    "passive_angles",
]
__version__ = "0.1.0"

from delta_gym.envs.registration import ENV_IDS, register_envs  # noqa: E402

register_envs()

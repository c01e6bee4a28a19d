"""delta_gym: simulator and learning benchmark for cable-driven delta haptic devices."""

from delta_gym.errors import DeltaInputError, SimulationError, SingularPoseError, UnreachablePoseError
from delta_gym.kinematics import forward_kinematics, inverse_kinematics, jacobian, passive_angles
from delta_gym.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.statics import GravityCompensator, LumpedMasses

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

from delta_gym.registration import ENV_IDS, register_envs  # noqa: E402

register_envs()

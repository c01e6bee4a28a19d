"""Deprecated alias of ``delta_gym.checks.validation`` (the module moved there; ``run_validation`` and
``ValidationResult`` to ``delta_gym.checks.suite``, the holding gains to ``delta_gym.firmware.calibration``);
goes in the next release."""

from delta_gym import deprecation
from delta_gym.checks import validation as _moved
from delta_gym.checks.suite import ValidationResult, run_validation
from delta_gym.firmware.calibration import HOLD_KD_NMS_PER_RAD, HOLD_KI_NM_PER_RAD_S, HOLD_KP_NM_PER_RAD

__getattr__, __dir__, __all__ = deprecation.moved(__name__, _moved)
__all__ += ["HOLD_KD_NMS_PER_RAD", "HOLD_KI_NM_PER_RAD_S", "HOLD_KP_NM_PER_RAD", "ValidationResult", "run_validation"]

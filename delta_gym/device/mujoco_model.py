"""Deprecated alias of ``delta_gym.checks.mujoco_model`` (the module moved there); goes in the next release."""

from delta_gym import deprecation
from delta_gym.checks import mujoco_model as _moved

__getattr__, __dir__, __all__ = deprecation.moved(__name__, _moved)

"""Deprecated alias of ``delta_gym.firmware.dynamics_law`` (the module moved there); goes in the next release."""

from delta_gym import deprecation
from delta_gym.firmware import dynamics_law as _moved

__getattr__, __dir__, __all__ = deprecation.moved(__name__, _moved)

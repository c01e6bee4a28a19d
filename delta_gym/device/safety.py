"""Deprecated alias of ``delta_gym.firmware.safety`` (the module moved there); goes in the next release."""

from delta_gym import deprecation
from delta_gym.firmware import safety as _moved

__getattr__, __dir__, __all__ = deprecation.moved(__name__, _moved)

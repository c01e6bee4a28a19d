"""Deprecated alias of ``delta_gym.checks.comparison`` (the module moved there); goes in the next release."""

from delta_gym import deprecation
from delta_gym.checks import comparison as _moved

__getattr__, __dir__, __all__ = deprecation.moved(__name__, _moved)

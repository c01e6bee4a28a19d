"""Gymnasium environments of the simulated device: ``DeltaHapticEnv`` and its registered ids.

``DeltaHapticEnv`` is imported lazily, so that ``import delta_gym`` (which registers the ids) does
not load PyBullet.
"""

from __future__ import annotations

from typing import Any

from delta_gym.envs.registration import ENV_IDS, MAX_EPISODE_STEPS, register_envs

__all__ = ["ENV_IDS", "MAX_EPISODE_STEPS", "DeltaHapticEnv", "register_envs"]


def __getattr__(name: str) -> Any:
    if name == "DeltaHapticEnv":
        from delta_gym.envs.haptic_env import DeltaHapticEnv

        return DeltaHapticEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

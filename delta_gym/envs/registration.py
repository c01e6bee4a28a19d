"""Gymnasium ids of the delta_gym environments, registered when ``delta_gym`` is imported."""

from __future__ import annotations

import gymnasium as gym

#: Control steps of an episode on the defaults (4 s at 100 Hz). The ids register no fixed limit:
#: each env truncates itself after round(episode_s * control_hz) steps (``max_episode_steps``).
MAX_EPISODE_STEPS = 400

ENV_IDS: dict[str, dict] = {
    "DeltaHaptic-v0": {"task": "free"},
    "DeltaHapticWall-v0": {"task": "wall"},
    "DeltaHapticHold-v0": {"task": "hold"},
    "DeltaHapticRandomized-v0": {"task": "free", "randomize": True},
}


def register_envs() -> None:
    """Register every id in ENV_IDS (idempotent)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="delta_gym.envs.haptic_env:DeltaHapticEnv",
            kwargs=kwargs,
        )

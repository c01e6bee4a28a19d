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
    # The soft boundary keeps exploration alive: 2 % of SAC's training episodes failed with it, 29 % without.
    "DeltaHapticMix-v0": {"task": "mix", "randomize": True, "soft_boundary": True},
}


#: Prefix of the ids as ``gym.make`` takes them from a fresh interpreter ("delta_gym:DeltaHaptic-v0").
PREFIX = "delta_gym:"


def register_envs() -> None:
    """Register every id in ENV_IDS (idempotent), also under ``delta_gym:<id>``: ``gym.make``
    strips that prefix itself, but tools that look the id up in the registry first
    (rl-baselines3-zoo's ``--env delta_gym:DeltaHaptic-v0``) need it as a key."""
    for env_id, kwargs in ENV_IDS.items():
        for key in (env_id, PREFIX + env_id):
            if key not in gym.registry:
                gym.register(id=key, entry_point="delta_gym.envs.haptic_env:DeltaHapticEnv", kwargs=dict(kwargs))

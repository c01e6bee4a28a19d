"""Training of residual policies: stable-baselines3 on the delta_gym envs, hyperparameters in the
rl-baselines3-zoo format (shipped as package data), zoo-compatible callbacks and Optuna sweeps.

Needs the ``[train]`` extra (stable-baselines3, torch, tensorboard, pyyaml); sweeps also need the
``[sweep]`` extra (optuna; psycopg for a PostgreSQL storage). Entry points: ``delta-gym train``,
``delta-gym sweep``; ``python -m rl_zoo3.train ... -conf`` with ``hyperparams_path(algo)``.
"""

from __future__ import annotations

from delta_gym.training.hyperparams_file import ALGORITHMS, hyperparams_path, load_hyperparams

__all__ = ["ALGORITHMS", "hyperparams_path", "load_hyperparams"]

"""Train a residual policy: a thin entry over the package's trainer (``delta-gym train``).

    python training/train.py --env DeltaHaptic-v0 --algo sac --seed 0

is exactly ``delta-gym train --env DeltaHaptic-v0 --algo sac --seed 0``: the trainer lives in
``delta_gym.training`` (so a wheel user has it too) and reads the shipped hyperparameters, in the
rl-baselines3-zoo format (``delta_gym/training/hyperparams/<algo>.yml``). It sits on the package,
not on the zoo, because it evaluates on fixed held-out seeds, saves the best model with its own
observation statistics and writes the policy file format that ``delta-gym bench --policy`` reads;
the zoo reads the same files (``python -m rl_zoo3.train ... -conf``) for its own workflow.
"""

from __future__ import annotations

from delta_gym.training.train import EVAL_SEED_BASE, load_hyperparams, make_env_fn, train, zero_last_layer

__all__ = ["EVAL_SEED_BASE", "load_hyperparams", "main", "make_env_fn", "train", "zero_last_layer"]


def main(argv: list[str] | None = None) -> int:
    """``delta-gym train`` with these arguments."""
    from delta_gym.cli import main as cli_main

    return cli_main(["train", *(argv if argv is not None else __import__("sys").argv[1:])])


if __name__ == "__main__":
    raise SystemExit(main())

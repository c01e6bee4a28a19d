"""Score a saved residual policy in the compensation-quality benchmark: a thin entry over
``delta-gym bench --policy``.

    python training/evaluate.py runs/DeltaHaptic-v0_sac_seed0/policy.zip [--episodes 4] [--out DIR] [--quick]

The policy (ours, or an rl-baselines3-zoo run: ``logs/sac/DeltaHaptic-v0_1``) is scored next to
none / analytic / calibrated / exact-statics on the same held-out motions, with its normalisation.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("policy", help="policy zip or run folder (delta-gym train or rl_zoo3.train)")
    parser.add_argument("--episodes", type=int, default=4, help="held-out episodes per speed class")
    parser.add_argument("--out", default=None, help="output directory (default: <policy dir>/bench)")
    parser.add_argument("--quick", action="store_true", help="tiny sizes: a smoke run")
    args = parser.parse_args(argv)

    from delta_gym.cli import main as cli_main

    policy = Path(args.policy)
    out = Path(args.out) if args.out else (policy if policy.is_dir() else policy.parent) / "bench"
    extra = ["--quick"] if args.quick else ["--episodes", str(args.episodes)]
    return cli_main(["bench", "--policy", str(policy), "--out", str(out), *extra])


if __name__ == "__main__":
    raise SystemExit(main())

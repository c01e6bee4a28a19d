"""Evaluate a saved residual policy through the compensation-quality benchmark.

    python training/evaluate.py runs/DeltaHaptic-v0_sac_seed0/policy.zip [--episodes 4] [--out DIR]

Runs ``delta_gym.benchmark.run_benchmark`` with this policy in the place of the shipped one, so the
policy is scored next to none / analytic / calibrated / exact-statics on the same held-out motions.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("policy", help="policy.zip written by training/train.py")
    parser.add_argument("--episodes", type=int, default=4, help="held-out episodes per speed class")
    parser.add_argument("--out", default=None, help="output directory (default: <policy dir>/bench)")
    parser.add_argument("--quick", action="store_true", help="tiny sizes: a smoke run")
    args = parser.parse_args(argv)

    from delta_gym.bench.compensation import BenchConfig, run_benchmark

    policy = Path(args.policy)
    out = Path(args.out) if args.out else policy.parent / "bench"
    cfg = BenchConfig.quick() if args.quick else BenchConfig(episodes=args.episodes)
    run_benchmark(out, cfg, policy=policy)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``letgo-friction``: the let-go guard on devices with less or more Coulomb friction than the
controllers' models hold."""

from __future__ import annotations

import argparse
import json

from delta_gym.cli.args import finite_float, positive_int
from delta_gym.cli.common import add_jobs, add_out, check_outputs


def cmd_letgo_friction(args: argparse.Namespace) -> int:
    """Each controller's released-handle speed on devices whose Coulomb friction is scaled."""
    out = check_outputs(args)
    from delta_gym.bench.config import BenchConfig
    from delta_gym.bench.friction import LETGO_GUARD_MMPS, letgo_by_friction
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.friction import letgo_friction_png, letgo_friction_table

    cfg = BenchConfig(letgo_episodes=args.episodes)
    with rich_progress(not args.no_progress) as progress:
        results = letgo_by_friction(args.controllers, args.scales, cfg, jobs=args.jobs, progress=progress)
    console().print(letgo_friction_table(results, LETGO_GUARD_MMPS))
    png = letgo_friction_png(results, out / "letgo_friction.png", LETGO_GUARD_MMPS)
    data = {
        "episodes": args.episodes,
        "guard_mmps": LETGO_GUARD_MMPS,
        "controllers": {name: {f"{s:g}": r for s, r in per.items()} for name, per in results.items()},
    }
    (out / "letgo_friction.json").write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {png} and {out / 'letgo_friction.json'}")
    return 0


def add_letgo_friction(sub: argparse._SubParsersAction) -> None:
    from delta_gym.bench.friction import FRICTION_SCALES, LETGO_EPISODES, SENSORLESS_CONTROLLERS

    p = sub.add_parser(
        "letgo-friction",
        help="released-handle speed on devices with scaled Coulomb friction, the controllers' models nominal",
    )
    add_out(p)
    p.add_argument(
        "--controllers",
        nargs="+",
        default=list(SENSORLESS_CONTROLLERS),
        help="benchmark controller names, policy zips, run folders or exported controller folders"
        " (default: the benchmark's sensorless controllers)",
    )
    p.add_argument(
        "--scales",
        type=finite_float,
        nargs="+",
        default=list(FRICTION_SCALES),
        help="the device's Coulomb friction, motor and bearing, over the nominal one",
    )
    p.add_argument("--episodes", type=positive_int, default=LETGO_EPISODES, help="let-go episodes per point")
    add_jobs(p)
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_letgo_friction)

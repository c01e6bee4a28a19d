"""``letgo-friction``: the let-go guard on devices with less or more Coulomb friction than the
controllers' models hold."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from delta_gym.cli.args import finite_float, positive_int
from delta_gym.cli.common import add_jobs, add_out, add_trust, check_outputs, warn_untrusted_policy


def cmd_letgo_friction(args: argparse.Namespace) -> int:
    """Each controller's released-handle speed on devices whose Coulomb friction is scaled."""
    out = check_outputs(args)
    from delta_gym.bench.config import FRICTION_LETGO_EPISODES, FRICTION_SCALES
    from delta_gym.bench.friction import LETGO_GUARD_MMPS, letgo_by_friction, letgo_config, sensorless_controllers
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.friction import letgo_friction_png, letgo_friction_table

    controllers = args.controllers or sensorless_controllers()
    for spec in controllers:
        if Path(spec).exists():
            warn_untrusted_policy(args, spec)
    cfg = letgo_config(args.episodes or FRICTION_LETGO_EPISODES, held_out=args.held_out)
    with rich_progress(not args.no_progress) as progress:
        scales = args.scales or FRICTION_SCALES
        results = letgo_by_friction(controllers, scales, cfg, jobs=args.jobs, progress=progress, identify=args.identify)
    con = console()
    con.print(letgo_friction_table(results, LETGO_GUARD_MMPS, args.identify))
    if args.identify:
        per = next(iter(results.values()))
        found = ", ".join(f"x{s:g}: {p['identified_friction_scale']:.3f}" for s, p in per.items())
        con.print(f"identified Coulomb friction over the shipped model's, by device: {found}")
    png = letgo_friction_png(results, out / "letgo_friction.png", LETGO_GUARD_MMPS, args.identify)
    data = {
        "episodes": cfg.letgo_count,
        "seed_base": cfg.seed_base,
        "guard_mmps": LETGO_GUARD_MMPS,
        "identified": args.identify,
        "controllers": {name: {f"{s:g}": r for s, r in per.items()} for name, per in results.items()},
    }
    (out / "letgo_friction.json").write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    print(f"wrote {png} and {out / 'letgo_friction.json'}")
    return 0


def add_letgo_friction(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "letgo-friction",
        help="released-handle speed on devices with scaled Coulomb friction, the controllers' models nominal",
    )
    add_out(p)
    p.add_argument(
        "--controllers",
        nargs="+",
        default=None,
        help="benchmark controller names, policy zips, run folders or exported controller folders"
        " (default: the benchmark's controllers that read the virtual force sensor and no force sensor)",
    )
    p.add_argument(
        "--scales",
        type=finite_float,
        nargs="+",
        default=None,
        help="the device's Coulomb friction, motor and bearing, over the nominal one"
        " (default: bench.config.FRICTION_SCALES, x0.5-1.15)",
    )
    p.add_argument(
        "--episodes",
        type=positive_int,
        default=None,
        help="let-go episodes per point (default: bench.config.FRICTION_LETGO_EPISODES)",
    )
    p.add_argument(
        "--held-out",
        action="store_true",
        help="the benchmark's held-out seeds (default: the diagnostics' training seeds, to choose on)",
    )
    p.add_argument(
        "--identify",
        action="store_true",
        help="identify each device's friction first (the firmware's identification, as on a real device) and"
        " give it to each controller's friction models: the virtual force sensor's, times the controller's own"
        " margin, and an identified-dynamics 1 kHz law's (the fitted law's) feed-forward",
    )
    add_trust(p)
    add_jobs(p)
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_letgo_friction)

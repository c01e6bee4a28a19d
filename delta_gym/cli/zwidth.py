"""The Z-width's diagnostics: ``zwidth-scan`` (the buzz over a grid of stiffnesses) and ``zwidth-depths``
(the benchmark's bisection with the taps at several depths, into a floor or a ceiling)."""

from __future__ import annotations

import argparse
import json

from delta_gym.cli.args import finite_float, int_at_least
from delta_gym.cli.common import add_jobs, add_out, check_outputs
from delta_gym.errors import DeltaInputError

# --- zwidth-scan ----------------------------------------------------------------------------------


def cmd_zwidth_scan(args: argparse.Namespace) -> int:
    """The buzz of a tapped wall over a grid of stiffnesses: what the Z-width bisection steps through."""
    out = check_outputs(args)
    import numpy as np

    from delta_gym.bench.compensation import buzz_scans
    from delta_gym.bench.zwidth import ZWidthConfig
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.zwidth import buzz_scan_png, buzz_scan_table

    if not args.k_max > args.k_min > 0:
        raise DeltaInputError(f"need 0 < --k-min < --k-max, got {args.k_min} and {args.k_max}")
    base = ZWidthConfig()
    cfg = ZWidthConfig(
        dampings_nspm=tuple(args.dampings),
        hold_s=base.hold_s if args.hold_s is None else args.hold_s,
        episode_s=base.episode_s if args.episode_s is None else args.episode_s,
    )
    ks = [float(k) for k in np.geomspace(args.k_min, args.k_max, args.points).round(0)]
    with rich_progress(not args.no_progress) as progress:
        scans = buzz_scans(args.controllers, ks, cfg, jobs=args.jobs, progress=progress)
    console().print(buzz_scan_table(scans, ks, cfg.buzz_limit_n))
    png = buzz_scan_png(scans, ks, cfg.buzz_limit_n, out / "zwidth_scan.png")
    data = {"config": {"hold_s": cfg.hold_s, "episode_s": cfg.episode_s}, "stiffnesses_npm": ks, "buzz_n": scans}
    (out / "zwidth_scan.json").write_text(json.dumps(data, indent=2, default=str) + "\n")
    print(f"wrote {png} and {out / 'zwidth_scan.json'}")
    return 0


def _add_zwidth_controllers(p: argparse.ArgumentParser) -> None:
    """The ``--controllers`` of the Z-width diagnostics: benchmark controller names, the static three by default."""
    p.add_argument(
        "--controllers",
        nargs="+",
        default=["analytic", "calibrated", "exact-statics"],
        help="benchmark controller names (default: analytic calibrated exact-statics)",
    )


def add_zwidth_scan(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("zwidth-scan", help="buzz of a tapped wall over a grid of stiffnesses (what Z-width bisects)")
    add_out(p)
    _add_zwidth_controllers(p)
    p.add_argument("--k-min", type=finite_float, default=15_000.0, help="smallest stiffness (N/m)")
    p.add_argument("--k-max", type=finite_float, default=60_000.0, help="largest stiffness (N/m)")
    p.add_argument("--points", type=int_at_least(2), default=10, help="stiffnesses, log-spaced")
    p.add_argument("--dampings", type=finite_float, nargs="+", default=[0.0, 5.0], help="wall dampings (N s/m)")
    p.add_argument("--hold-s", type=finite_float, default=None, help="tap hold time (default: the benchmark's)")
    p.add_argument("--episode-s", type=finite_float, default=None, help="tapping episode (default: the benchmark's)")
    add_jobs(p)
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_zwidth_scan)


# --- zwidth-depths --------------------------------------------------------------------------------


def cmd_zwidth_depths(args: argparse.Namespace) -> int:
    """The benchmark's Z-width with the taps at each of several depths, and pooled over them."""
    out = check_outputs(args)
    from delta_gym.bench.compensation import z_width_by_depth
    from delta_gym.bench.zwidth import ZWidthConfig
    from delta_gym.operator.tasks import TAP_WALLS
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.zwidth import z_width_depth_png, z_width_depth_table

    bench = ZWidthConfig()
    cfg = ZWidthConfig(dampings_nspm=tuple(args.dampings), tap_direction=args.direction)
    depths = [1e-3 * d for d in args.depths_mm]
    wall = TAP_WALLS[args.direction]
    with rich_progress(not args.no_progress) as progress:
        spread = z_width_by_depth(args.controllers, depths, cfg, jobs=args.jobs, progress=progress)
    console().print(z_width_depth_table(spread, wall))
    bench_depth = bench.tap_depths_m[0] if args.direction == bench.tap_direction else None  # the benchmark's own taps
    png = z_width_depth_png(spread, out / "zwidth_depths.png", benchmark_depth_m=bench_depth, wall=wall)
    per_controller = {
        name: {
            f"{b:g}": {
                "depths_m": {f"{d:g}": list(br) for d, br in got["depths"].items()},
                "pooled": list(got["pooled"]),
                "median": got["median"],
                "median_ci95": got["median_ci95"],
            }
            for b, got in per.items()
        }
        for name, per in spread.items()
    }
    data = {"direction": args.direction, "controllers": per_controller}
    (out / "zwidth_depths.json").write_text(json.dumps(data, indent=2, default=str) + "\n")
    print(f"wrote {png} and {out / 'zwidth_depths.json'}")
    return 0


def add_zwidth_depths(sub: argparse._SubParsersAction) -> None:
    from delta_gym.operator.tasks import TAP_DIRECTIONS

    p = sub.add_parser(
        "zwidth-depths", help="the benchmark's Z-width with the taps at each of several depths, and pooled over them"
    )
    add_out(p)
    _add_zwidth_controllers(p)
    p.add_argument(
        "--depths-mm", type=finite_float, nargs="+", default=[8.0, 9.0, 10.0, 11.0, 12.0], help="tap depths (mm)"
    )
    p.add_argument("--dampings", type=finite_float, nargs="+", default=[0.0, 5.0], help="wall dampings (N s/m)")
    p.add_argument(
        "--direction",
        choices=tuple(TAP_DIRECTIONS),
        default="down",
        help="tap down into a floor (the benchmark's) or up into a ceiling",
    )
    add_jobs(p)
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_zwidth_depths)

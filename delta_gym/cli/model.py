"""The model's commands: ``workspace``, ``paper``, ``bench-model`` and ``urdf``."""

from __future__ import annotations

import argparse
import json

from delta_gym.cli.args import (
    finite_float,
    int_at_least,
)
from delta_gym.cli.common import (
    add_out,
    add_params,
    check_outputs,
    params_of,
    write_json,
)

# --- workspace -----------------------------------------------------------------------------------


def cmd_workspace(args: argparse.Namespace) -> int:
    """Sweep the workspace, save the figures and print the summary table."""
    out = check_outputs(args)
    from delta_gym.model.workspace import DEFAULT_JOINT_RESOLUTION, compute_workspace
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.workspace import save_workspace_figures, workspace_table

    res = args.resolution if args.resolution is not None else DEFAULT_JOINT_RESOLUTION
    grid = args.grid_resolution if args.grid_resolution is not None else max(8, round(1.125 * res))
    with rich_progress(not args.no_progress) as progress:
        result = compute_workspace(params_of(args), joint_resolution=res, grid_resolution=grid, progress=progress)
    files = save_workspace_figures(result, out)
    (out / "workspace.json").write_text(json.dumps(result.summary(), indent=2))
    con = console()
    con.print(workspace_table(result, res))
    for path in [*files.values(), out / "workspace.json"]:
        con.print(f"wrote {path}")
    return 0


def add_workspace(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("workspace", help="workspace point cloud, volume, inscribed cube/sphere, cond(J) map")
    add_out(p)
    p.add_argument(
        "--resolution",
        type=int_at_least(4),
        default=None,
        help="joint-sweep points per joint (default: delta_gym.workspace.DEFAULT_JOINT_RESOLUTION = 64)",
    )
    p.add_argument(
        "--grid-resolution", type=int_at_least(4), default=None, help="Cartesian cells per axis (default 1.125 x res.)"
    )
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    add_params(p)
    p.set_defaults(func=cmd_workspace)


# --- paper ---------------------------------------------------------------------------------------


def cmd_paper(args: argparse.Namespace) -> int:
    """Analytic torques of the paper's Figs. 7-9: CSV, one PNG per force, printed at 0 and 10 deg."""
    out = check_outputs(args)
    from delta_gym.report.console import console
    from delta_gym.report.paper import paper_table, write_paper

    torques, files = write_paper(out, params_of(args))
    con = console()
    con.print(paper_table(torques))
    for path in files.values():
        con.print(f"wrote {path}")
    return 0


def add_paper(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("paper", help="analytic torques of the paper's Figs. 7-9 (CSV + PNGs)")
    add_out(p)
    add_params(p)
    p.set_defaults(func=cmd_paper)


# --- bench-model ---------------------------------------------------------------------------------


def cmd_bench_model(args: argparse.Namespace) -> int:
    """Speed and accuracy of the analytic model."""
    check_outputs(args, out_dir=False)
    from delta_gym.bench.model_speed import ModelBenchConfig, as_json, run_model_benchmark
    from delta_gym.report.console import console
    from delta_gym.report.speed import model_speed_table

    config = ModelBenchConfig.quick() if args.quick else ModelBenchConfig()
    results = run_model_benchmark(config, params_of(args))
    con = console()
    con.print(
        model_speed_table(
            results, "delta_gym model benchmark" + (" (quick: timings not representative)" if args.quick else "")
        )
    )
    write_json(as_json(results, config), args.json, con)
    return 0


def add_bench_model(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-model", help="benchmark the analytic model (speed and accuracy)")
    p.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON")
    p.add_argument("--quick", action="store_true", help="small sizes: a smoke run, timings not representative")
    add_params(p)
    p.set_defaults(func=cmd_bench_model)


# --- urdf ----------------------------------------------------------------------------------------

#: DeltaParams fields that ``delta-gym urdf`` lets a user override (flag = field name with dashes).
URDF_OVERRIDES: tuple[tuple[str, str], ...] = (
    ("disk_radius_m", "half disk (capstan drum) radius R = |AB|, m"),
    ("base_radius_m", "disk pivot radius a = |OA|, m"),
    ("bar_length_m", "parallel bar length l, m"),
    ("platform_radius_m", "platform radius b = |CP|, m"),
    ("parallelogram_width_m", "short link length (parallelogram width), m"),
    ("disk_mass_kg", "half disk mass, kg"),
    ("long_link_mass_kg", "mass of one long bar, kg"),
    ("short_link_mass_kg", "mass of one short link, kg"),
    ("platform_mass_kg", "moving platform + handle mass, kg"),
    ("disk_centroid_m", "half disk centroid distance r from its pivot, m (default 4R/(3 pi))"),
)


def cmd_urdf(args: argparse.Namespace) -> int:
    """Write delta.urdf, delta_closures.json and delta_params.json (the geometry, which ``--params``
    of every command and ``gym.make(..., params=...)`` read back) for the default, ``--params`` or
    overridden geometry."""
    out = check_outputs(args)
    from rich.console import Console

    from delta_gym.device.description import write_description, write_params_file

    changes = {name: getattr(args, name) for name, _ in URDF_OVERRIDES if getattr(args, name) is not None}
    console = Console()
    params = params_of(args).replace(**changes)  # a DeltaInputError is one line and exit status 2
    files = [*write_description(out, params), write_params_file(out, params)]
    if changes:
        console.print("overrides: " + ", ".join(f"{k} = {v:g}" for k, v in changes.items()))
    for path in files:
        console.print(f"wrote {path}")
    return 0


def add_urdf(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("urdf", help="write the device's URDF and loop-closure file (optionally modified geometry)")
    add_out(p)
    for name, help_text in URDF_OVERRIDES:
        p.add_argument(
            "--" + name.replace("_", "-"), dest=name, type=finite_float, default=None, metavar="X", help=help_text
        )
    add_params(p)
    p.set_defaults(func=cmd_urdf)

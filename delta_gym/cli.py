"""``delta-gym`` command line: one small function per subcommand.

To add a subcommand, write ``def cmd_name(args) -> int`` (import heavy modules inside it, so that
``delta-gym --help`` stays fast), and a ``def add_name(subparsers)`` that builds its parser and calls
``set_defaults(func=cmd_name)``; then list the adder in ``SUBCOMMANDS``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path

DEFAULT_OUT_ROOT = Path("out")


def _out_dir(args: argparse.Namespace) -> Path:
    """``--out`` if given, else ``out/<subcommand>``."""
    return Path(args.out) if args.out is not None else DEFAULT_OUT_ROOT / args.command


def _add_out(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", metavar="DIR", default=None, help="output directory (default: out/<subcommand>)")


# --- workspace -----------------------------------------------------------------------------------


def cmd_workspace(args: argparse.Namespace) -> int:
    """Sweep the workspace, save the figures and print the summary table."""
    import json

    from rich.console import Console
    from rich.table import Table

    from delta_gym.workspace import DEFAULT_JOINT_RESOLUTION, compute_workspace, save_workspace_figures

    out = _out_dir(args)
    res = args.resolution or DEFAULT_JOINT_RESOLUTION
    result = compute_workspace(
        joint_resolution=res,
        grid_resolution=args.grid_resolution or max(8, round(1.125 * res)),
        progress=not args.no_progress,
    )
    files = save_workspace_figures(result, out)
    summary = result.summary()
    (out / "workspace.json").write_text(json.dumps(summary, indent=2))

    table = Table(title=f"Usable workspace (joints {res}^3, cell {summary['cell_size_mm']:.2f} mm)")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    rows = [
        ("volume", f"{result.volume_cm3:,.0f} cm^3"),
        ("home position (alpha = 0)", f"x = {summary['home_x_mm']:.1f} mm, cond(J) = {result.home_condition:.3f}"),
        ("cube centred on home, edge", f"{summary['cube_edge_mm']:.1f} mm"),
        ("sphere centred on home, radius", f"{summary['sphere_radius_mm']:.1f} mm"),
        (
            "best cube on the X axis, edge",
            f"{summary['axis_cube_edge_mm']:.1f} mm at x = {summary['axis_cube_center_x_mm']:.0f} mm",
        ),
        (
            "best sphere on the X axis, radius",
            f"{summary['axis_sphere_radius_mm']:.1f} mm at x = {summary['axis_sphere_center_x_mm']:.0f} mm",
        ),
        ("bounding box x", f"{summary['bbox_x_min_mm']:.0f} .. {summary['bbox_x_max_mm']:.0f} mm"),
        ("bounding box y", f"{summary['bbox_y_min_mm']:.0f} .. {summary['bbox_y_max_mm']:.0f} mm"),
        ("bounding box z", f"{summary['bbox_z_min_mm']:.0f} .. {summary['bbox_z_max_mm']:.0f} mm"),
        (
            "cond(J) min / median / max",
            f"{result.condition_min:.2f} / {result.condition_median:.2f} / {result.condition_max:.2f}",
        ),
    ]
    fractions = result.well_conditioned_fraction.items()
    rows += [(f"volume fraction cond(J) < {t:g}", f"{100 * f:.1f} %") for t, f in fractions]
    rows.append(("joint-sweep poses usable", f"{100 * result.sweep_fraction_usable:.1f} %"))
    for name, value in rows:
        table.add_row(name, value)
    console = Console()
    console.print(table)
    for path in [*files.values(), out / "workspace.json"]:
        console.print(f"wrote {path}")
    return 0


def add_workspace(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("workspace", help="workspace point cloud, volume, inscribed cube/sphere, cond(J) map")
    _add_out(p)
    p.add_argument(
        "--resolution",
        type=int,
        default=None,
        help="joint-sweep points per joint (default: delta_gym.workspace.DEFAULT_JOINT_RESOLUTION = 64)",
    )
    p.add_argument("--grid-resolution", type=int, default=None, help="Cartesian cells per axis (default 1.125 x res.)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.set_defaults(func=cmd_workspace)


# --- paper ---------------------------------------------------------------------------------------


def cmd_paper(args: argparse.Namespace) -> int:
    """Analytic torques of the paper's Figs. 7-9: CSV, one PNG per force, printed at 0 and 10 deg."""
    from rich.console import Console
    from rich.table import Table

    from delta_gym.paper import PAPER_ALPHA_RANGE_DEG, PAPER_FORCES_N, run_paper, table_at

    out = _out_dir(args)
    torques, files = run_paper(out)
    table = Table(title="Gravity-compensation torques, alpha_1 = alpha_2 = alpha_3, F = [0, 0, F] on the hand")
    for col in ("F (N)", "alpha (deg)", "tau1 (N m)", "tau2 (N m)", "tau3 (N m)"):
        table.add_column(col, justify="right")
    for force in PAPER_FORCES_N:
        for alpha in PAPER_ALPHA_RANGE_DEG:
            tau = table_at(torques, force, alpha)
            table.add_row(f"{force:g}", f"{alpha:g}", *(f"{t:+.4f}" for t in tau))
    console = Console()
    console.print(table)
    for path in files.values():
        console.print(f"wrote {path}")
    return 0


def add_paper(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("paper", help="analytic torques of the paper's Figs. 7-9 (CSV + PNGs)")
    _add_out(p)
    p.set_defaults(func=cmd_paper)


# --- bench-model ---------------------------------------------------------------------------------


def cmd_bench_model(args: argparse.Namespace) -> int:
    """Speed and accuracy of the analytic model."""
    from delta_gym.bench_model import main as bench_main

    bench_main(quick=args.quick, json_path=args.json)
    return 0


def add_bench_model(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-model", help="benchmark the analytic model (speed and accuracy)")
    p.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON")
    p.add_argument("--quick", action="store_true", help="small sizes: a smoke run, timings not representative")
    p.set_defaults(func=cmd_bench_model)


#: Parser builders, in the order of ``delta-gym --help``. Add new subcommands here.
SUBCOMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [add_paper, add_workspace, add_bench_model]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="delta-gym", description="Simulator and benchmark for a cable-driven 3-DOF delta haptic device."
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add in SUBCOMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``delta-gym`` console script; returns the exit status."""
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())

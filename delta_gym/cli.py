"""``delta-gym`` command line: one small function per subcommand.

To add a subcommand, write ``def cmd_name(args) -> int`` (import heavy modules inside it, so that
``delta-gym --help`` stays fast), and a ``def add_name(subparsers)`` that builds its parser and calls
``set_defaults(func=cmd_name)``; then list the adder in ``SUBCOMMANDS``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

DEFAULT_OUT_ROOT = Path("out")


def _out_dir(args: argparse.Namespace) -> Path:
    """``--out`` if given, else ``out/<subcommand>``."""
    return Path(args.out) if args.out is not None else DEFAULT_OUT_ROOT / args.command


def _add_out(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", metavar="DIR", default=None, help="output directory (default: out/<subcommand>)")


@contextlib.contextmanager
def c_stdout_to_stderr(active: bool = True) -> Iterator[None]:
    """Send everything written to file descriptor 1 (also by C code: PyBullet prints its URDF
    warnings there) to stderr while active, so that ``--json -`` leaves clean JSON on stdout."""
    if not active:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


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
    """Write delta.urdf and delta_closures.json for the default (or overridden) geometry."""
    from rich.console import Console

    from delta_gym.description import write_description
    from delta_gym.errors import DeltaInputError
    from delta_gym.params import DEFAULT_PARAMS

    changes = {name: getattr(args, name) for name, _ in URDF_OVERRIDES if getattr(args, name) is not None}
    console = Console()
    try:
        params = DEFAULT_PARAMS.replace(**changes)
    except DeltaInputError as exc:
        Console(stderr=True).print(f"[red]error:[/] {exc}")
        return 2
    files = write_description(_out_dir(args), params)
    if changes:
        console.print("overrides: " + ", ".join(f"{k} = {v:g}" for k, v in changes.items()))
    for path in files:
        console.print(f"wrote {path}")
    return 0


def add_urdf(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("urdf", help="write the device's URDF and loop-closure file (optionally modified geometry)")
    _add_out(p)
    for name, help_text in URDF_OVERRIDES:
        p.add_argument("--" + name.replace("_", "-"), dest=name, type=float, default=None, metavar="X", help=help_text)
    p.set_defaults(func=cmd_urdf)


# --- validate ------------------------------------------------------------------------------------


def validation_table(result: dict):
    """A rich Table of the figures of ``delta_gym.validate.run_validation``."""
    from rich.table import Table

    c, s, w = result["closure"], result["statics"], result["workspace_gap_nm"]
    table = Table(title="PyBullet device against the analytic model (friction-free drive)")
    table.add_column("check")
    table.add_column("value", justify="right")
    table.add_row(
        f"loop closure in fast motion ({c['duration_s']:g} s)",
        f"max {1e3 * c['max_closure_error_m']:.4f} mm, median {1e3 * c['median_closure_error_m']:.4f} mm",
    )
    table.add_row("  max handle speed", f"{c['max_handle_speed_mps']:.2f} m/s")
    table.add_row(
        f"static holding vs gravity_torque_truth ({s['n_poses']} poses)",
        f"max {1e3 * s['max_error_nm']:.4f} mN m, median {1e3 * s['median_error_nm']:.4f} mN m",
    )
    table.add_row("  paper compensator vs truth at those poses", f"max {1e3 * s['max_truth_vs_analytic_nm']:.2f} mN m")
    for force, per_joint in result["paper_max_diff_per_joint_nm"].items():
        fig = {"0": 7, "3": 8, "5": 9}.get(force)
        label = f"Fig. {fig}" if fig else "analytic vs simulated"
        table.add_row(
            f"{label}, F = {force} N: largest |analytic - simulated|",
            " / ".join(f"{1e3 * v:.2f}" for v in per_joint) + " mN m (joints 1/2/3)",
        )
    table.add_row(
        "workspace gap: compensator - truth (model)",
        f"max {1e3 * w['model_max_abs']:.2f} mN m, median {1e3 * w['model_median_abs']:.2f} mN m",
    )
    table.add_row("workspace gap: compensator - simulated holding", f"max {1e3 * w['sim_max_abs']:.2f} mN m")
    return table


def cmd_validate(args: argparse.Namespace) -> int:
    """Run delta_gym.validate.run_validation, print its figures, write its files."""
    import json

    from rich.console import Console

    from delta_gym.validate import run_validation

    to_stdout = args.json == "-"
    console = Console(stderr=to_stdout)
    with c_stdout_to_stderr(to_stdout):
        result = run_validation(_out_dir(args), quick=args.quick, progress=not args.no_progress)
    console.print(validation_table(result))
    for path in result["files"]:
        console.print(f"wrote {path}")
    console.print(f"wrote {_out_dir(args) / 'validation.json'}")
    if args.json is not None:
        text = json.dumps(result, indent=2)
        if to_stdout:
            sys.stdout.write(text + "\n")
        else:
            path = Path(args.json)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text + "\n")
            console.print(f"wrote {path}")
    return 0


def add_validate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="validate the PyBullet device against the analytic model (Figs. 7-9 etc.)")
    _add_out(p)
    p.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON ('-' = stdout)")
    p.add_argument("--quick", action="store_true", help="small sizes: a smoke run (about 10 s)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.set_defaults(func=cmd_validate)


# --- bench-sim -----------------------------------------------------------------------------------


def cmd_bench_sim(args: argparse.Namespace) -> int:
    """Speed of the PyBullet device and the solver's accuracy-versus-speed trade-off."""
    from delta_gym.bench_sim import main as bench_main

    bench_main(quick=args.quick, json_path=args.json, progress=not args.no_progress)
    return 0


def add_bench_sim(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-sim", help="benchmark the PyBullet device (steps/s, solver trade-off)")
    p.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON ('-' = stdout)")
    p.add_argument("--quick", action="store_true", help="small sizes: a smoke run, numbers not representative")
    p.add_argument("--no-progress", action="store_true", help="do not print the sweep's progress")
    p.set_defaults(func=cmd_bench_sim)


# --- calibrate -----------------------------------------------------------------------------------


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Record static holding data on the simulated device and identify the lumped masses."""
    from rich.console import Console
    from rich.table import Table

    from delta_gym.calibration import calibrate, write_calibration

    with c_stdout_to_stderr(False):
        result = calibrate(n_poses=args.poses, seed=args.seed, progress=not args.no_progress)
    path = write_calibration(
        result, Path(args.out) if args.out else DEFAULT_OUT_ROOT / "calibrate" / "calibration.json"
    )
    rms = 1e3 * result.residual_rms_nm
    table = Table(title=f"Lumped masses from {result.n_poses} holding poses (residual {rms:.1f} mN m RMS)")
    for col in ("parameter", "paper (2/3-1/3)", "calibrated", "exact split"):
        table.add_column(col, justify="right")
    for field, label in (
        ("disk_moment_kgm", "m_disk r (kg m)"),
        ("upper_mass_kg", "mass at B_i (kg)"),
        ("lower_mass_kg", "mass at P (kg)"),
    ):
        table.add_row(
            label, *(f"{getattr(m, field):.5f}" for m in (result.paper_masses, result.masses, result.exact_masses))
        )
    Console().print(table)
    Console().print(f"wrote {path} (use it with compensator='calibrated', calibration='{path}')")
    return 0


def add_calibrate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate", help="identify the compensator's lumped masses from simulated holding data")
    p.add_argument(
        "--out", metavar="FILE", default=None, help="calibration JSON (default out/calibrate/calibration.json)"
    )
    p.add_argument("--poses", type=int, default=40, help="number of holding poses")
    p.add_argument("--seed", type=int, default=777)
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_calibrate)


# --- bench ---------------------------------------------------------------------------------------


def cmd_bench(args: argparse.Namespace) -> int:
    """The compensation-quality benchmark over every controller."""
    from delta_gym.benchmark import BenchConfig, run_benchmark

    cfg = BenchConfig.quick() if args.quick else BenchConfig(episodes=args.episodes)
    out = _out_dir(args)
    with c_stdout_to_stderr(False):
        run_benchmark(out, cfg, policy=args.policy, calibration=args.calibration, progress=not args.no_progress)
    print(f"wrote {out}/benchmark.json, benchmark.csv, benchmark_bars.png, benchmark_timeseries.png")
    return 0


def add_bench(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="compensation-quality benchmark: none, analytic, calibrated, exact, residual")
    _add_out(p)
    p.add_argument("--policy", default=None, help="residual policy zip (default: the shipped one)")
    p.add_argument("--calibration", default=None, help="calibration JSON (default: the shipped one)")
    p.add_argument("--episodes", type=int, default=4, help="held-out episodes per speed class")
    p.add_argument("--quick", action="store_true", help="tiny sizes: a smoke run")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_bench)


# --- bench-env -----------------------------------------------------------------------------------


def cmd_bench_env(args: argparse.Namespace) -> int:
    """Control steps per second of each env and its overhead against the bare simulation."""
    from delta_gym.bench_env import main as bench_main

    bench_main(steps=args.steps, json_path=args.json)
    return 0


def add_bench_env(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-env", help="benchmark the Gymnasium envs (steps/s, overhead over the simulation)")
    p.add_argument("--steps", type=int, default=400, help="control steps per repeat")
    p.add_argument("--json", metavar="FILE", default=None)
    p.set_defaults(func=cmd_bench_env)


# --- record --------------------------------------------------------------------------------------


def cmd_record(args: argparse.Namespace) -> int:
    """Render one episode (tiny renderer, no display needed) to an animated GIF."""
    import gymnasium as gym
    import numpy as np
    from PIL import Image

    import delta_gym  # noqa: F401

    env = gym.make(f"delta_gym:{args.env}", render_mode="rgb_array")
    env.reset(seed=args.seed)
    frames = []
    for k in range(args.steps):
        _, _, term, trunc, _ = env.step(np.zeros(3, dtype=np.float32))
        if k % args.every == 0:
            frames.append(Image.fromarray(env.render()))
        if term or trunc:
            break
    env.close()
    out = Path(args.out) if args.out else DEFAULT_OUT_ROOT / "record" / f"{args.env}.gif"
    out.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=int(1000 * args.every / 100), loop=0)
    print(f"wrote {out} ({len(frames)} frames)")
    return 0


def add_record(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("record", help="record an episode of an env as a GIF")
    p.add_argument("--env", default="DeltaHapticWall-v0")
    p.add_argument("--out", default=None, help="GIF path (default out/record/<env>.gif)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=300, help="control steps")
    p.add_argument("--every", type=int, default=3, help="keep every n-th frame")
    p.set_defaults(func=cmd_record)


#: Parser builders, in the order of ``delta-gym --help``. Add new subcommands here.
SUBCOMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    add_bench,
    add_paper,
    add_workspace,
    add_bench_model,
    add_urdf,
    add_validate,
    add_bench_sim,
    add_calibrate,
    add_bench_env,
    add_record,
]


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

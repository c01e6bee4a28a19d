"""``delta-gym`` command line: one small function per subcommand.

To add a subcommand, write ``def cmd_name(args) -> int`` (import heavy modules inside it, so that
``delta-gym --help`` stays fast), and a ``def add_name(subparsers)`` that builds its parser and calls
``set_defaults(func=cmd_name)``; then list the adder in ``SUBCOMMANDS``. Commands compute through the
lower layers and print, plot and write through ``delta_gym.report``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

DEFAULT_OUT_ROOT = Path("out")


def _out_dir(args: argparse.Namespace) -> Path:
    """``--out`` if given, else ``out/<subcommand>``."""
    return Path(args.out) if args.out is not None else DEFAULT_OUT_ROOT / args.command


def _add_out(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", metavar="DIR", default=None, help="output directory (default: out/<subcommand>)")


def _write_json(data: dict, json_path: str | None, console) -> None:
    """Write ``data`` to ``json_path`` ('-': stdout), if given."""
    if json_path is None:
        return
    text = json.dumps(data, indent=2)
    if json_path == "-":
        sys.stdout.write(text + "\n")
        return
    path = Path(json_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text + "\n")
    console.print(f"wrote {path}")


# --- workspace -----------------------------------------------------------------------------------


def cmd_workspace(args: argparse.Namespace) -> int:
    """Sweep the workspace, save the figures and print the summary table."""
    from delta_gym.model.workspace import DEFAULT_JOINT_RESOLUTION, compute_workspace
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.workspace import save_workspace_figures, workspace_table

    out = _out_dir(args)
    res = args.resolution or DEFAULT_JOINT_RESOLUTION
    with rich_progress(not args.no_progress) as progress:
        result = compute_workspace(
            joint_resolution=res, grid_resolution=args.grid_resolution or max(8, round(1.125 * res)), progress=progress
        )
    files = save_workspace_figures(result, out)
    (out / "workspace.json").write_text(json.dumps(result.summary(), indent=2))
    con = console()
    con.print(workspace_table(result, res))
    for path in [*files.values(), out / "workspace.json"]:
        con.print(f"wrote {path}")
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
    from delta_gym.report.console import console
    from delta_gym.report.paper import paper_table, write_paper

    torques, files = write_paper(_out_dir(args))
    con = console()
    con.print(paper_table(torques))
    for path in files.values():
        con.print(f"wrote {path}")
    return 0


def add_paper(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("paper", help="analytic torques of the paper's Figs. 7-9 (CSV + PNGs)")
    _add_out(p)
    p.set_defaults(func=cmd_paper)


# --- bench-model ---------------------------------------------------------------------------------


def cmd_bench_model(args: argparse.Namespace) -> int:
    """Speed and accuracy of the analytic model."""
    from delta_gym.bench.model_speed import ModelBenchConfig, as_json, run_model_benchmark
    from delta_gym.report.console import console
    from delta_gym.report.speed import model_speed_table

    config = ModelBenchConfig.quick() if args.quick else ModelBenchConfig()
    results = run_model_benchmark(config)
    con = console()
    con.print(
        model_speed_table(
            results, "delta_gym model benchmark" + (" (quick: timings not representative)" if args.quick else "")
        )
    )
    _write_json(as_json(results, config), args.json, con)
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

    from delta_gym.device.description import write_description
    from delta_gym.errors import DeltaInputError
    from delta_gym.model.params import DEFAULT_PARAMS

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


def cmd_validate(args: argparse.Namespace) -> int:
    """Validate the simulated device against the analytic model, print its figures, write its files."""
    from delta_gym.device.validation import run_validation
    from delta_gym.report.console import c_stdout_to_stderr, console, rich_progress
    from delta_gym.report.validation import validation_table, write_validation

    to_stdout = args.json == "-"
    con = console(stderr=to_stdout)
    with c_stdout_to_stderr(to_stdout), rich_progress(not args.no_progress, stderr=to_stdout) as progress:
        result = run_validation(quick=args.quick, progress=progress)
    summary = write_validation(result, _out_dir(args))
    con.print(validation_table(summary))
    for path in summary["files"]:
        con.print(f"wrote {path}")
    con.print(f"wrote {_out_dir(args) / 'validation.json'}")
    _write_json(summary, args.json, con)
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
    """Speed of the PyBullet device and the solver's accuracy-versus-speed trade-off; ``--json -``
    writes the JSON to stdout (the tables then go to stderr)."""
    from delta_gym.bench.sim_speed import BenchSimConfig, as_json, run_sim_benchmark
    from delta_gym.report.console import c_stdout_to_stderr, console, rich_progress
    from delta_gym.report.speed import sim_speed_tables

    config = BenchSimConfig.quick() if args.quick else BenchSimConfig()
    to_stdout = args.json == "-"
    con = console(stderr=to_stdout, width=None if (sys.stderr if to_stdout else sys.stdout).isatty() else 130)
    if args.soak:
        from delta_gym.bench.sim_speed import closure_soak
        from delta_gym.report.speed import soak_table

        with c_stdout_to_stderr(to_stdout), rich_progress(not args.no_progress, stderr=True) as progress:
            soak = closure_soak(args.soak, seed=args.seed, progress=progress)
        con.print(soak_table(soak))
        _write_json(soak, args.json, con)
        return 0
    with c_stdout_to_stderr(to_stdout), rich_progress(not args.no_progress, stderr=True) as progress:
        result = run_sim_benchmark(config, progress=progress)
    title = "delta_gym simulation benchmark" + (" (quick: not representative)" if args.quick else "")
    for table in sim_speed_tables(result, title):
        con.print(table)
    _write_json(as_json(result), args.json, con)
    return 0


def add_bench_sim(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-sim", help="benchmark the PyBullet device (steps/s, solver trade-off)")
    p.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON ('-' = stdout)")
    p.add_argument("--quick", action="store_true", help="small sizes: a smoke run, numbers not representative")
    p.add_argument("--no-progress", action="store_true", help="do not print the sweep's progress")
    p.add_argument(
        "--soak",
        type=int,
        default=0,
        metavar="N",
        help="instead: the closure soak, N physics steps of DeltaHaptic-v0 (no friction), uniform random actions",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the soak's actions and episodes")
    p.set_defaults(func=cmd_bench_sim)


# --- calibrate -----------------------------------------------------------------------------------


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Record static holding data on the simulated device and identify the lumped masses."""
    from delta_gym.device.calibration import calibrate
    from delta_gym.report.calibration import calibration_table
    from delta_gym.report.console import console, rich_progress

    with rich_progress(not args.no_progress) as progress:
        result = calibrate(n_poses=args.poses, seed=args.seed, progress=progress)
    path = result.write(Path(args.out) if args.out else DEFAULT_OUT_ROOT / "calibrate" / "calibration.json")
    con = console()
    con.print(calibration_table(result))
    con.print(f"wrote {path} (use it with compensator='calibrated', calibration='{path}')")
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
    from delta_gym.bench.compensation import BenchConfig, run_compensation_benchmark
    from delta_gym.report.benchmark import benchmark_table, write_benchmark
    from delta_gym.report.console import console, rich_progress

    cfg = BenchConfig.quick() if args.quick else BenchConfig(episodes=args.episodes)
    out = _out_dir(args)
    with rich_progress(not args.no_progress) as progress:
        results = run_compensation_benchmark(cfg, policy=args.policy, calibration=args.calibration, progress=progress)
    console().print(benchmark_table(results, cfg))
    write_benchmark(results, cfg, out)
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
    from delta_gym.bench.env_speed import run_env_benchmark
    from delta_gym.report.console import console
    from delta_gym.report.speed import env_speed_table

    result = run_env_benchmark(steps=args.steps, repeats=args.repeats)
    con = console()
    con.print(env_speed_table(result))
    _write_json(result, args.json, con)
    return 0


def add_bench_env(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-env", help="benchmark the Gymnasium envs (steps/s, overhead over the simulation)")
    p.add_argument("--steps", type=int, default=400, help="control steps per repeat")
    p.add_argument("--repeats", type=int, default=5, help="repeats of every loop (interleaved)")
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

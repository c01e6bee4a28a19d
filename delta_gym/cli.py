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

from delta_gym.cli_args import (
    Parser,
    calibration_file,
    check_output_dir,
    check_output_file,
    env_id,
    finite_float,
    int_at_least,
    nonnegative_int,
    one_line,
    policy_file,
    positive_int,
    print_error,
)
from delta_gym.errors import DeltaInputError
from delta_gym.training.hyperparams_file import ALGORITHMS

DEFAULT_OUT_ROOT = Path("out")


def _out_dir(args: argparse.Namespace) -> Path:
    """``--out`` if given, else ``out/<subcommand>``."""
    return Path(args.out) if args.out is not None else DEFAULT_OUT_ROOT / args.command


def _check_outputs(args: argparse.Namespace, out_dir: bool = True) -> Path | None:
    """Check (and create) the output folder and the ``--json`` file's folder before the work starts."""
    if getattr(args, "json", None) is not None:
        check_output_file(args.json, "--json")
    return check_output_dir(_out_dir(args)) if out_dir else None


def _add_out(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", metavar="DIR", default=None, help="output directory (default: out/<subcommand>)")


def _add_params(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--params",
        metavar="FILE",
        default=None,
        help="device geometry and masses: a JSON/YAML file of DeltaParams fields (e.g. from delta-gym urdf)",
    )


def _params(args: argparse.Namespace):
    """The DeltaParams of ``--params`` (the paper's device without it)."""
    from delta_gym.model.config import as_config
    from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams

    path = getattr(args, "params", None)
    return DEFAULT_PARAMS if path is None else as_config(path, DeltaParams, "params")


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
    out = _check_outputs(args)
    from delta_gym.model.workspace import DEFAULT_JOINT_RESOLUTION, compute_workspace
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.workspace import save_workspace_figures, workspace_table

    res = args.resolution if args.resolution is not None else DEFAULT_JOINT_RESOLUTION
    grid = args.grid_resolution if args.grid_resolution is not None else max(8, round(1.125 * res))
    with rich_progress(not args.no_progress) as progress:
        result = compute_workspace(_params(args), joint_resolution=res, grid_resolution=grid, progress=progress)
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
        type=int_at_least(4),
        default=None,
        help="joint-sweep points per joint (default: delta_gym.workspace.DEFAULT_JOINT_RESOLUTION = 64)",
    )
    p.add_argument(
        "--grid-resolution", type=int_at_least(4), default=None, help="Cartesian cells per axis (default 1.125 x res.)"
    )
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    _add_params(p)
    p.set_defaults(func=cmd_workspace)


# --- paper ---------------------------------------------------------------------------------------


def cmd_paper(args: argparse.Namespace) -> int:
    """Analytic torques of the paper's Figs. 7-9: CSV, one PNG per force, printed at 0 and 10 deg."""
    out = _check_outputs(args)
    from delta_gym.report.console import console
    from delta_gym.report.paper import paper_table, write_paper

    torques, files = write_paper(out, _params(args))
    con = console()
    con.print(paper_table(torques))
    for path in files.values():
        con.print(f"wrote {path}")
    return 0


def add_paper(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("paper", help="analytic torques of the paper's Figs. 7-9 (CSV + PNGs)")
    _add_out(p)
    _add_params(p)
    p.set_defaults(func=cmd_paper)


# --- bench-model ---------------------------------------------------------------------------------


def cmd_bench_model(args: argparse.Namespace) -> int:
    """Speed and accuracy of the analytic model."""
    _check_outputs(args, out_dir=False)
    from delta_gym.bench.model_speed import ModelBenchConfig, as_json, run_model_benchmark
    from delta_gym.report.console import console
    from delta_gym.report.speed import model_speed_table

    config = ModelBenchConfig.quick() if args.quick else ModelBenchConfig()
    results = run_model_benchmark(config, _params(args))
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
    _add_params(p)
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
    out = _check_outputs(args)
    from rich.console import Console

    from delta_gym.device.description import write_description, write_params_file

    changes = {name: getattr(args, name) for name, _ in URDF_OVERRIDES if getattr(args, name) is not None}
    console = Console()
    params = _params(args).replace(**changes)  # a DeltaInputError is one line and exit status 2
    files = [*write_description(out, params), write_params_file(out, params)]
    if changes:
        console.print("overrides: " + ", ".join(f"{k} = {v:g}" for k, v in changes.items()))
    for path in files:
        console.print(f"wrote {path}")
    return 0


def add_urdf(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("urdf", help="write the device's URDF and loop-closure file (optionally modified geometry)")
    _add_out(p)
    for name, help_text in URDF_OVERRIDES:
        p.add_argument(
            "--" + name.replace("_", "-"), dest=name, type=finite_float, default=None, metavar="X", help=help_text
        )
    _add_params(p)
    p.set_defaults(func=cmd_urdf)


# --- validate ------------------------------------------------------------------------------------


def cmd_validate(args: argparse.Namespace) -> int:
    """Validate the simulated device against the analytic model, print its figures, write its files."""
    _check_outputs(args)
    from delta_gym.checks.suite import run_validation
    from delta_gym.report.console import c_stdout_to_stderr, console, rich_progress
    from delta_gym.report.validation import validation_table, write_validation

    to_stdout = args.json == "-"
    con = console(stderr=to_stdout)
    with c_stdout_to_stderr(to_stdout), rich_progress(not args.no_progress, stderr=to_stdout) as progress:
        result = run_validation(quick=args.quick, progress=progress, params=_params(args))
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
    _add_params(p)
    p.set_defaults(func=cmd_validate)


# --- bench-sim -----------------------------------------------------------------------------------


def cmd_bench_sim(args: argparse.Namespace) -> int:
    """Speed of the PyBullet device and the solver's accuracy-versus-speed trade-off; ``--json -``
    writes the JSON to stdout (the tables then go to stderr)."""
    _check_outputs(args, out_dir=False)
    from delta_gym.bench.sim_speed import BenchSimConfig, as_json, run_sim_benchmark
    from delta_gym.report.console import c_stdout_to_stderr, console, rich_progress
    from delta_gym.report.speed import sim_speed_tables

    config = BenchSimConfig.quick() if args.quick else BenchSimConfig()
    to_stdout = args.json == "-"
    con = console(stderr=to_stdout, width=None if (sys.stderr if to_stdout else sys.stdout).isatty() else 130)
    if args.soak:
        from delta_gym.bench.sim_speed import closure_soak
        from delta_gym.report.speed import soak_table

        solver = None
        if args.soak_solver is not None:
            from delta_gym.device.solver import SolverSettings

            outer, _, inner = args.soak_solver.partition("x")
            if not (outer.isdigit() and inner.isdigit()):
                raise DeltaInputError(f"--soak-solver takes OUTERxINNER sweeps, e.g. 1x20; got {args.soak_solver!r}")
            solver = SolverSettings(iterations=int(outer), inner_iterations=int(inner), residual_threshold=0.0)
        with c_stdout_to_stderr(to_stdout), rich_progress(not args.no_progress, stderr=True) as progress:
            soak = closure_soak(
                args.soak, seed=args.seed, progress=progress, solver=solver, soft_boundary=args.soak_soft_boundary
            )
        con.print(soak_table(soak))
        _write_json(soak, args.json, con)
        return 0
    with c_stdout_to_stderr(to_stdout), rich_progress(not args.no_progress, stderr=True) as progress:
        result = run_sim_benchmark(config, progress=progress, params=_params(args))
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
    _add_params(p)
    p.add_argument(
        "--soak",
        type=nonnegative_int,
        default=0,
        metavar="N",
        help="instead: the closure soak, N physics steps of DeltaHaptic-v0 (no friction), uniform random actions",
    )
    p.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the soak's actions and episodes")
    p.add_argument(
        "--soak-solver",
        metavar="OUTERxINNER",
        default=None,
        help="the soak on other solver sweeps (early exit off), e.g. 1x20 (default: the mechanism's)",
    )
    p.add_argument("--soak-soft-boundary", action="store_true", help="the soak with the servo loop's soft boundary")
    p.set_defaults(func=cmd_bench_sim)


# --- calibrate -----------------------------------------------------------------------------------


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Record static holding data on the simulated device and identify the lumped masses."""
    path = Path(args.out) if args.out else DEFAULT_OUT_ROOT / "calibrate" / "calibration.json"
    check_output_file(path, "--out")
    from delta_gym.device.sim import DeltaSim
    from delta_gym.firmware.calibration import calibrate
    from delta_gym.report.calibration import calibration_table
    from delta_gym.report.console import console, rich_progress

    sim = DeltaSim(_params(args))
    try:
        with rich_progress(not args.no_progress) as progress:
            result = calibrate(sim, n_poses=args.poses, seed=args.seed, progress=progress)
    finally:
        sim.close()
    path = result.write(path)
    con = console()
    con.print(calibration_table(result))
    con.print(f"wrote {path} (use it with compensator='calibrated', calibration='{path}')")
    return 0


def add_calibrate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate", help="identify the compensator's lumped masses from simulated holding data")
    p.add_argument(
        "--out", metavar="FILE", default=None, help="calibration JSON (default out/calibrate/calibration.json)"
    )
    p.add_argument("--poses", type=int_at_least(2), default=40, help="number of holding poses (>= 2)")
    p.add_argument("--seed", type=nonnegative_int, default=777)
    p.add_argument("--no-progress", action="store_true")
    _add_params(p)
    p.set_defaults(func=cmd_calibrate)


# --- fit-law -------------------------------------------------------------------------------------


def cmd_fit_law(args: argparse.Namespace) -> int:
    """Fit the structured residual law's parameters on Mix training episodes (Optuna TPE)."""
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.fit_law import fit_history_png, fitted_law_table
    from delta_gym.training.fit_law import fit_law

    out = check_output_file(args.out or DEFAULT_OUT_ROOT / "fit-law" / "fitted_law.json", "--out")
    with rich_progress(not args.no_progress) as progress:
        result = fit_law(trials=args.trials, episodes=args.episodes, seed=args.seed, progress=progress)
    path = result.write(out)
    png = fit_history_png(result, out.with_name("fit_history.png"))
    con = console()
    con.print(fitted_law_table(result))
    con.print(f"wrote {path} and {png} (ship it as delta_gym/data/fitted_law.json: residual_law='fitted')")
    return 0


def add_fit_law(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fit-law", help="fit the structured residual law on Mix training episodes (Optuna)")
    p.add_argument("--out", metavar="FILE", default=None, help="law JSON (default out/fit-law/fitted_law.json)")
    p.add_argument("--trials", type=int_at_least(1), default=80)
    p.add_argument("--episodes", type=int_at_least(1), default=24, help="Mix training episodes per trial")
    p.add_argument("--seed", type=int, default=0, help="seed of the TPE sampler")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_fit_law)


# --- identify ------------------------------------------------------------------------------------


def cmd_identify(args: argparse.Namespace) -> int:
    """Record excitation data on the simulated device and identify its lumped inertia and friction."""
    from delta_gym.device.sim import DeltaSim
    from delta_gym.firmware.identification import identify
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.identification import identification_table

    sim = DeltaSim()
    try:
        with rich_progress(not args.no_progress) as progress:
            result = identify(sim, sim.drive, args.duration, args.seed, calibration=args.calibration, progress=progress)
    finally:
        sim.close()
    path = result.write(Path(args.out) if args.out else DEFAULT_OUT_ROOT / "identify" / "dynamics.json")
    con = console()
    con.print(identification_table(result))
    con.print(f"wrote {path} (use it with IdentifiedDynamicsController(dynamics='{path}'))")
    return 0


def add_identify(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("identify", help="identify the lumped inertia and friction from simulated excitation data")
    p.add_argument("--out", metavar="FILE", default=None, help="dynamics JSON (default out/identify/dynamics.json)")
    p.add_argument("--duration", type=float, default=20.0, help="seconds of excitation")
    p.add_argument("--seed", type=int, default=555)
    p.add_argument("--calibration", default=None, help="calibration JSON of the gravity model (default: shipped)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_identify)


# --- bench ---------------------------------------------------------------------------------------


def _add_jobs(p: argparse.ArgumentParser) -> None:
    from delta_gym.bench.parallel import default_jobs

    p.add_argument(
        "--jobs",
        type=positive_int,
        default=default_jobs(),
        help="worker processes (default: every core, here %(default)s); the results are the same for any count",
    )


def cmd_bench(args: argparse.Namespace) -> int:
    """The compensation-quality benchmark over every controller."""
    out = _check_outputs(args)
    from delta_gym.bench.compensation import BenchConfig, run_compensation_benchmark
    from delta_gym.report.benchmark import benchmark_tables, write_benchmark
    from delta_gym.report.console import console, rich_progress

    cfg = BenchConfig.quick() if args.quick else BenchConfig(episodes=args.episodes)
    with rich_progress(not args.no_progress) as progress:
        results = run_compensation_benchmark(
            cfg,
            policy=args.policy,
            calibration=args.calibration,
            progress=progress,
            params=_params(args) if args.params else None,
            policy_only=args.policy_only,
            jobs=args.jobs,
        )
    con = console(width=None if sys.stdout.isatty() else 100)
    for table in benchmark_tables(results, cfg):
        con.print(table)
    write_benchmark(results, cfg, out)
    print(f"wrote {out}/benchmark.json, benchmark.csv, benchmark.md, benchmark_bars.png, benchmark_timeseries.png")
    return 0


def add_bench(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="compensation-quality benchmark: none, analytic, calibrated, exact, residual")
    _add_out(p)
    p.add_argument(
        "--policy",
        type=policy_file,
        default=None,
        help="residual policy: a zip or a run folder of delta-gym train or rl_zoo3.train (default: the shipped ones)",
    )
    p.add_argument(
        "--calibration", type=calibration_file, default=None, help="calibration JSON (default: the shipped one)"
    )
    p.add_argument("--episodes", type=positive_int, default=4, help="held-out episodes per speed class")
    p.add_argument("--quick", action="store_true", help="tiny sizes: a smoke run")
    p.add_argument("--policy-only", action="store_true", help="score only the residual policies, no baselines")
    _add_jobs(p)
    p.add_argument("--no-progress", action="store_true")
    _add_params(p)
    p.set_defaults(func=cmd_bench)


# --- zwidth-scan ----------------------------------------------------------------------------------


def cmd_zwidth_scan(args: argparse.Namespace) -> int:
    """The buzz of a tapped wall over a grid of stiffnesses: what the Z-width bisection steps through."""
    out = _check_outputs(args)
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


def add_zwidth_scan(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("zwidth-scan", help="buzz of a tapped wall over a grid of stiffnesses (what Z-width bisects)")
    _add_out(p)
    p.add_argument(
        "--controllers",
        nargs="+",
        default=["analytic", "calibrated", "exact-statics"],
        help="benchmark controller names (default: analytic calibrated exact-statics)",
    )
    p.add_argument("--k-min", type=finite_float, default=15_000.0, help="smallest stiffness (N/m)")
    p.add_argument("--k-max", type=finite_float, default=60_000.0, help="largest stiffness (N/m)")
    p.add_argument("--points", type=int_at_least(2), default=10, help="stiffnesses, log-spaced")
    p.add_argument("--dampings", type=finite_float, nargs="+", default=[0.0, 5.0], help="wall dampings (N s/m)")
    p.add_argument("--hold-s", type=finite_float, default=None, help="tap hold time (default: the benchmark's)")
    p.add_argument("--episode-s", type=finite_float, default=None, help="tapping episode (default: the benchmark's)")
    _add_jobs(p)
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_zwidth_scan)


# --- curves --------------------------------------------------------------------------------------


def _label_pair(text: str) -> tuple[str, str]:
    label, sep, value = text.rpartition("=")
    if not sep or not label or not value:
        raise DeltaInputError(f"expected LABEL=VALUE, got {text!r}")
    return label, value


def cmd_curves(args: argparse.Namespace) -> int:
    """Learning curves of training runs (their curve.csv) against zero-residual returns."""
    out = check_output_file(args.out, "--out")
    from delta_gym.report.curves import learning_curves_png

    runs = dict(_label_pair(r) for r in args.runs)
    for label, run in runs.items():
        path = Path(run)
        if not (path / "curve.csv").is_file() and not (path.is_file() and path.name.endswith(".csv")):
            raise DeltaInputError(f"{label}: no curve.csv in {run}")
    baselines = {}
    for b in args.baseline:
        label, value = _label_pair(b)
        baselines[label] = finite_float(value)
    print(f"wrote {learning_curves_png(runs, baselines, out)}")
    return 0


def add_curves(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("curves", help="learning curves of training runs (curve.csv) against zero-residual returns")
    p.add_argument("runs", nargs="+", metavar="LABEL=RUN", help="a label and a run folder (or its curve.csv)")
    p.add_argument(
        "--baseline", nargs="*", default=[], metavar="LABEL=RETURN", help="dashed lines, e.g. the zero residual"
    )
    p.add_argument("--out", default="out/curves/learning_curves.png", metavar="FILE", help="PNG to write")
    p.set_defaults(func=cmd_curves)


# --- bench-env -----------------------------------------------------------------------------------


def cmd_bench_env(args: argparse.Namespace) -> int:
    """Control steps per second of each env and its overhead against the bare simulation."""
    _check_outputs(args, out_dir=False)
    from delta_gym.bench.env_speed import run_env_benchmark
    from delta_gym.report.console import console
    from delta_gym.report.speed import env_speed_table

    result = run_env_benchmark(steps=args.steps, repeats=args.repeats, params=_params(args) if args.params else None)
    con = console()
    con.print(env_speed_table(result))
    _write_json(result, args.json, con)
    return 0


def add_bench_env(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-env", help="benchmark the Gymnasium envs (steps/s, overhead over the simulation)")
    p.add_argument("--steps", type=positive_int, default=400, help="control steps per repeat")
    p.add_argument("--repeats", type=positive_int, default=5, help="repeats of every loop (interleaved)")
    p.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON")
    _add_params(p)
    p.set_defaults(func=cmd_bench_env)


# --- train ---------------------------------------------------------------------------------------


def _yaml_overrides(items: Sequence[str]) -> dict:
    """``KEY=VALUE`` pairs with YAML values (``--set``)."""
    import yaml

    from delta_gym.errors import DeltaInputError

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise DeltaInputError(f"--set expects KEY=VALUE, got {item!r}")
        out[key] = yaml.safe_load(value)
    return out


def cmd_train(args: argparse.Namespace) -> int:
    """Train a residual policy with stable-baselines3 from a zoo-format hyperparameter file."""
    from delta_gym.training.train import train

    overrides = _yaml_overrides(args.set)
    if args.params:  # a path: JSON-ready in the metadata, read by every env (also subprocess workers)
        overrides["env_kwargs"] = {**(overrides.get("env_kwargs") or {}), "params": str(Path(args.params).resolve())}
    out = train(
        args.env,
        args.algo,
        args.timesteps,
        args.seed,
        args.out,
        args.n_envs,
        args.eval_freq,
        args.eval_episodes,
        args.checkpoint_freq,
        not args.no_progress,
        overrides,
        args.hyperparams,
    )
    print(f"saved to {out} (policy.zip, policy.json, vecnormalize.pkl, best_model.zip; TensorBoard: {out / 'tb'})")
    return 0


def add_train(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train a residual policy (SAC/TD3, zoo-format hyperparameters; [train] extra)")
    p.add_argument("--env", default="DeltaHaptic-v0", help="registered id (with or without the delta_gym: prefix)")
    p.add_argument("--algo", default="sac", choices=list(ALGORITHMS))
    p.add_argument("--timesteps", type=int, default=None, help="override n_timesteps of the hyperparameters")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=None, help="override n_envs (>1: subprocess workers)")
    p.add_argument("--out", default=None, help="run folder (default runs/<env>_<algo>_seed<seed>)")
    p.add_argument("--hyperparams", default=None, metavar="YML", help="zoo-format file (default: the shipped one)")
    p.add_argument("--eval-freq", type=int, default=10_000, help="steps between held-out evaluations")
    p.add_argument("--eval-episodes", type=int, default=4)
    p.add_argument("--checkpoint-freq", type=int, default=50_000)
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="hyperparameter overrides (YAML values)")
    _add_params(p)
    p.set_defaults(func=cmd_train)


# --- hyperparams ---------------------------------------------------------------------------------


def cmd_hyperparams(args: argparse.Namespace) -> int:
    """Print the shipped zoo-format hyperparameter file (or its path, for ``rl_zoo3 ... -conf``)."""
    from delta_gym.training.hyperparams_file import hyperparams_path

    path = hyperparams_path(args.algo)
    print(path if args.path else path.read_text(), end="\n" if args.path else "")
    return 0


def add_hyperparams(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("hyperparams", help="the shipped rl-zoo3-format hyperparameters (--path: the file's path)")
    p.add_argument("--algo", default="sac", choices=list(ALGORITHMS))
    p.add_argument("--path", action="store_true", help="print the file's path instead of its contents")
    p.set_defaults(func=cmd_hyperparams)


# --- sweep ---------------------------------------------------------------------------------------


def cmd_sweep(args: argparse.Namespace) -> int:
    """One Optuna worker: run trials of a study in a shared storage (SQLite or PostgreSQL)."""
    import optuna

    from delta_gym.training.sweep import SweepConfig, best_policy_path, run_sweep

    env_kwargs = _yaml_overrides(args.env_kwargs)
    if args.params:
        env_kwargs["params"] = str(Path(args.params).resolve())
    cfg = SweepConfig(
        env_id=args.env.removeprefix("delta_gym:"),
        algo=args.algo,
        timesteps=args.timesteps,
        n_evaluations=args.n_evaluations,
        eval_episodes=args.eval_episodes,
        seed_base=args.seed,
        out=Path(args.out),
        env_kwargs=env_kwargs or None,
        overrides=_yaml_overrides(args.set) or None,
    )

    def report_trial(study, trial) -> None:  # one line per finished trial of this worker
        value = "" if trial.value is None else f", value {trial.value:.3f}"
        seconds = trial.duration.total_seconds() if trial.duration else float("nan")
        steps = len(trial.intermediate_values)
        print(
            f"trial {trial.number}: {trial.state.name.lower()}{value}, {steps} evaluations, {seconds:.1f} s", flush=True
        )

    study = run_sweep(
        args.study, args.storage, args.n_trials, cfg, args.pruner, args.total_trials, callbacks=[report_trial]
    )
    states = [t.state for t in study.trials]
    done = sum(s == optuna.trial.TrialState.COMPLETE for s in states)
    pruned = sum(s == optuna.trial.TrialState.PRUNED for s in states)
    print(f"study {study.study_name}: {len(states)} trials ({done} complete, {pruned} pruned)")
    if done:
        best = study.best_trial
        print(f"best trial {best.number}: value {best.value:.3f}, params {best.params}")
        print(f"best policy: {best_policy_path(study)}")
    return 0


def add_sweep(sub: argparse._SubParsersAction) -> None:
    from delta_gym.training.sweep import DEFAULT_STORAGE, PRUNERS

    p = sub.add_parser("sweep", help="Optuna sweep worker (SQLite or a shared PostgreSQL URL; [sweep] extra)")
    p.add_argument("--study", default="delta_gym", help="study name (workers of one sweep share it)")
    p.add_argument("--storage", default=DEFAULT_STORAGE, help=f"Optuna storage URL (default {DEFAULT_STORAGE})")
    p.add_argument("--n-trials", type=int, default=10, help="trials this worker runs")
    p.add_argument("--total-trials", type=int, default=None, help="stop all workers at this many finished trials")
    p.add_argument("--env", default="DeltaHaptic-v0")
    p.add_argument("--algo", default="sac", choices=list(ALGORITHMS))
    p.add_argument("--timesteps", type=int, default=20_000, help="env steps per trial")
    p.add_argument("--n-evaluations", type=int, default=4, help="intermediate evaluations per trial (pruning)")
    p.add_argument("--eval-episodes", type=int, default=2)
    p.add_argument("--pruner", default="median", choices=PRUNERS)
    p.add_argument("--seed", type=int, default=0, help="trial n trains with seed SEED + n")
    p.add_argument("--out", default="runs/sweeps", help="folder of the trials' policies (<out>/<study>/trial_<n>/)")
    p.add_argument("--env-kwargs", nargs="*", default=[], metavar="KEY=VALUE", help="env arguments (YAML values)")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="hyperparameter overrides (YAML values)")
    _add_params(p)
    p.set_defaults(func=cmd_sweep)


# --- record --------------------------------------------------------------------------------------


def cmd_record(args: argparse.Namespace) -> int:
    """Film one episode of an env under a controller (the zero residual, or ``--policy``) as a GIF
    or an mp4 (tiny renderer, no display needed)."""
    out = Path(args.out) if args.out else DEFAULT_OUT_ROOT / "record" / f"{args.env}.gif"
    check_output_file(out, "--out")
    import gymnasium as gym

    import delta_gym  # noqa: F401
    from delta_gym.control import ResidualPolicyController, StaticController
    from delta_gym.errors import DeltaInputError
    from delta_gym.report.video import VIDEO_SUFFIXES, write_video

    if out.suffix.lower() not in VIDEO_SUFFIXES:
        raise DeltaInputError(f"--out must end in {' or '.join(VIDEO_SUFFIXES)}, got {out.name}")
    env_kwargs: dict = {}
    if args.policy:
        controller = ResidualPolicyController.load(args.policy)
        from delta_gym.control.policy_file import load_policy

        meta = load_policy(args.policy).metadata
        env_kwargs.update({k: v for k, v in (meta.get("env_kwargs") or {}).items() if k not in ("render_mode",)})
        env_kwargs.update(compensator=controller.compensator, force_sensor=controller.force_sensor)
    else:
        controller = StaticController(args.compensator, f"{args.compensator} (zero residual)")
        env_kwargs["compensator"] = args.compensator
    if args.params:
        env_kwargs["params"] = args.params
    width, height = (int(v) for v in args.size.lower().split("x"))
    env = gym.make(
        f"delta_gym:{args.env.removeprefix('delta_gym:')}",
        render_mode="rgb_array",
        render_size=(width, height),
        **env_kwargs,
    )
    from delta_gym.report.video import film_episode

    try:
        frames = film_episode(env.unwrapped, controller, args.seed, args.steps, args.every)
        fps = env.unwrapped.control_hz / args.every
    finally:
        env.close()
    write_video(frames, out, fps)
    print(f"wrote {out} ({len(frames)} frames, {controller.name}, {out.stat().st_size / 1024:.0f} kB)")
    return 0


def add_record(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("record", help="film an episode of an env (any policy) as a GIF or an mp4")
    p.add_argument("--env", type=env_id, default="DeltaHapticWall-v0", help="a delta_gym env id")
    p.add_argument("--out", default=None, help="a .gif or .mp4 path (default out/record/<env>.gif)")
    p.add_argument(
        "--policy", type=policy_file, default=None, help="policy zip or run folder (default: the zero residual)"
    )
    p.add_argument("--compensator", default="analytic", help="static compensator without --policy")
    p.add_argument("--seed", type=nonnegative_int, default=0)
    p.add_argument("--steps", type=positive_int, default=None, help="control steps (default: the whole episode)")
    p.add_argument("--every", type=positive_int, default=3, help="keep every n-th frame")
    p.add_argument("--size", default="320x240", help="frame size WIDTHxHEIGHT in pixels")
    _add_params(p)
    p.set_defaults(func=cmd_record)


# --- soak ----------------------------------------------------------------------------------------


def cmd_soak(args: argparse.Namespace) -> int:
    """A long run with random residual actions: RSS over time, closure error, terminations, exceptions."""
    out = _check_outputs(args)
    from delta_gym.bench.soak import run_soak
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.soak import soak_table, write_soak

    with rich_progress(not args.no_progress) as progress:
        result = run_soak(args.steps, args.env, args.seed, args.samples, progress=progress)
    con = console(stderr=args.json == "-")  # ``--json -`` keeps stdout for the JSON
    con.print(soak_table(result))
    for path in write_soak(result, out, plot=not args.no_plot):
        con.print(f"wrote {path}")
    _write_json(result.as_json(), args.json, con)
    return 1 if result.exceptions else 0


def add_soak(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("soak", help="soak test: many physics steps with random actions (memory, closure, failures)")
    _add_out(p)
    p.add_argument("--steps", type=positive_int, default=1_000_000, help="physics steps (default 1,000,000)")
    p.add_argument("--env", type=env_id, default="DeltaHaptic-v0", help="a delta_gym env id")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the actions and episodes")
    p.add_argument("--samples", type=int_at_least(2), default=200, help="RSS samples over the run")
    p.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON ('-' = stdout)")
    p.add_argument("--no-plot", action="store_true", help="skip the RSS figure")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.set_defaults(func=cmd_soak)


#: Parser builders, in the order of ``delta-gym --help``. Add new subcommands here.
SUBCOMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    add_bench,
    add_zwidth_scan,
    add_curves,
    add_train,
    add_sweep,
    add_hyperparams,
    add_paper,
    add_workspace,
    add_bench_model,
    add_urdf,
    add_validate,
    add_bench_sim,
    add_calibrate,
    add_identify,
    add_fit_law,
    add_bench_env,
    add_record,
    add_soak,
]


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="delta-gym", description="Simulator and benchmark for a cable-driven 3-DOF delta haptic device."
    )
    debug_help = "show the full traceback of an error (default: one line on stderr)"
    parser.add_argument("--debug", action="store_true", help=debug_help)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add in SUBCOMMANDS:
        add(sub)
    parser.commands = dict(sub.choices)
    for p in sub.choices.values():  # ``delta-gym bench --debug`` works too
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=debug_help)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``delta-gym`` console script; returns the exit status.

    Bad input (a ``DeltaInputError``, or an argparse error) ends with one line on stderr,
    ``delta-gym <command>: error: ...``, and status 2; any other failure with one line and status 1.
    ``--debug`` lets the exception through, with its traceback."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except DeltaInputError as exc:
        if args.debug:
            raise
        print_error(args.command, one_line(exc))
        return 2
    except KeyboardInterrupt:
        if args.debug:
            raise
        print_error(args.command, "interrupted")
        return 130
    except Exception as exc:  # noqa: BLE001 - the CLI's contract: one line unless --debug
        if args.debug:
            raise
        print_error(args.command, f"{type(exc).__name__}: {one_line(exc)} (run with --debug for the traceback)")
        return 1


if __name__ == "__main__":
    raise SystemExit(main())

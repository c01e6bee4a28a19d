"""The simulated device's commands: ``validate``, ``bench-sim``, ``calibrate`` and ``identify``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from delta_gym.cli.args import (
    calibration_file,
    check_output_file,
    finite_float,
    int_at_least,
    nonnegative_int,
)
from delta_gym.cli.common import (
    DEFAULT_OUT_ROOT,
    add_out,
    add_params,
    check_outputs,
    output_dir,
    params_of,
    write_json,
)
from delta_gym.errors import DeltaInputError

# --- validate ------------------------------------------------------------------------------------


def cmd_validate(args: argparse.Namespace) -> int:
    """Validate the simulated device against the analytic model, print its figures, write its files."""
    check_outputs(args)
    from delta_gym.checks.suite import run_validation
    from delta_gym.report.console import c_stdout_to_stderr, console, rich_progress
    from delta_gym.report.validation import validation_table, write_validation

    to_stdout = args.json == "-"
    con = console(stderr=to_stdout)
    with c_stdout_to_stderr(to_stdout), rich_progress(not args.no_progress, stderr=to_stdout) as progress:
        result = run_validation(quick=args.quick, progress=progress, params=params_of(args))
    summary = write_validation(result, output_dir(args))
    con.print(validation_table(summary))
    for path in summary["files"]:
        con.print(f"wrote {path}")
    con.print(f"wrote {output_dir(args) / 'validation.json'}")
    write_json(summary, args.json, con)
    return 0


def add_validate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="validate the PyBullet device against the analytic model (Figs. 7-9 etc.)")
    add_out(p)
    p.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON ('-' = stdout)")
    p.add_argument("--quick", action="store_true", help="small sizes: a smoke run (about 10 s)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    add_params(p)
    p.set_defaults(func=cmd_validate)


# --- bench-sim -----------------------------------------------------------------------------------


def cmd_bench_sim(args: argparse.Namespace) -> int:
    """Speed of the PyBullet device and the solver's accuracy-versus-speed trade-off; ``--json -``
    writes the JSON to stdout (the tables then go to stderr)."""
    check_outputs(args, out_dir=False)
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
        write_json(soak, args.json, con)
        return 0
    with c_stdout_to_stderr(to_stdout), rich_progress(not args.no_progress, stderr=True) as progress:
        result = run_sim_benchmark(config, progress=progress, params=params_of(args))
    title = "delta_gym simulation benchmark" + (" (quick: not representative)" if args.quick else "")
    for table in sim_speed_tables(result, title):
        con.print(table)
    write_json(as_json(result), args.json, con)
    return 0


def add_bench_sim(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-sim", help="benchmark the PyBullet device (steps/s, solver trade-off)")
    p.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON ('-' = stdout)")
    p.add_argument("--quick", action="store_true", help="small sizes: a smoke run, numbers not representative")
    p.add_argument("--no-progress", action="store_true", help="do not print the sweep's progress")
    add_params(p)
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

    sim = DeltaSim(params_of(args))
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
    add_params(p)
    p.set_defaults(func=cmd_calibrate)


# --- identify ------------------------------------------------------------------------------------


def cmd_identify(args: argparse.Namespace) -> int:
    """Record excitation data on the simulated device and identify its lumped inertia and friction."""
    path = check_output_file(Path(args.out) if args.out else DEFAULT_OUT_ROOT / "identify" / "dynamics.json", "--out")
    if not args.duration > 0:
        raise DeltaInputError(f"--duration must be > 0 seconds, got {args.duration:g}")
    from delta_gym.bench.friction import identify_scaled_device
    from delta_gym.firmware.identification import observer_friction_scale
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.identification import identification_table

    with rich_progress(not args.no_progress) as progress:
        result = identify_scaled_device(args.coulomb_scale, args.duration, args.seed, args.calibration, progress)
    path = result.write(path)
    con = console()
    con.print(identification_table(result))
    con.print(f"wrote {path} (use it with IdentifiedDynamicsController(dynamics='{path}'))")
    scale = observer_friction_scale(result.dynamics)
    con.print(
        f"its Coulomb friction is x{scale:.3f} the shipped model's: run a controller without a force sensor on"
        f" this device with observer_friction_scale {scale:.3f} (times any margin it was trained with), and a"
        f" law that feeds the friction forward on this file (FittedLawController(dynamics='{path}'))"
    )
    return 0


def add_identify(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("identify", help="identify the lumped inertia and friction from simulated excitation data")
    p.add_argument("--out", metavar="FILE", default=None, help="dynamics JSON (default out/identify/dynamics.json)")
    p.add_argument("--duration", type=finite_float, default=20.0, help="seconds of excitation")
    p.add_argument("--seed", type=nonnegative_int, default=555)
    p.add_argument(
        "--coulomb-scale",
        type=finite_float,
        default=1.0,
        help="the simulated device's Coulomb friction, motor and bearing, over the nominal one",
    )
    p.add_argument(
        "--calibration",
        type=calibration_file,
        default=None,
        help="calibration JSON of the gravity model (default: shipped)",
    )
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_identify)

"""The benchmarks: ``bench``, ``bench-compare``, ``bench-env``, ``bench-learner`` and ``soak`` (the Z-width's
diagnostics are in ``cli.zwidth``)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from delta_gym.cli.args import (
    calibration_file,
    env_id,
    int_at_least,
    nonnegative_int,
    policy_file,
    positive_int,
)
from delta_gym.cli.common import (
    add_jobs,
    add_out,
    add_params,
    add_trust,
    check_outputs,
    params_of,
    warn_untrusted_policy,
    write_json,
)
from delta_gym.errors import DeltaInputError

# --- bench ---------------------------------------------------------------------------------------


def cmd_bench(args: argparse.Namespace) -> int:
    """The compensation-quality benchmark over every controller."""
    out = check_outputs(args)
    warn_untrusted_policy(args)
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
            params=params_of(args) if args.params else None,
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
    add_out(p)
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
    add_trust(p)
    add_jobs(p)
    p.add_argument("--no-progress", action="store_true")
    add_params(p)
    p.set_defaults(func=cmd_bench)


def cmd_bench_compare(args: argparse.Namespace) -> int:
    """Two benchmark runs metric by metric: how far two machines or two numerics apart are."""
    from delta_gym.report.benchmark import compare_benchmarks, comparison_table
    from delta_gym.report.console import console

    runs = []
    for path in args.runs:
        file = path / "benchmark.json" if path.is_dir() else path
        try:
            runs.append(json.loads(file.read_text())["results"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise DeltaInputError(f"not a benchmark.json of delta-gym bench: {file} ({exc})") from None
    try:
        rows, same = compare_benchmarks(*runs)
    except ValueError as exc:
        raise DeltaInputError(f"{args.runs[0]} and {args.runs[1]} score {exc}") from None
    console(width=None if sys.stdout.isatty() else 140).print(comparison_table(rows, same, ("A", "B")))
    return 0


def add_bench_compare(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-compare", help="two benchmark.json files metric by metric (two machines or numerics)")
    p.add_argument("runs", nargs=2, type=Path, metavar="RUN", help="benchmark.json, or the folder holding it (A, B)")
    p.set_defaults(func=cmd_bench_compare)


# --- bench-env -----------------------------------------------------------------------------------


def cmd_bench_env(args: argparse.Namespace) -> int:
    """Control steps per second of each env and its overhead against the bare simulation."""
    check_outputs(args, out_dir=False)
    from delta_gym.bench.env_speed import run_env_benchmark
    from delta_gym.report.console import console
    from delta_gym.report.speed import env_speed_table

    result = run_env_benchmark(steps=args.steps, repeats=args.repeats, params=params_of(args) if args.params else None)
    con = console()
    con.print(env_speed_table(result))
    write_json(result, args.json, con)
    return 0


def add_bench_env(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-env", help="benchmark the Gymnasium envs (steps/s, overhead over the simulation)")
    p.add_argument("--steps", type=positive_int, default=400, help="control steps per repeat")
    p.add_argument("--repeats", type=positive_int, default=5, help="repeats of every loop (interleaved)")
    p.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON")
    add_params(p)
    p.set_defaults(func=cmd_bench_env)


def cmd_bench_learner(args: argparse.Namespace) -> int:
    """Seconds per 1,000 env steps of SB3's SAC and sbx's on a recipe, side by side."""
    check_outputs(args, out_dir=False)
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.speed import learner_speed_table
    from delta_gym.training.learner_speed import run_learner_speed, sbx_available

    with rich_progress(not args.no_progress) as progress:
        result = run_learner_speed(args.env, steps=args.steps, repeats=args.repeats, progress=progress)
    con = console()
    con.print(learner_speed_table(result))
    if not sbx_available():
        con.print("sbx is not installed (pip install sbx-rl): SB3 alone was timed")
    write_json(result, args.json, con)
    return 0


def add_bench_learner(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-learner", help="benchmark SB3's SAC against sbx's (JAX) on a shipped recipe")
    p.add_argument("--env", type=env_id, default="DeltaHaptic-v0", help="env id of the recipe (sac.yml)")
    p.add_argument("--steps", type=positive_int, default=2000, help="timed env steps per repeat, past the warm-up")
    p.add_argument("--repeats", type=positive_int, default=3, help="repeats of each learner (interleaved)")
    p.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_bench_learner)


# --- soak ----------------------------------------------------------------------------------------


def cmd_soak(args: argparse.Namespace) -> int:
    """A long run with random residual actions: RSS over time, closure error, terminations, exceptions."""
    out = check_outputs(args)
    from delta_gym.bench.soak import run_soak
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.soak import soak_table, write_soak

    with rich_progress(not args.no_progress) as progress:
        result = run_soak(args.steps, args.env, args.seed, args.samples, progress=progress)
    con = console(stderr=args.json == "-")  # ``--json -`` keeps stdout for the JSON
    con.print(soak_table(result))
    for path in write_soak(result, out, plot=not args.no_plot):
        con.print(f"wrote {path}")
    write_json(result.as_json(), args.json, con)
    return 1 if result.exceptions else 0


def add_soak(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("soak", help="soak test: many physics steps with random actions (memory, closure, failures)")
    add_out(p)
    p.add_argument("--steps", type=positive_int, default=1_000_000, help="physics steps (default 1,000,000)")
    p.add_argument("--env", type=env_id, default="DeltaHaptic-v0", help="a delta_gym env id")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the actions and episodes")
    p.add_argument("--samples", type=int_at_least(2), default=200, help="RSS samples over the run")
    p.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON ('-' = stdout)")
    p.add_argument("--no-plot", action="store_true", help="skip the RSS figure")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.set_defaults(func=cmd_soak)

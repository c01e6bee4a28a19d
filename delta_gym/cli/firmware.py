"""The firmware's timing: ``bench-firmware`` (one servo tick's budget) and ``realtime`` (the servo
loop at wall-clock 1 kHz against the simulated device in its own process)."""

from __future__ import annotations

import argparse

from delta_gym.cli.args import finite_float, positive_int
from delta_gym.cli.common import check_outputs, write_json
from delta_gym.errors import DeltaInputError

# --- bench-firmware ------------------------------------------------------------------------------


def _load_controllers(dirs: list[str], backend: str) -> list[tuple[str, object]]:
    from pathlib import Path

    from delta_gym.firmware import load_controller

    for d in dirs:
        if not Path(d).is_dir():
            raise DeltaInputError(f"--controller: no controller folder at {d} (write one with delta-gym export)")
    return [(f"{Path(d).name} ({backend})", load_controller(d, backend)) for d in dirs]


def cmd_bench_firmware(args: argparse.Namespace) -> int:
    """p50 / p99 / max of one servo tick, alone and with each controller's act() every 10th tick."""
    check_outputs(args, out_dir=False)
    from delta_gym.bench.firmware_speed import run_firmware_bench
    from delta_gym.report.console import console, rich_progress
    from delta_gym.report.firmware import firmware_bench_table

    controllers = _load_controllers(args.controller, args.backend)
    with rich_progress(not args.no_progress, stderr=True) as progress:
        result = run_firmware_bench(
            args.ticks, controllers, stand_in=not args.no_stand_in, control_every=args.control_every, progress=progress
        )
    con = console()
    con.print(firmware_bench_table(result))
    write_json(result.to_dict(), args.json, con)
    return 0


def add_bench_firmware(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-firmware", help="the budget of one 1 kHz servo tick: p50 / p99 / max in microseconds")
    p.add_argument("--ticks", type=positive_int, default=1_000_000, help="ticks per case (default: %(default)s)")
    p.add_argument(
        "--controller",
        metavar="DIR",
        action="append",
        default=[],
        help="an exported controller folder (delta-gym export); repeat for several",
    )
    p.add_argument(
        "--backend", choices=("numpy", "onnxruntime"), default="numpy", help="how the controllers run (default: numpy)"
    )
    p.add_argument("--control-every", type=positive_int, default=10, help="ticks per act() call (default: 10, 100 Hz)")
    p.add_argument("--no-stand-in", action="store_true", help="leave out the numpy MLP stand-in [256, 256]")
    p.add_argument("--json", metavar="FILE", default=None, help="also write the figures as JSON ('-': stdout)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_bench_firmware)


# --- realtime ------------------------------------------------------------------------------------


def cmd_realtime(args: argparse.Namespace) -> int:
    """The firmware at wall-clock 1 kHz against the device process; 1 if it stopped on a fault."""
    check_outputs(args, out_dir=False)
    if not args.seconds > 0:
        raise DeltaInputError(f"--seconds must be > 0, got {args.seconds:g}")
    import sys

    from delta_gym.bench.realtime import run_realtime
    from delta_gym.report.console import console
    from delta_gym.report.firmware import realtime_table

    def started(stage: str, done: int, total: int) -> None:
        if done == total:
            print(
                f"device process up: the firmware runs at 1 kHz for {args.seconds:g} s (Ctrl-C stops it)",
                file=sys.stderr,
            )

    for flag, value in (
        ("--seconds", args.seconds),
        ("--reply-timeout", args.reply_timeout),
        ("--watchdog", args.watchdog),
    ):
        if not value > 0:
            raise DeltaInputError(f"{flag} must be > 0 s, got {value:g}")
    result = run_realtime(
        args.seconds, args.miss_streak, args.seed, args.reply_timeout, args.watchdog, progress=started
    )
    con = console()
    con.print(realtime_table(result))
    write_json(result.to_dict(), args.json, con)
    if result.reason == "interrupted":
        return 130
    return 0 if result.reason == "done" else 1


def add_realtime(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("realtime", help="the firmware at wall-clock 1 kHz against the simulated device's process")
    p.add_argument("--seconds", type=finite_float, default=10.0, help="wall-clock length (default: %(default)s)")
    p.add_argument(
        "--miss-streak",
        type=positive_int,
        default=20,
        help="stop after this many missed deadlines in a row (default: 20)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the operator's free-space reaches (default: 0)")
    p.add_argument(
        "--reply-timeout", type=finite_float, default=0.05, help="device lost after this silence, s (default: 0.05)"
    )
    p.add_argument(
        "--watchdog",
        type=finite_float,
        default=0.5,
        help="the device zeroes torque after this silence, s (default: 0.5)",
    )
    p.add_argument("--json", metavar="FILE", default=None, help="also write the figures as JSON ('-': stdout)")
    p.set_defaults(func=cmd_realtime)

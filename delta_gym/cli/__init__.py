"""``delta-gym`` command line: one small function per subcommand, one module per group of them.

The groups: ``model`` (workspace, paper, bench-model, urdf), ``device`` (validate, bench-sim,
calibrate, identify), ``bench`` (bench, zwidth-scan, zwidth-depths, bench-env, soak), ``friction``
(letgo-friction), ``train`` (train, hyperparams, sweep, fit-law), ``distill``, ``record`` (curves,
record) and ``firmware`` (bench-firmware, realtime); ``args`` checks arguments and ``common`` holds
what the commands share. To add a subcommand, write ``def cmd_name(args) -> int`` in its group
(import heavy modules inside it, so that ``delta-gym --help`` stays fast), and a ``def
add_name(subparsers)`` that builds its parser and calls ``set_defaults(func=cmd_name)``; then list
the adder in ``SUBCOMMANDS``. Commands compute through the lower layers and print, plot and write
through ``delta_gym.report``.
"""

from __future__ import annotations

import argparse
import errno
from collections.abc import Callable, Sequence

from delta_gym.cli.args import Parser, one_line, print_error
from delta_gym.cli.bench import (
    add_bench,
    add_bench_compare,
    add_bench_env,
    add_bench_learner,
    add_soak,
)
from delta_gym.cli.device import add_bench_sim, add_calibrate, add_identify, add_validate
from delta_gym.cli.distill import add_distill
from delta_gym.cli.export import add_export
from delta_gym.cli.firmware import add_bench_firmware, add_realtime
from delta_gym.cli.friction import add_letgo_friction
from delta_gym.cli.model import add_bench_model, add_paper, add_urdf, add_workspace
from delta_gym.cli.record import add_curves, add_record
from delta_gym.cli.train import add_fit_law, add_hyperparams, add_sweep, add_train
from delta_gym.cli.zwidth import add_zwidth_depths, add_zwidth_scan
from delta_gym.errors import DeltaInputError

__all__ = ["SUBCOMMANDS", "build_parser", "main"]

#: OSErrors about a path itself (too long, missing, not a folder, a folder, not allowed): the user's
#: input, so exit 2 with one line; other OSErrors stay internal errors.
_PATH_ERRNOS = frozenset(
    {errno.ENAMETOOLONG, errno.ENOENT, errno.ENOTDIR, errno.EISDIR, errno.EACCES, errno.EEXIST, errno.EROFS}
)

#: Parser builders, in the order of ``delta-gym --help``. Add new subcommands here.
SUBCOMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    add_bench,
    add_bench_compare,
    add_zwidth_scan,
    add_zwidth_depths,
    add_letgo_friction,
    add_export,
    add_curves,
    add_train,
    add_distill,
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
    add_bench_learner,
    add_record,
    add_soak,
    add_bench_firmware,
    add_realtime,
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
    except OSError as exc:  # a path the user gave that the system refuses (too long, not a folder ...)
        if args.debug or exc.errno not in _PATH_ERRNOS or not exc.filename:
            if args.debug:
                raise
            print_error(args.command, f"{type(exc).__name__}: {one_line(exc)} (run with --debug for the traceback)")
            return 1
        print_error(args.command, f"{one_line(exc.filename)}: {exc.strerror}")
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

"""Argument checking of the ``delta-gym`` command line: the parser class, argparse types, and the
checks of input files and output paths that run before a command starts its work.

Bad input ends a command with one line on stderr, ``delta-gym <command>: error: ...``, and exit
status 2: argparse's own errors through ``Parser.error``, the checks here through
``DeltaInputError`` (which ``delta_gym.cli.main`` turns into that line).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from delta_gym.errors import DeltaInputError, redact_url


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, ``<prog>: error: <message>``, exit status 2
    (argparse's default prints the whole usage first)."""

    #: The subcommands' parsers (set by ``delta_gym.cli.build_parser``), so that unknown arguments
    #: are reported by the subcommand they were given to.
    commands: dict[str, argparse.ArgumentParser] = {}

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def parse_args(self, args=None, namespace=None):  # type: ignore[override]
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            target = self.commands.get(getattr(parsed, "command", None) or "", self)
            target.error(f"unrecognized arguments: {' '.join(extras)}")
        return parsed


def int_at_least(low: int) -> Callable[[str], int]:
    """An argparse type: an integer >= ``low``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {value}")
        return value

    parse.__name__ = f"integer >= {low}"
    return parse


positive_int = int_at_least(1)
nonnegative_int = int_at_least(0)


def finite_float(text: str) -> float:
    """An argparse type: a finite float (range checks belong to the parameter's own class)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def calibration_file(text: str) -> str:
    """An argparse type: a calibration JSON that loads (checked before any work starts)."""
    from delta_gym.model.statics import load_calibration

    try:
        load_calibration(text)
    except DeltaInputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def policy_file(text: str) -> str:
    """An argparse type: an existing policy zip (``run/policy`` finds ``run/policy.zip`` too), a run
    folder of ``delta-gym train`` or ``rl_zoo3.train`` that holds one, or an exported controller folder;
    a zip must be a zip archive and its metadata JSON must read
    (``delta_gym.control.policy_file.check_policy_file``)."""
    from delta_gym.control.policy_file import check_policy_file

    path = Path(text)
    if path.is_dir() and (path / "controller.json").is_file():
        return text
    if path.is_dir() and not any(path.glob("*.zip")):
        raise argparse.ArgumentTypeError(f"{text!r} is a directory without a policy .zip file or controller.json")
    if not path.exists() and not (path.suffix != ".zip" and path.with_name(path.name + ".zip").is_file()):
        raise argparse.ArgumentTypeError(f"policy file {text!r} does not exist")
    try:
        check_policy_file(path)
    except DeltaInputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if not path.exists():
        return str(path.with_name(path.name + ".zip"))
    return text


def env_id(text: str) -> str:
    """An argparse type: a registered delta_gym env id."""
    from delta_gym.envs.registration import ENV_IDS

    name = text.removeprefix("delta_gym:")
    if name not in ENV_IDS:
        raise argparse.ArgumentTypeError(f"unknown env {text!r}; choose one of {', '.join(ENV_IDS)}")
    return name


def _probe_directory(path: Path, flag: str) -> None:
    """Create ``path`` (with parents) and write a scratch file into it, or raise DeltaInputError."""
    if "\x00" in str(path):
        raise DeltaInputError(f"{flag} {str(path)!r} holds a NUL character")
    if path.exists() and not path.is_dir():
        raise DeltaInputError(f"{flag} {str(path)!r} exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise DeltaInputError(f"{flag} {str(path)!r} is not a writable directory ({exc.strerror or exc})") from None


def check_output_dir(path: str | Path, flag: str = "--out") -> Path:
    """``path`` as a directory that exists (created now) and is writable, before any work starts."""
    path = Path(path)
    _probe_directory(path, flag)
    return path


def check_output_file(path: str | Path | None, flag: str) -> Path | None:
    """A file path whose folder is writable (created now) and which is not a directory; None and
    '-' (stdout) pass through as None."""
    if path is None or str(path) == "-":
        return None
    path = Path(path)
    if "\x00" in str(path):
        raise DeltaInputError(f"{flag} {str(path)!r} holds a NUL character")
    if path.is_dir():
        raise DeltaInputError(f"{flag} {str(path)!r} is a directory, not a file")
    _probe_directory(path.parent if str(path.parent) else Path("."), flag)
    if path.exists() and not os.access(path, os.W_OK):
        raise DeltaInputError(f"{flag} {str(path)!r} is not writable")
    return path


def one_line(exc: BaseException) -> str:
    """An exception's message on one line."""
    text = redact_url(" ".join(str(exc).split()))  # a storage URL's password never reaches the terminal
    return text or type(exc).__name__


def print_error(command: str | None, message: str) -> None:
    """The one line of a failed command on stderr."""
    prog = "delta-gym" + (f" {command}" if command else "")
    sys.stderr.write(f"{prog}: error: {message}\n")

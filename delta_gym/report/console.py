"""The terminal: consoles, progress bars for ``ProgressHook`` computations, and keeping stdout clean."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from delta_gym.progress import ProgressHook


def console(stderr: bool = False, width: int | None = None) -> Console:
    """A rich console; when not on a terminal (a pipe, CI) wide enough for the widest table."""
    stream = sys.stderr if stderr else sys.stdout
    return Console(stderr=stderr, width=width if width is not None else (None if stream.isatty() else 200))


@contextlib.contextmanager
def rich_progress(enabled: bool = True, stderr: bool = False) -> Iterator[ProgressHook | None]:
    """A ``ProgressHook`` that draws one rich progress bar per stage (None when not ``enabled``)."""
    if not enabled:
        yield None
        return
    columns = (TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed:,}/{task.total:,}"))
    with Progress(*columns, TimeElapsedColumn(), console=Console(stderr=stderr), transient=True) as bar:
        tasks: dict[str, int] = {}

        def hook(stage: str, done: int, total: int) -> None:
            key = stage.split(":")[0]
            if key not in tasks:
                tasks[key] = bar.add_task(stage, total=total)
            bar.update(tasks[key], completed=done, total=total, description=stage)

        yield hook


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

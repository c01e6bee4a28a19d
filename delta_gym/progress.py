"""Progress hooks: how long computations report progress without printing.

A computation that takes seconds or more accepts ``progress: ProgressHook | None`` and calls it as
``progress(stage, done, total)`` with the work done so far in that stage. It never prints: the CLI
(through ``delta_gym.report.console.rich_progress``) turns the calls into progress bars.
"""

from __future__ import annotations

from collections.abc import Callable

#: ``(stage description, units done so far, total units of the stage)``.
ProgressHook = Callable[[str, int, int], None]


def report(hook: ProgressHook | None, stage: str, done: int, total: int) -> None:
    """Call ``hook`` if there is one."""
    if hook is not None:
        hook(stage, done, total)

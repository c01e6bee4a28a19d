"""Independent units of work in worker processes, results in the order of the units.

The long commands (``delta-gym bench``, ``zwidth-scan``) split into units that share nothing but
their inputs: every unit builds its own simulator and resets its controller, so its result does not
depend on which process runs it or on what ran there before. Workers are spawned (never forked:
PyBullet and torch keep threads and native state that a fork would copy half-made) and run torch
on one thread; ``jobs=1`` runs the units in this process, also on one torch thread, so the results
are the same, bit for bit, for any job count.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import TypeVar

from delta_gym.errors import DeltaInputError
from delta_gym.progress import ProgressHook, report

U = TypeVar("U")
R = TypeVar("R")


def default_jobs() -> int:
    """Every core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def check_jobs(jobs: int | None) -> int:
    """``jobs`` as a positive count (None: ``default_jobs``)."""
    if jobs is None:
        return default_jobs()
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise DeltaInputError(f"jobs must be a positive integer, got {jobs!r}")
    return jobs


@contextlib.contextmanager
def one_torch_thread() -> Iterator[None]:
    """torch on one thread while active, if torch is loaded (the workers' setting)."""
    torch = sys.modules.get("torch")
    if torch is None:
        yield
        return
    saved = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(saved)


def _init_worker() -> None:
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    with contextlib.suppress(ImportError):
        import torch

        torch.set_num_threads(1)


def run_units(
    fn: Callable[[U], R],
    units: Sequence[U],
    jobs: int = 1,
    progress: ProgressHook | None = None,
    stage: str = "work",
    label: Callable[[U], str] = str,
    cost: Callable[[U], float] | None = None,
) -> list[R]:
    """``[fn(u) for u in units]``, on ``jobs`` worker processes when ``jobs > 1``.

    ``fn`` and the units must pickle (``fn`` a module-level function). ``cost`` (larger runs
    longer) orders the submissions, the longest first, so the workers finish together; it never
    changes a result. Progress is reported as units finish: ``"<stage>: <label of the last>"``.
    """
    jobs = check_jobs(jobs)
    n = len(units)
    if jobs == 1 or n <= 1:
        out = []
        with one_torch_thread():
            for k, u in enumerate(units):
                report(progress, f"{stage}: {label(u)}", k, n)
                out.append(fn(u))
        report(progress, stage, n, n)
        return out
    order = sorted(range(n), key=lambda i: -cost(units[i])) if cost else list(range(n))
    results: dict[int, R] = {}
    ctx = multiprocessing.get_context("spawn")
    report(progress, f"{stage}: {min(jobs, n)} workers starting", 0, n)
    pool = ProcessPoolExecutor(max_workers=min(jobs, n), mp_context=ctx, initializer=_init_worker)
    try:
        pending = {pool.submit(fn, units[i]): i for i in order}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                i = pending.pop(fut)
                results[i] = fut.result()
                report(progress, f"{stage}: {label(units[i])}", len(results), n)
    finally:  # on an error or Ctrl-C, the units not started yet are dropped, not run
        pool.shutdown(wait=True, cancel_futures=True)
    return [results[i] for i in range(n)]

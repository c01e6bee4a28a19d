"""The servo loop at wall-clock rate: absolute deadlines, a missed-deadline streak stops it.

Tick k is scheduled at ``t0 + k * dt``: the loop sleeps until ``spin_s`` before the deadline, then
spins on ``time.perf_counter`` (a sleep alone wakes up tens of microseconds late). A tick *misses*
when it ends after the next deadline; a late tick starts at once, and a start later than one whole
period moves the schedule on (``resyncs``) rather than catching up in a burst of ticks (each tick is
one physics tick of the device). ``miss_streak`` misses in a row, a lost device (``LinkLost``) or
``KeyboardInterrupt`` stop the loop; the caller then zeroes the torques (``LinkDevice.stop``).
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from delta_gym.errors import check_int
from delta_gym.firmware.link import LinkLost

#: Why a paced run ended.
STOP_REASONS = ("done", "deadline misses", "device lost", "interrupted")


@dataclass
class PacedRun:
    """What a paced run measured: per tick (only the first ``ticks`` entries are filled) the start's
    lateness (ns), the tick's duration (ns), the device's latency from reading to applied torque (ns,
    -1 where unknown); the misses, the longest streak, why it stopped, and how often the schedule was re-anchored."""

    ticks: int
    start_late_ns: np.ndarray
    duration_ns: np.ndarray
    latency_ns: np.ndarray
    misses: int
    longest_streak: int
    reason: str
    detail: str = ""
    resyncs: int = 0


def run_paced(
    tick: Callable[[], None],
    ticks: int,
    dt_s: float,
    miss_streak: int = 20,
    spin_s: float = 2e-4,
    latency: Callable[[], int] | None = None,
    on_tick: Callable[[int], None] | None = None,
) -> PacedRun:
    """Run ``tick()`` ``ticks`` times at deadlines ``dt_s`` apart (see the module docstring).
    ``latency()`` (ns) is recorded after each tick; ``on_tick(k)`` runs inside tick k (a test's hook)."""
    ticks = check_int(ticks, "ticks", 1)
    miss_streak = check_int(miss_streak, "miss_streak", 1)
    late = np.zeros(ticks, dtype=np.int64)
    dur = np.zeros(ticks, dtype=np.int64)
    lat = np.full(ticks, -1, dtype=np.int64)
    clock, sleep = time.perf_counter_ns, time.sleep
    dt_ns = int(round(dt_s * 1e9))
    spin_ns = int(spin_s * 1e9)
    misses = streak = longest = resyncs = 0
    reason, detail = "done", ""
    k = 0
    t0 = clock() + dt_ns
    collecting = gc.isenabled()
    gc.disable()  # a collection is a pause of milliseconds: none while the loop runs
    try:
        while k < ticks:
            deadline = t0 + k * dt_ns
            now = clock()
            if deadline - now > spin_ns:
                sleep((deadline - now - spin_ns) / 1e9)
            while clock() < deadline:
                pass
            start = clock()
            late[k] = start - deadline
            if start - deadline > dt_ns:  # a whole period late: re-anchor the schedule at this start
                t0 += start - deadline
                resyncs += 1
            tick()
            if on_tick is not None:
                on_tick(k)
            end = clock()
            dur[k] = end - start
            if latency is not None:
                lat[k] = latency()
            k += 1
            if end > deadline + dt_ns:
                misses += 1
                streak += 1
                longest = max(longest, streak)
                if streak >= miss_streak:
                    reason, detail = "deadline misses", f"{streak} missed deadlines in a row"
                    break
            else:
                streak = 0
    except LinkLost as exc:
        reason, detail = "device lost", str(exc)
    except KeyboardInterrupt:
        reason, detail = "interrupted", "SIGINT"
    finally:
        if collecting:
            gc.enable()
    return PacedRun(k, late, dur, lat, misses, longest, reason, detail, resyncs)

"""``delta-gym realtime``: the firmware at wall-clock 1 kHz against the simulated device in its own process.

The device process (``bench.realtime_device.DeviceServer``: ``DeltaSim`` and the operator's hand)
listens on a Unix socket in a private temporary directory; this process runs the fitted law's servo
loop (as ``bench.firmware_speed`` times it) on a ``firmware.link.LinkDevice``, paced by
``firmware.pacing.run_paced``. Whatever ends the run (its length, a missed-deadline streak, a lost
device, Ctrl-C), the firmware then commands zero torque and stops the device, and the device process
is joined (terminated if it does not exit).
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from delta_gym.bench.realtime_device import serve_device
from delta_gym.control.base import controller_env_kwargs
from delta_gym.control.dynamics_ff import FittedLawController
from delta_gym.device.drive import DriveParams
from delta_gym.errors import DeltaInputError, check_int, check_number
from delta_gym.firmware.gate import as_gate, as_hand_gate
from delta_gym.firmware.link import LinkDevice, LinkLost
from delta_gym.firmware.observer import identified_observer
from delta_gym.firmware.pacing import run_paced
from delta_gym.firmware.protocol import DeviceProtocol
from delta_gym.firmware.safety import as_boundary
from delta_gym.firmware.servo import ServoLoop
from delta_gym.model.params import DEFAULT_PARAMS
from delta_gym.model.statics import make_compensator
from delta_gym.progress import ProgressHook, report

#: The issue's target: deadline misses on a quiet 2-core machine (%).
TARGET_MISS_PERCENT = 1.0


def fitted_law_servo(device: DeviceProtocol) -> ServoLoop:
    """The fitted law's device controller (``FittedLawController``'s options) plus the hand gate, on
    ``device``, built from the datasheet alone (no simulator in this process)."""
    kw = controller_env_kwargs(FittedLawController())
    drive = DriveParams()
    params = device.params
    comp = make_compensator(kw["compensator"], params)
    observer = identified_observer(params, comp, drive, device.dt_s)
    return ServoLoop(
        device,
        comp,
        residual_law=kw["residual_law"],
        observer=observer if kw.get("observer") else None,
        contact_gate=as_gate(kw.get("contact_gate")),
        soft_boundary=as_boundary(kw.get("soft_boundary")),
        hand_gate=as_hand_gate(True),
    )


def _stats_us(ns: np.ndarray) -> dict:
    if ns.size == 0:
        return {"p50": None, "p99": None, "max": None}
    us = ns.astype(np.float64) / 1e3
    p50, p99 = np.percentile(us, [50, 99])
    return {"p50": float(p50), "p99": float(p99), "max": float(us.max())}


@dataclass
class RealtimeResult:
    """A real-time run: ticks run of those asked, misses, jitter of the tick start (|late|), tick
    durations, the schedule's re-anchorings (a start a whole period late), the device's
    reading-to-torque latency (us: p50, p99, max), why it stopped, whether the device confirmed the
    stop, the device's own report and the load averages before and after."""

    ticks_asked: int
    ticks: int
    misses: int
    longest_streak: int
    resyncs: int
    reason: str
    detail: str
    jitter_us: dict
    duration_us: dict
    latency_us: dict
    stop_confirmed: bool
    device: dict
    device_exitcode: int | None
    load_before: tuple | None
    load_after: tuple | None

    @property
    def miss_percent(self) -> float:
        return 100.0 * self.misses / max(1, self.ticks)

    def to_dict(self) -> dict:
        return {**asdict(self), "miss_percent": self.miss_percent, "target_miss_percent": TARGET_MISS_PERCENT}


def _load() -> tuple | None:
    return os.getloadavg() if hasattr(os, "getloadavg") else None


def run_realtime(
    seconds: float = 10.0,
    miss_streak: int = 20,
    seed: int = 0,
    reply_timeout_s: float = 0.05,
    watchdog_s: float = 0.5,
    on_tick: Callable[[int], None] | None = None,
    progress: ProgressHook | None = None,
    on_ready: Callable[[multiprocessing.Process], None] | None = None,
) -> RealtimeResult:
    """Run the firmware for ``seconds`` of wall clock (see the module docstring). ``on_tick(k)`` runs
    inside tick k and ``on_ready(process)`` once the device is up (tests inject faults there)."""
    seconds = check_number(seconds, "seconds", 0.001, 24 * 3600.0)
    miss_streak = check_int(miss_streak, "miss_streak", 1)
    load_before = _load()
    ctx = multiprocessing.get_context("spawn")  # a fresh interpreter: no PyBullet client inherited
    tmp = tempfile.mkdtemp(prefix="delta-gym-rt-")  # mode 0700
    path = os.path.join(tmp, "device.sock")
    parent, child = ctx.Pipe(duplex=False)
    options = {"seconds": seconds, "seed": seed, "watchdog_s": watchdog_s}
    proc = ctx.Process(target=serve_device, args=(path, options, child), daemon=True, name="delta-gym-device")
    device = None
    stop_confirmed = False
    run = None
    dev_report: dict = {}
    try:
        report(progress, "starting the device process", 0, 1)
        proc.start()
        child.close()
        if not parent.poll(60.0):
            raise DeltaInputError("the device process did not start within 60 s")
        hello = parent.recv()
        if "error" in hello:
            raise DeltaInputError(f"the device process failed: {hello['error']}")
        device = LinkDevice(path, DEFAULT_PARAMS, reply_timeout_s)
        servo = fitted_law_servo(device)
        servo.reset(None)
        report(progress, "starting the device process", 1, 1)
        if on_ready is not None:
            on_ready(proc)
        ticks = max(1, int(round(seconds / device.dt_s)))
        run = run_paced(servo.tick, ticks, device.dt_s, miss_streak, latency=lambda: device.latency_ns, on_tick=on_tick)
    except LinkLost as exc:
        raise DeltaInputError(f"could not talk to the device process: {exc}") from exc
    finally:
        if device is not None:
            stop_confirmed = device.stop()  # zero torque, then STOP
        if parent.poll(2.0):
            try:
                dev_report = parent.recv()
            except EOFError:
                dev_report = {}
        proc.join(5.0)
        if proc.is_alive():
            proc.terminate()
            proc.join(5.0)
        parent.close()
        shutil.rmtree(tmp, ignore_errors=True)
    lat = run.latency_ns[: run.ticks]
    return RealtimeResult(
        ticks_asked=ticks,
        ticks=run.ticks,
        misses=run.misses,
        longest_streak=run.longest_streak,
        resyncs=run.resyncs,
        reason=run.reason,
        detail=run.detail,
        jitter_us=_stats_us(np.abs(run.start_late_ns[: run.ticks])),
        duration_us=_stats_us(run.duration_ns[: run.ticks]),
        latency_us=_stats_us(lat[lat >= 0]),
        stop_confirmed=stop_confirmed,
        device=dev_report,
        device_exitcode=proc.exitcode,
        load_before=load_before,
        load_after=_load(),
    )

"""The budget of one servo tick (``delta-gym bench-firmware``): how long the firmware takes per 1 kHz tick.

The servo loop runs as the fitted law's device controller does (``control.FittedLawController``: the
analytic compensator, the virtual force sensor, the contact gate, the soft boundary, the fitted 1 kHz
law) plus the hand gate, against a ``ReplayDevice``: a ``DeviceProtocol`` that hands back the encoder
readings of a short simulated episode, so that no physics time is counted. Every tick is timed with
``time.perf_counter_ns`` into a preallocated int64 array; the percentiles are numpy's.

Cases: ``servo`` (the tick alone) and, for each controller given, the tick plus, every
``control_every``-th tick (100 Hz against 1 kHz), the observation, one ``act(observation)`` (residual
torque, N m) and ``ServoLoop.set_residual``. ``MlpStandIn`` is a numpy network of the shipped
policies' size, the stand-in for an exported controller.
"""

from __future__ import annotations

import gc
import math
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from delta_gym.control.base import controller_env_kwargs
from delta_gym.control.dynamics_ff import FittedLawController
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.envs.observation import ObservationLayout
from delta_gym.errors import DeltaInputError, check_int
from delta_gym.firmware.servo import ServoLoop
from delta_gym.model.params import DeltaParams
from delta_gym.progress import ProgressHook, report

#: The issue's target: p99 of one tick with the learned controller (us), 10 % of a 1 kHz tick.
TARGET_P99_US = 100.0


class ReplayDevice:
    """A ``DeviceProtocol`` that plays back recorded encoder readings, one per tick (cyclically)."""

    def __init__(self, readings: np.ndarray, params: DeltaParams, dt_s: float, torque_limit_nm: float) -> None:
        self._readings = [tuple(float(v) for v in row) for row in np.asarray(readings, dtype=float)]
        if not self._readings:
            raise DeltaInputError("a replay device needs at least one reading")
        self._params, self._dt, self._limit = params, float(dt_s), float(torque_limit_nm)
        self._i = 0
        self._t = 0.0
        self.last_command: tuple[float, float, float] = (0.0, 0.0, 0.0)

    params = property(lambda self: self._params)
    dt_s = property(lambda self: self._dt)
    time_s = property(lambda self: self._t)
    torque_limit_nm = property(lambda self: self._limit)

    def read_encoders(self) -> tuple[float, float, float]:
        return self._readings[self._i]

    def command_torques(self, torque_nm) -> None:
        self.last_command = torque_nm

    def advance(self) -> None:
        self._i = (self._i + 1) % len(self._readings)
        self._t += self._dt


class MlpStandIn:
    """A numpy MLP of the shipped policies' size (hidden [256, 256], ReLU, tanh out) with random
    weights: ``act(observation) -> residual torque (3,) N m`` (tanh times ``residual_limit_nm``)."""

    def __init__(
        self, obs_size: int, hidden: Sequence[int] = (256, 256), residual_limit_nm: float = 0.5, seed: int = 0
    ):
        rng = np.random.default_rng(seed)
        sizes = [int(obs_size), *map(int, hidden), 3]
        self.weights = [
            (rng.standard_normal((a, b)) / math.sqrt(a)).astype(np.float32)
            for a, b in zip(sizes, sizes[1:], strict=False)
        ]
        self.biases = [np.zeros(b, dtype=np.float32) for b in sizes[1:]]
        self.residual_limit_nm = float(residual_limit_nm)
        self.name = f"numpy MLP stand-in {list(hidden)}"

    def reset(self) -> None:
        pass

    def act(self, observation: np.ndarray) -> np.ndarray:
        h = np.asarray(observation, dtype=np.float32)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ w + b
            h = np.tanh(h) if i == last else np.maximum(h, 0.0)
        return self.residual_limit_nm * h


@dataclass
class TickTiming:
    """One case: per-tick times (us) summarised."""

    name: str
    ticks: int
    p50_us: float
    p99_us: float
    max_us: float
    mean_us: float
    control_ticks_p99_us: float | None = None  # the ticks that ran act(), when there is a controller

    @property
    def within_target(self) -> bool:
        return self.p99_us <= TARGET_P99_US


@dataclass
class FirmwareBenchResult:
    cases: list[TickTiming]
    config: dict
    load_average: tuple[float, float, float] | None = None
    cpu_count: int | None = field(default_factory=os.cpu_count)

    def to_dict(self) -> dict:
        return {
            "cases": [asdict(c) for c in self.cases],
            "config": self.config,
            "target_p99_us": TARGET_P99_US,
            "load_average": self.load_average,
            "cpu_count": self.cpu_count,
        }


class _Recorder:
    """Wraps a device and keeps the reading after each tick (what the firmware will read)."""

    def __init__(self, device) -> None:
        self.device = device
        self.readings: list[tuple[float, float, float]] = []

    def __getattr__(self, name: str):
        return getattr(self.device, name)

    def advance(self) -> None:
        self.device.advance()
        self.readings.append(self.device.read_encoders())


def build_replay_servo(record_ticks: int = 2000, seed: int = 0) -> tuple[ServoLoop, ObservationLayout, float]:
    """The bench's servo loop on a ``ReplayDevice`` of ``record_ticks`` simulated ticks, the layout of
    its observation and the residual limit (N m)."""
    env = DeltaHapticEnv(task="mix", hand_gate=True, **controller_env_kwargs(FittedLawController()))
    try:
        env.reset(seed=seed)
        rec = _Recorder(env.sim)
        env.servo.device = rec  # the env steps the sim itself; the servo advances it through the recorder
        episodes = 0
        while len(rec.readings) < record_ticks:
            _, _, terminated, truncated, _ = env.step(np.zeros(3))
            if terminated or truncated:
                episodes += 1
                env.reset(seed=seed + episodes)
        s = env.servo
        device = ReplayDevice(np.array(rec.readings[:record_ticks]), env.params, env.dt_s, env.sim.torque_limit_nm)
        loop = ServoLoop(
            device,
            s.compensator,
            residual_law=s.residual_law,
            observer=s.observer,
            contact_gate=s.contact_gate,
            soft_boundary=s.soft_boundary,
            hand_gate=s.hand_gate,
            oscillation_gate=s.oscillation_gate,
            dither=s.dither,
        )
        loop.reset(s.force_field)
        return loop, env.layout, env.residual_limit_nm
    finally:
        env.close()


def time_ticks(
    loop: ServoLoop,
    ticks: int,
    controller=None,
    layout: ObservationLayout | None = None,
    control_every: int = 10,
    progress: ProgressHook | None = None,
    stage: str = "servo ticks",
) -> np.ndarray:
    """Per-tick times (ns, int64 (ticks,)): ``loop.tick()`` and, with a controller, every
    ``control_every``-th tick the observation, ``act`` and ``set_residual`` too."""
    ticks = check_int(ticks, "ticks", 1)
    control_every = check_int(control_every, "control_every", 1)
    if controller is not None and layout is None:
        raise DeltaInputError("timing a controller needs the observation layout")
    out = np.empty(ticks, dtype=np.int64)
    clock = time.perf_counter_ns
    tick = loop.tick
    state = loop.state
    zero3 = np.zeros(3)
    last = np.zeros(3)
    chunk = max(1, ticks // 100)
    if controller is not None:
        size = int(getattr(controller, "observation_size", layout.size))
        obs = np.zeros(size, dtype=np.float32)
        n = min(size, layout.size)
        controller.reset()
    was_enabled = gc.isenabled()
    gc.disable()  # a collection is a pause the firmware would not have: timed apart, below
    try:
        for k in range(ticks):
            t0 = clock()
            tick()
            if controller is not None and k % control_every == 0:
                # a controller of another layout gets this one's fields, cut or padded to its size
                obs[:n] = layout.build(state, last, zero3)[:n]
                tau = controller.act(obs)
                loop.set_residual(tau)
            out[k] = clock() - t0
            if k % chunk == 0:
                if was_enabled:
                    gc.collect(0)
                report(progress, stage, k, ticks)
    finally:
        if was_enabled:
            gc.enable()
    report(progress, stage, ticks, ticks)
    return out


def summarise(name: str, ns: np.ndarray, control_every: int | None = None) -> TickTiming:
    us = ns.astype(np.float64) / 1e3
    p50, p99 = np.percentile(us, [50, 99])
    ctrl = None
    if control_every is not None:
        ctrl = float(np.percentile(us[::control_every], 99))
    return TickTiming(name, int(us.size), float(p50), float(p99), float(us.max()), float(us.mean()), ctrl)


def run_firmware_bench(
    ticks: int = 1_000_000,
    controllers: Sequence[tuple[str, object]] = (),
    stand_in: bool = True,
    control_every: int = 10,
    record_ticks: int = 2000,
    progress: ProgressHook | None = None,
) -> FirmwareBenchResult:
    """Time the servo tick alone and with each controller (name, object with ``reset``/``act``);
    ``stand_in`` adds ``MlpStandIn``."""
    loop, layout, limit = build_replay_servo(record_ticks)
    cases = [
        summarise("servo tick (fitted law, observer, gates, soft boundary)", time_ticks(loop, ticks, progress=progress))
    ]
    ctrls = list(controllers)
    if stand_in:
        ctrls.append(("numpy MLP stand-in [256, 256]", MlpStandIn(layout.size, residual_limit_nm=limit)))
    for name, ctrl in ctrls:
        ns = time_ticks(loop, ticks, ctrl, layout, control_every, progress, f"ticks with {name}")
        cases.append(summarise(f"servo tick + {name} every {control_every}th", ns, control_every))
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    config = {"ticks": ticks, "control_every": control_every, "record_ticks": record_ticks, "obs_size": layout.size}
    return FirmwareBenchResult(cases, config, load)

"""Z-width (Colgate and Brown 1994): the stiffest virtual wall a controller renders stably.

A tapping hand (``operator.tasks.TapTask``) presses 10 mm into a horizontal wall, holds 0.5 s, lifts
and pauses, twice in 2.4 s. A wall counts as stable when, over the settled part of every hold (the
last half, after the impact's bounces have had time to die out), the handle stays on the wall and
the rendered force does not buzz: its RMS above a 20 Hz zero-phase low-pass stays below
``buzz_limit_n``. An unstable wall chatters against the hand (a limit cycle through the encoder
quantisation and the loop delay) or bounces it off. The largest stable stiffness is found by
bisection on log K between ``k_min_npm`` and ``k_max_npm``, at each wall damping of
``dampings_nspm``. The force is read at the servo rate, by a probe wrapped around the controller's own 1 kHz law.

``tap_depths_m`` may list several depths: the taps then go to each in turn and the buzz is pooled over
all their holds (``pooled_taps``). Whether a hold hunts through an encoder count depends on where its
equilibrium falls between counts, which the depth and any static force offset move;
``bench.compensation.z_width_by_depth`` measures how far the verdict hangs on it. With
``tap_direction="up"`` the hand taps a ceiling instead of a floor, where a static force error that
leans on the floor pulls the handle off.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from delta_gym.control import Controller
from delta_gym.control.base import controller_env_kwargs
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.errors import DeltaInputError, check_positive
from delta_gym.firmware.identification import zero_phase_lowpass
from delta_gym.firmware.servo import ResidualLaw, ServoState
from delta_gym.operator.tasks import TapTask
from delta_gym.progress import ProgressHook, report

#: Cutoff below which force changes count as the wall's shape rather than buzz (Hz).
BUZZ_CUTOFF_HZ = 20.0
#: Seed of the tapping episodes (the task is deterministic; the seed only fixes the env's generator).
ZWIDTH_SEED = 1_000_900


@dataclass(frozen=True)
class ZWidthConfig:
    """Bisection range and stability criterion of the Z-width search."""

    dampings_nspm: tuple[float, ...] = (0.0, 5.0)
    k_min_npm: float = 500.0
    k_max_npm: float = 64_000.0
    iterations: int = 6
    tap_depths_m: tuple[float, ...] = (0.010,)
    tap_direction: str = "down"
    episode_s: float = 2.4
    hold_s: float = 0.5
    settled_fraction: float = 0.5
    buzz_limit_n: float = 0.1
    contact_fraction: float = 0.5

    @classmethod
    def quick(cls) -> ZWidthConfig:
        return cls(dampings_nspm=(0.0,), iterations=2, episode_s=1.2)


def pooled_taps(cfg: ZWidthConfig, depths_m: Sequence[float]) -> ZWidthConfig:
    """``cfg`` with one tap at each depth of ``depths_m`` (m) in one episode, their holds pooled; the
    episode ends 0.1 s after the last tap, as the benchmark's two taps end in 2.4 s."""
    depths = tuple(check_positive(d, "tap depth") for d in depths_m)
    if not depths:
        raise DeltaInputError("pooled_taps needs at least one tap depth")
    return replace(cfg, tap_depths_m=depths, episode_s=len(depths) * TapTask(hold_s=cfg.hold_s).cycle_s + 0.1)


class _ForceProbe:
    """A residual law that records the rendered force along the wall's normal every servo tick, then
    defers to the controller's own law (if any)."""

    def __init__(self, inner: ResidualLaw | None, normal=(0.0, 0.0, 1.0)) -> None:
        self.inner = inner
        self.normal = tuple(float(v) for v in normal)
        self.time_s: list[float] = []
        self.force_n: list[float] = []

    def reset(self) -> None:
        self.time_s, self.force_n = [], []
        if self.inner is not None:
            self.inner.reset()

    def torque(self, state: ServoState) -> np.ndarray:
        self.time_s.append(state.time_s)
        fx, fy, fz = state.floats("f_des_n")  # plain floats: this runs every servo tick
        nx, ny, nz = self.normal
        self.force_n.append(fx * nx + fy * ny + fz * nz)
        return self.inner.torque(state) if self.inner is not None else np.zeros(3)


def wall_is_stable(
    controller: Controller,
    stiffness_npm: float,
    damping_nspm: float,
    cfg: ZWidthConfig = ZWidthConfig(),
    calibration: str | None = None,
) -> bool:
    """Tap a wall of the given stiffness and damping; True if it renders without chatter (module docstring)."""
    return tapped_wall_buzz_n(controller, stiffness_npm, damping_nspm, cfg, calibration) <= cfg.buzz_limit_n


def tapped_wall_buzz_n(
    controller: Controller,
    stiffness_npm: float,
    damping_nspm: float,
    cfg: ZWidthConfig = ZWidthConfig(),
    calibration: str | None = None,
) -> float:
    """Tap a wall of the given stiffness and damping; the buzz of its settled holds (N, ``wall_buzz_n``;
    infinite when the episode fails or the handle bounces off)."""
    task = TapTask(
        stiffness_npm=stiffness_npm,
        damping_nspm=damping_nspm,
        depth_m=cfg.tap_depths_m,
        hold_s=cfg.hold_s,
        direction=cfg.tap_direction,
    )
    probe = _ForceProbe(getattr(controller, "residual_law", None), task.wall_normal)
    env = DeltaHapticEnv(
        task=task,
        calibration=calibration,
        episode_s=cfg.episode_s,
        **{**controller_env_kwargs(controller), "residual_law": probe},
    )
    try:
        obs, _ = env.reset(seed=ZWIDTH_SEED)
        controller.reset()
        for _ in range(round(cfg.episode_s * env.control_hz)):
            obs, _, terminated, _, _ = env.step(controller.act(obs))
            if terminated:
                return math.inf
    finally:
        env.close()
    t, f = np.asarray(probe.time_s), np.asarray(probe.force_n)
    settled = np.zeros(len(t), dtype=bool)
    start = task.press_s + (1.0 - cfg.settled_fraction) * task.hold_s
    while start < cfg.episode_s:
        settled |= (t >= start) & (t <= start + cfg.settled_fraction * task.hold_s)
        start += task.cycle_s
    return wall_buzz_n(f, settled, cfg.contact_fraction, env.dt_s)


def buzz_scan(
    controller: Controller,
    stiffnesses_npm: Sequence[float],
    cfg: ZWidthConfig = ZWidthConfig(),
    calibration: str | None = None,
    progress: ProgressHook | None = None,
) -> dict[float, list[float]]:
    """The buzz (N) at every stiffness of ``stiffnesses_npm``, per damping of ``cfg``: what the Z-width
    bisection assumes is monotone in the stiffness, to look at."""
    ks = [check_positive(k, "stiffness") for k in stiffnesses_npm]
    out: dict[float, list[float]] = {}
    n, done = len(ks) * len(cfg.dampings_nspm), 0
    for b in cfg.dampings_nspm:
        out[b] = []
        for k in ks:
            out[b].append(tapped_wall_buzz_n(controller, k, b, cfg, calibration))
            done += 1
            report(progress, f"buzz scan: {controller.name}", done, n)
    return out


def wall_buzz_n(force_n: np.ndarray, window: np.ndarray, contact_fraction: float, dt_s: float) -> float:
    """RMS of the rendered force above a 20 Hz zero-phase low-pass over ``window`` (N): the buzz a
    chattering wall makes. Infinite when the handle is off the wall for more than ``1 -
    contact_fraction`` of the window (bounced off)."""
    held = force_n[window]
    if len(held) == 0 or np.mean(held > 0.0) < contact_fraction:
        return math.inf
    smooth = zero_phase_lowpass(force_n[:, None], dt_s, BUZZ_CUTOFF_HZ)[:, 0]
    return float(np.sqrt(np.mean((held - smooth[window]) ** 2)))


def z_width_bracket(
    controller: Controller, cfg: ZWidthConfig, damping_nspm: float, calibration: str | None = None
) -> tuple[float, float]:
    """The bisection's bracket at one wall damping (N/m): the stiffest wall found stable and the
    softest found to buzz. ``(0, k_min_npm)`` when even ``k_min_npm`` chatters; ``(k_max_npm, inf)``
    when nothing up to it does."""
    lo, hi = math.log(cfg.k_min_npm), math.log(cfg.k_max_npm)
    if not wall_is_stable(controller, cfg.k_min_npm, damping_nspm, cfg, calibration):
        return 0.0, cfg.k_min_npm
    if wall_is_stable(controller, cfg.k_max_npm, damping_nspm, cfg, calibration):
        return cfg.k_max_npm, math.inf
    for _ in range(cfg.iterations):
        mid = 0.5 * (lo + hi)
        if wall_is_stable(controller, math.exp(mid), damping_nspm, cfg, calibration):
            lo = mid
        else:
            hi = mid
    return math.exp(lo), math.exp(hi)


def z_width(controller: Controller, cfg: ZWidthConfig = ZWidthConfig(), calibration: str | None = None) -> dict:
    """The largest stable wall stiffness (N/m) at each damping of ``cfg``: ``{damping: stiffness}``.
    0 when even ``k_min_npm`` chatters; ``k_max_npm`` when nothing up to it does."""
    return {b: z_width_bracket(controller, cfg, b, calibration)[0] for b in cfg.dampings_nspm}

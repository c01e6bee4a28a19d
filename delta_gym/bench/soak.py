"""Soak test: a long run of an env with random residual actions, watching what a long training run
would suffer from: memory growth, the loop-closure error, how episodes end, and exceptions.

The env runs with a probe in its 1 kHz servo loop (a residual law that adds zero torque) that reads
the simulated device's loop-closure error at every physics step. Every episode that ends is reset,
as a vector env would; an exception is counted, the env is reset and the run goes on.
"""

from __future__ import annotations

import os
import resource
import time
from collections import Counter
from dataclasses import asdict, dataclass, field

import numpy as np

from delta_gym.device.sim import DeltaSim
from delta_gym.errors import check_choice, check_int
from delta_gym.firmware.servo import ServoState
from delta_gym.progress import ProgressHook, report

#: Consecutive exceptions after which the soak gives up (something is permanently broken).
MAX_CONSECUTIVE_EXCEPTIONS = 20


def rss_mb() -> float:
    """Resident set size of this process now (MB): /proc/self/statm, else the peak from getrusage."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class ClosureProbe:
    """A residual law that adds nothing and records the device's largest loop-closure error."""

    def __init__(self) -> None:
        self.sim: DeltaSim | None = None
        self.max_closure_error_m = 0.0
        self._zero = np.zeros(3)

    def reset(self) -> None:
        pass

    def torque(self, state: ServoState) -> np.ndarray:
        if self.sim is not None:
            err = self.sim.closure_error_m()
            if err > self.max_closure_error_m:
                self.max_closure_error_m = err
        return self._zero


@dataclass
class SoakResult:
    """What ``run_soak`` measured. RSS samples are (physics step, MB)."""

    env_id: str
    seed: int
    physics_steps: int
    control_steps: int
    episodes: int
    wall_s: float
    max_closure_error_m: float
    closure_tol_m: float
    rss_samples: list[tuple[int, float]] = field(default_factory=list)
    terminations: dict[str, int] = field(default_factory=dict)
    truncations: int = 0
    exceptions: dict[str, int] = field(default_factory=dict)
    exception_messages: list[str] = field(default_factory=list)

    @property
    def rss_start_mb(self) -> float:
        return self.rss_samples[0][1] if self.rss_samples else float("nan")

    @property
    def rss_end_mb(self) -> float:
        return self.rss_samples[-1][1] if self.rss_samples else float("nan")

    @property
    def rss_growth_mb_per_100k(self) -> float:
        """Least-squares slope of RSS over physics steps after the first 10 % (warm-up), MB per 100k."""
        pts = np.array(self.rss_samples, dtype=float)
        if len(pts) < 3:
            return float("nan")
        pts = pts[pts[:, 0] >= 0.1 * pts[-1, 0]]
        if len(pts) < 2 or np.ptp(pts[:, 0]) == 0:
            return float("nan")
        return float(np.polyfit(pts[:, 0], pts[:, 1], 1)[0] * 1e5)

    def as_json(self) -> dict:
        out = asdict(self)
        out["rss_samples"] = [[int(s), float(m)] for s, m in self.rss_samples]
        out.update(
            rss_start_mb=self.rss_start_mb,
            rss_end_mb=self.rss_end_mb,
            rss_growth_mb_per_100k=self.rss_growth_mb_per_100k,
            physics_steps_per_s=self.physics_steps / self.wall_s if self.wall_s > 0 else float("nan"),
        )
        return out


def run_soak(
    physics_steps: int,
    env_id: str = "DeltaHaptic-v0",
    seed: int = 0,
    samples: int = 100,
    progress: ProgressHook | None = None,
) -> SoakResult:
    """Run ``env_id`` for ``physics_steps`` physics steps with uniform random actions in [-1, 1]^3
    (seeded), sampling RSS ``samples`` times; see the module docstring."""
    import gymnasium as gym

    from delta_gym.envs.registration import ENV_IDS

    physics_steps = check_int(physics_steps, "physics_steps", 1)
    samples = check_int(samples, "samples", 2)
    check_int(seed, "seed", 0)
    check_choice(env_id, "env_id", tuple(ENV_IDS))
    probe = ClosureProbe()
    env = gym.make(f"delta_gym:{env_id}", residual_law=probe)
    base = env.unwrapped
    probe.sim = base.sim
    n_sub = base.n_substeps
    rng = np.random.default_rng(seed)
    terminations: Counter[str] = Counter()
    exceptions: Counter[str] = Counter()
    messages: list[str] = []
    rss: list[tuple[int, float]] = [(0, rss_mb())]
    sample_every = max(1, physics_steps // samples)
    next_sample = sample_every
    done = control = episodes = truncations = consecutive = 0
    need_reset = True
    t0 = time.perf_counter()

    def failed(exc: Exception) -> None:
        nonlocal consecutive, need_reset
        exceptions[type(exc).__name__] += 1
        if len(messages) < 5:
            messages.append(f"{type(exc).__name__}: {exc}")
        consecutive += 1
        need_reset = True
        if consecutive >= MAX_CONSECUTIVE_EXCEPTIONS:
            raise RuntimeError(f"soak: {consecutive} exceptions in a row, last: {exc}") from exc

    try:
        while done < physics_steps:
            if need_reset:
                try:
                    env.reset(seed=seed * 1_000_003 + episodes)
                except Exception as exc:  # noqa: BLE001 - a soak counts every failure
                    failed(exc)
                    continue
                episodes += 1
                need_reset = False
            try:
                _, _, term, trunc, info = env.step(rng.uniform(-1.0, 1.0, 3).astype(np.float32))
            except Exception as exc:  # noqa: BLE001
                failed(exc)
                continue
            consecutive = 0
            control += 1
            done += n_sub
            if term:
                terminations[str(info.get("failure", "unknown")).split(":")[0]] += 1
                need_reset = True
            elif trunc:
                truncations += 1
                need_reset = True
            if done >= next_sample:
                rss.append((done, rss_mb()))
                next_sample += sample_every
            if control % 1000 == 0:
                report(progress, "soak", min(done, physics_steps), physics_steps)
    finally:
        closure_tol = base.sim.closure_tol_m
        env.close()
    report(progress, "soak", physics_steps, physics_steps)
    return SoakResult(
        env_id=env_id,
        seed=seed,
        physics_steps=done,
        control_steps=control,
        episodes=episodes,
        wall_s=time.perf_counter() - t0,
        max_closure_error_m=probe.max_closure_error_m,
        closure_tol_m=closure_tol,
        rss_samples=rss,
        terminations=dict(terminations),
        truncations=truncations,
        exceptions=dict(exceptions),
        exception_messages=messages,
    )

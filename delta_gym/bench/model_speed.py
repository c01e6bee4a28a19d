"""Benchmark of the analytic model: speed of the compensator and kinematics, and their accuracy.

Not a test: it measures (``delta-gym bench-model`` prints the table). Speed: the median time of one
``GravityCompensator.torque`` call on a single pose (timeit, many repeats), and the median of a few
vectorised calls on 1,000,000 poses (after one warm-up call) for the compensator, FK, IK and the
Jacobian. Accuracy: FK/IK round trip over random working poses, the Jacobian against central finite
differences of the FK, and the compensator against central finite differences of the lumped
potential energy U(alpha). Targets (a 1 kHz haptic loop leaves well under a millisecond for the
model): single pose <= 50 us, 1M poses <= 1 s.
"""

from __future__ import annotations

import statistics
import timeit
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from delta_gym.model.kinematics import (
    forward_kinematics,
    forward_kinematics_masked,
    inverse_kinematics,
    jacobian,
    near_singularity,
    singularity_measures,
)
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.statics import GravityCompensator

SINGLE_TARGET_US = 50.0
BATCH_TARGET_S = 1.0


@dataclass(frozen=True)
class ModelBenchConfig:
    """Sizes of the benchmark; ``quick()`` is a seconds-long smoke run whose timings mean little."""

    batch_size: int = 1_000_000
    batch_repeats: int = 5
    single_number: int = 2_000
    single_repeats: int = 7
    accuracy_poses: int = 10_000
    fd_poses: int = 2_000
    seed: int = 0

    @classmethod
    def quick(cls) -> ModelBenchConfig:
        return cls(
            batch_size=20_000, batch_repeats=2, single_number=200, single_repeats=3, accuracy_poses=1_000, fd_poses=200
        )


@dataclass(frozen=True)
class Measurement:
    """One benchmark line: a value, its unit, an optional target (value must be <= target)."""

    name: str
    value: float
    unit: str
    target: float | None = None

    @property
    def passed(self) -> bool | None:
        return None if self.target is None else bool(self.value <= self.target)


def working_poses(n: int, params: DeltaParams = DEFAULT_PARAMS, seed: int = 0) -> np.ndarray:
    """``n`` random joint vectors within the joint limits, reachable, on the working branch, non-singular."""
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    have = 0
    while have < n:  # rejection sampling: about 97% pass, so this runs once or twice
        alpha = rng.uniform(params.alpha_min_rad, params.alpha_max_rad, size=(int(1.2 * (n - have)) + 16, 3))
        _, ok = forward_kinematics_masked(alpha, params)
        alpha = alpha[ok]
        m = singularity_measures(alpha, params)
        alpha = alpha[~near_singularity(alpha, params) & (m["vw"] > 0).all(axis=-1) & (m["det_v"] > 0)]
        out.append(alpha)
        have += len(alpha)
    return np.concatenate(out)[:n]


def _median_batch_s(func: Callable[[], object], repeats: int) -> float:
    func()  # warm-up: page in the arrays, build caches
    return statistics.median(timeit.repeat(func, number=1, repeat=repeats))


def _max_rel(a: np.ndarray, b: np.ndarray) -> float:
    """Largest entry-wise error relative to the largest entry of each matrix."""
    scale = np.abs(b).max(axis=(-2, -1), keepdims=True)
    return float((np.abs(a - b) / scale).max())


def run_model_benchmark(
    config: ModelBenchConfig = ModelBenchConfig(), params: DeltaParams = DEFAULT_PARAMS
) -> list[Measurement]:
    """Run every measurement and return them in display order."""
    comp = GravityCompensator(params)
    single = working_poses(1, params, config.seed)[0]
    res: list[Measurement] = []

    per_call = timeit.repeat(lambda: comp.torque(single), number=config.single_number, repeat=config.single_repeats)
    res.append(
        Measurement(
            "compensator torque, 1 pose",
            1e6 * statistics.median(per_call) / config.single_number,
            "us",
            SINGLE_TARGET_US,
        )
    )
    force = np.array([0.0, 0.0, 3.0])
    per_call = timeit.repeat(
        lambda: comp.torque(single, force), number=config.single_number, repeat=config.single_repeats
    )
    res.append(
        Measurement(
            "compensator torque + force, 1 pose",
            1e6 * statistics.median(per_call) / config.single_number,
            "us",
            SINGLE_TARGET_US,
        )
    )

    n = config.batch_size
    rng = np.random.default_rng(config.seed + 1)
    base = working_poses(min(n, 100_000), params, config.seed + 1)
    alpha = base[rng.integers(0, len(base), size=n)]
    pos = forward_kinematics(alpha, params)
    label = f"{n:,} poses" if n != 1_000_000 else "1M poses"
    target = BATCH_TARGET_S * n / 1_000_000
    for name, func in (
        ("compensator torque", lambda: comp.torque(alpha)),
        ("forward kinematics", lambda: forward_kinematics(alpha, params)),
        ("inverse kinematics", lambda: inverse_kinematics(pos, params)),
        ("jacobian", lambda: jacobian(alpha, params)),
    ):
        res.append(Measurement(f"{name}, {label}", _median_batch_s(func, config.batch_repeats), "s", target))

    acc = working_poses(config.accuracy_poses, params, config.seed + 2)
    p = forward_kinematics(acc, params)
    back = inverse_kinematics(p, params)
    res.append(Measurement(f"FK/IK roundtrip max |alpha err| ({len(acc):,})", float(np.abs(back - acc).max()), "rad"))
    p_back = forward_kinematics(back, params)
    res.append(
        Measurement(
            f"FK/IK roundtrip max |P err| ({len(acc):,})", float(np.linalg.norm(p_back - p, axis=-1).max()), "m"
        )
    )

    fd = acc[: config.fd_poses]
    h = 1e-6
    eye = np.eye(3)
    # Central differences, vectorised over poses and the three joints: (n, 3 joints, 3).
    plus, minus = fd[:, None, :] + h * eye, fd[:, None, :] - h * eye
    jac_fd = np.swapaxes((forward_kinematics(plus, params) - forward_kinematics(minus, params)) / (2 * h), -1, -2)
    res.append(Measurement(f"J vs FD of FK: max rel err ({len(fd):,})", _max_rel(jacobian(fd, params), jac_fd), "-"))
    du = (comp.potential_energy(plus) - comp.potential_energy(minus)) / (2 * h)
    res.append(
        Measurement(f"torque vs FD dU/dalpha: max err ({len(fd):,})", float(np.abs(comp.torque(fd) - du).max()), "N m")
    )
    return res


def as_json(results: list[Measurement], config: ModelBenchConfig) -> dict:
    """A JSON-ready record of a run."""
    return {"config": asdict(config), "results": [asdict(m) | {"passed": m.passed} for m in results]}

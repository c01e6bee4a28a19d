"""Bootstrap confidence intervals over a benchmark's episodes (or grid points).

A metric is a statistic of per-unit samples: the mean of per-point forces, the pooled RMS of
per-episode sums of squares, the slope of a fit from per-episode sums. ``bootstrap_ci`` resamples
the units with replacement and takes the percentiles of the statistic (Efron's percentile
interval). The generator is seeded from the metric's name, so an interval is the same in every
run, process and job count.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable

import numpy as np

#: Resamples per interval: the percentiles of a 95 % interval move by about 1 % of its width.
N_RESAMPLES = 2000
LEVEL = 0.95

#: A statistic over axis 1 of arrays shaped (resamples, units, ...): one value per resample.
Statistic = Callable[..., np.ndarray]


def bootstrap_ci(
    name: str, statistic: Statistic, *samples: np.ndarray, n_resamples: int = N_RESAMPLES, level: float = LEVEL
) -> list[float]:
    """The ``level`` percentile interval ``[lo, hi]`` of ``statistic`` over the units of ``samples``
    (each with the units on its first axis). With one unit the interval is the point itself."""
    arrays = [np.asarray(s, dtype=float) for s in samples]
    n = len(arrays[0])
    if n < 2:
        value = float(statistic(*(a[None] for a in arrays))[0]) if n else float("nan")
        return [value, value]
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    idx = rng.integers(0, n, size=(n_resamples, n))
    values = np.asarray(statistic(*(a[idx] for a in arrays)), dtype=float)
    tail = 0.5 * (1.0 - level)
    # No interpolation between resamples: an infinite value (a failed episode) stays infinite.
    lo, hi = np.quantile(values, [tail, 1.0 - tail], method="inverted_cdf")
    return [float(lo), float(hi)]


def mean(x: np.ndarray) -> np.ndarray:
    return x.mean(axis=1)


def maximum(x: np.ndarray) -> np.ndarray:
    return x.max(axis=1)


def total(x: np.ndarray) -> np.ndarray:
    return x.sum(axis=1)


def pooled_rms(sum_sq: np.ndarray, count: np.ndarray) -> np.ndarray:
    """sqrt(sum of squares / count) over the resampled units (NaN where no unit counts)."""
    c = count.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(c > 0, np.sqrt(sum_sq.sum(axis=1) / np.where(c > 0, c, 1.0)), np.nan)


def fitted_mass(n: np.ndarray, s_a: np.ndarray, s_f: np.ndarray, s_aa: np.ndarray, s_af: np.ndarray) -> np.ndarray:
    """The apparent mass -(a_c . f_c) / (a_c . a_c) of per-axis centred data, from per-unit sums:
    the count n, and per axis the sums of a, f, a^2 and a f (see ``compensation._free_metrics``)."""
    N, A, F = n.sum(axis=1), s_a.sum(axis=1), s_f.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        safe = np.where(N > 0, N, 1.0)[:, None]
        af = (s_af.sum(axis=1) - A * F / safe).sum(axis=1)
        aa = (s_aa.sum(axis=1) - A * A / safe).sum(axis=1)
        return np.where(aa > 0, -af / np.where(aa > 0, aa, 1.0), np.nan)

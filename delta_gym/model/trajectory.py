"""Intended operator motions: minimum-jerk paths and the random reaching and holding generators.

Pure numpy, base frame (X from the device towards the operator, Z up), SI units. A reach is a
straight minimum-jerk segment (Flash and Hogan 1985) between points of the usable workspace with a
margin from the joint limits (``workspace.safe_segments``); all randomness comes from the caller's
seeded generator.
"""

from __future__ import annotations

import bisect
import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.errors import DeltaInputError, MotionGenerationError, as_vec3
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.workspace import DEFAULT_MARGIN_RAD, safe_positions, safe_segments

#: Peak speed of a minimum-jerk reach of length D and duration T is this times D / T.
MIN_JERK_PEAK_SPEED_FACTOR = 1.875

#: Default boundary between "slow" and "fast" reaches (peak speed, m/s). With the default amplitude
#: (0.02-0.10 m) and reach-time (0.3-1.5 s) ranges peak speeds span 0.025-0.625 m/s; 0.15 m/s
#: splits them roughly in half.
SLOW_FAST_SPLIT_MPS = 0.15

SpeedClass = Literal["any", "slow", "fast"]

# ----------------------------------------------------------------------------------------------
# Minimum-jerk paths


def _check_duration(value: float, name: str, allow_zero: bool = False) -> float:
    value = float(value)
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise DeltaInputError(
            f"{name} must be a {'non-negative' if allow_zero else 'positive'} finite time, got {value}"
        )
    return value


class MinimumJerkPath:
    """A piecewise motion through ``waypoints_m`` (N+1, 3): segment i goes from waypoint i to i+1 in
    ``durations_s[i]`` seconds along a minimum-jerk profile (Flash and Hogan 1985),

        x(t) = x0 + (xf - x0)(10 s^3 - 15 s^4 + 6 s^5),  s = (t - t_i) / T_i,

    with zero velocity and acceleration at both ends. A segment whose two waypoints coincide is a
    pause (hold). Before t = 0 the path holds the first point, after the end the last one. The
    object is immutable once built, so several hands or snapshots can share it.
    """

    __slots__ = ("_waypoints", "_durations", "_starts", "_starts_list", "_segs", "_end", "_duration")

    def __init__(self, waypoints_m: ArrayLike, durations_s: ArrayLike) -> None:
        wp = as_vec3(waypoints_m, "waypoints_m")
        if wp.ndim != 2 or len(wp) < 1:
            raise DeltaInputError(f"waypoints_m must have shape (N+1, 3), got {wp.shape}")
        dur = np.atleast_1d(np.asarray(durations_s, dtype=float))
        if dur.ndim != 1 or len(dur) != len(wp) - 1:
            raise DeltaInputError(f"durations_s must have shape ({len(wp) - 1},), got {dur.shape}")
        if not (np.isfinite(dur).all() and (dur > 0).all()):
            raise DeltaInputError("durations_s must be positive and finite")
        self._waypoints = wp.copy()
        self._waypoints.setflags(write=False)
        self._durations = dur.copy()
        self._durations.setflags(write=False)
        self._starts = np.concatenate([[0.0], np.cumsum(dur)])
        self._starts.setflags(write=False)
        self._starts_list = [float(t) for t in self._starts[:-1]]
        self._duration = float(self._starts[-1])
        # Per segment, plain floats for the fast scalar path: (t0, 1/T, x0, y0, z0, dx, dy, dz).
        self._segs = [
            (float(self._starts[i]), 1.0 / float(dur[i]), *map(float, wp[i]), *map(float, wp[i + 1] - wp[i]))
            for i in range(len(dur))
        ]
        self._end = tuple(float(v) for v in wp[-1])

    # -- construction helpers
    @classmethod
    def hold(cls, point_m: ArrayLike, duration_s: float) -> MinimumJerkPath:
        """Stay at ``point_m`` for ``duration_s`` (and forever after)."""
        p = as_vec3(point_m, "point_m").reshape(3)
        return cls(np.stack([p, p]), [_check_duration(duration_s, "duration_s")])

    @classmethod
    def from_reaches(
        cls,
        start_m: ArrayLike,
        targets_m: ArrayLike,
        reach_times_s: ArrayLike,
        pauses_s: ArrayLike | None = None,
    ) -> MinimumJerkPath:
        """Reach from ``start_m`` to each of ``targets_m`` (K, 3) in turn, in ``reach_times_s`` (K,), each
        reach followed by a pause of ``pauses_s[k]`` (K,) (none if None or 0)."""
        start = as_vec3(start_m, "start_m").reshape(3)
        targets = as_vec3(targets_m, "targets_m").reshape(-1, 3)
        reach = np.broadcast_to(np.asarray(reach_times_s, dtype=float), (len(targets),))
        pauses = (
            np.zeros(len(targets))
            if pauses_s is None
            else np.broadcast_to(np.asarray(pauses_s, float), (len(targets),))
        )
        if not (np.isfinite(pauses).all() and (pauses >= 0).all()):
            raise DeltaInputError("pauses_s must be non-negative and finite")
        wps, durs = [start], []
        for tgt, t_reach, t_pause in zip(targets, reach, pauses, strict=True):
            wps.append(tgt)
            durs.append(t_reach)
            if t_pause > 0:
                wps.append(tgt)
                durs.append(t_pause)
        return cls(np.stack(wps), durs)

    # -- properties
    @property
    def waypoints_m(self) -> np.ndarray:
        """Segment end points (N+1, 3), read-only."""
        return self._waypoints

    @property
    def durations_s(self) -> np.ndarray:
        """Segment durations (N,), read-only."""
        return self._durations

    @property
    def start_times_s(self) -> np.ndarray:
        """Start time of each segment and the end time, (N+1,), read-only."""
        return self._starts

    @property
    def duration_s(self) -> float:
        """Total duration (s); the path holds its last point afterwards."""
        return self._duration

    @property
    def start_m(self) -> np.ndarray:
        return self._waypoints[0].copy()

    @property
    def end_m(self) -> np.ndarray:
        return self._waypoints[-1].copy()

    @property
    def reach_mask(self) -> np.ndarray:
        """True for segments that move (reaches), False for pauses, (N,)."""
        return np.linalg.norm(np.diff(self._waypoints, axis=0), axis=-1) > 0

    @property
    def amplitudes_m(self) -> np.ndarray:
        """Length of each segment (m), (N,); 0 for pauses."""
        return np.linalg.norm(np.diff(self._waypoints, axis=0), axis=-1)

    @property
    def peak_speeds_mps(self) -> np.ndarray:
        """Peak speed of each segment, 1.875 D / T (m/s), (N,)."""
        return MIN_JERK_PEAK_SPEED_FACTOR * self.amplitudes_m / self._durations

    def __repr__(self) -> str:
        n = len(self._durations)
        return f"MinimumJerkPath({n} segments, {int(self.reach_mask.sum())} reaches, {self._duration:.3f} s)"

    # -- sampling
    def sample_floats(self, t_s: float, hint: int = 0) -> tuple[tuple[float, ...], int]:
        """Fast scalar sampling for inner loops: ((x, y, z, vx, vy, vz, ax, ay, az), segment index).

        ``hint`` is the segment index of a previous call; when time only moves forwards it makes the
        segment lookup O(1).
        """
        segs = self._segs
        n = len(segs)
        if t_s >= self._duration or n == 0:
            x, y, z = self._end
            return (x, y, z, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), n
        if t_s <= 0.0:
            _, _, x, y, z, *_ = segs[0]
            return (x, y, z, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0
        i = hint if 0 <= hint < n else 0
        if not (segs[i][0] <= t_s and (i + 1 == n or t_s < segs[i + 1][0])):
            i = bisect.bisect_right(self._starts_list, t_s) - 1
        t0, inv_t, x0, y0, z0, dx, dy, dz = segs[i]
        s = (t_s - t0) * inv_t
        s2 = s * s
        p = s2 * s * (10.0 + s * (-15.0 + 6.0 * s))
        pd = 30.0 * s2 * (1.0 + s * (-2.0 + s)) * inv_t
        pdd = 60.0 * s * (1.0 + s * (-3.0 + 2.0 * s)) * inv_t * inv_t
        return (x0 + dx * p, y0 + dy * p, z0 + dz * p, dx * pd, dy * pd, dz * pd, dx * pdd, dy * pdd, dz * pdd), i

    def sample(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Intended (position m, velocity m/s, acceleration m/s^2) at time ``t_s``, each (3,).

        Derivatives are analytic. For an array of times use ``sample_many``.
        """
        v, _ = self.sample_floats(float(t_s))
        return np.array(v[0:3]), np.array(v[3:6]), np.array(v[6:9])

    def sample_many(self, t_s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised ``sample``: times of shape (...) give three arrays of shape (..., 3)."""
        t = np.asarray(t_s, dtype=float)
        if not np.isfinite(t).all():
            raise DeltaInputError("t_s must be finite")
        n = len(self._durations)
        idx = np.clip(np.searchsorted(self._starts, t, side="right") - 1, 0, n - 1)
        s = np.clip((t - self._starts[idx]) / self._durations[idx], 0.0, 1.0)
        inv_t = 1.0 / self._durations[idx]
        p = s**3 * (10.0 - 15.0 * s + 6.0 * s**2)
        pd = 30.0 * s**2 * (1.0 - s) ** 2 * inv_t
        pdd = 60.0 * s * (1.0 - 3.0 * s + 2.0 * s**2) * inv_t**2
        # Outside [0, duration] the path holds a point: no velocity, no acceleration.
        outside = (t <= 0.0) | (t >= self._duration)
        pd = np.where(outside, 0.0, pd)
        pdd = np.where(outside, 0.0, pdd)
        x0 = self._waypoints[idx]
        d = self._waypoints[idx + 1] - x0
        return x0 + d * p[..., None], d * pd[..., None], d * pdd[..., None]


# ----------------------------------------------------------------------------------------------
# Motion generators


def _check_range(rng_range: tuple[float, float], name: str, allow_zero: bool = False) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in rng_range)
    except (TypeError, ValueError) as exc:
        raise DeltaInputError(f"{name} must be a (low, high) pair, got {rng_range!r}") from exc
    lo_ok = lo >= 0 if allow_zero else lo > 0
    if not (math.isfinite(lo) and math.isfinite(hi) and lo_ok and hi >= lo):
        raise DeltaInputError(
            f"{name} must satisfy {'0 <=' if allow_zero else '0 <'} low <= high, finite; got {rng_range!r}"
        )
    return lo, hi


def _draw_reach(
    rng: np.random.Generator,
    current: np.ndarray,
    params: DeltaParams,
    amplitude_m: tuple[float, float],
    reach_time_s: tuple[float, float],
    speed: SpeedClass,
    split_mps: float,
    margin_rad: float,
    batch: int,
    max_batches: int,
) -> tuple[np.ndarray, float]:
    """Rejection sampling of one usable reach from ``current``: (target, reach time)."""
    a_lo, a_hi = amplitude_m
    t_lo, t_hi = reach_time_s
    for _ in range(max_batches):
        direction = rng.standard_normal((batch, 3))
        direction /= np.linalg.norm(direction, axis=-1, keepdims=True)
        amp = rng.uniform(a_lo, a_hi, batch)
        dur = rng.uniform(t_lo, t_hi, batch)
        peak = MIN_JERK_PEAK_SPEED_FACTOR * amp / dur
        ok = np.ones(batch, dtype=bool)
        if speed == "slow":
            ok &= peak < split_mps
        elif speed == "fast":
            ok &= peak >= split_mps
        if not ok.any():
            continue
        targets = current + amp[:, None] * direction
        # Check only the speed-admissible candidates, in order.
        cand = np.flatnonzero(ok)
        good = safe_segments(current, targets[cand], params, margin_rad)
        if good.any():
            k = cand[np.argmax(good)]
            return targets[k], float(dur[k])
    raise MotionGenerationError(
        f"no usable {speed} reach from {np.round(current, 4).tolist()} m after {batch * max_batches} candidates "
        f"(amplitude {amplitude_m} m, reach time {reach_time_s} s): the point is at the workspace edge or the "
        "ranges cannot be met"
    )


def _check_start(start_m: ArrayLike, params: DeltaParams, margin_rad: float) -> np.ndarray:
    start = as_vec3(start_m, "start_m").reshape(-1)
    if start.shape != (3,):
        raise DeltaInputError(f"start_m must have shape (3,), got {np.shape(start_m)}")
    if not safe_positions(start, params, margin_rad):
        raise MotionGenerationError(f"start_m = {start.tolist()} m is outside the usable workspace")
    return start


def _check_speed(speed: str, split_mps: float, amplitude_m, reach_time_s) -> None:
    if speed not in ("any", "slow", "fast"):
        raise DeltaInputError(f"speed must be 'any', 'slow' or 'fast', got {speed!r}")
    if not (math.isfinite(split_mps) and split_mps > 0):
        raise DeltaInputError(f"speed_split_mps must be positive and finite, got {split_mps}")
    lo = MIN_JERK_PEAK_SPEED_FACTOR * amplitude_m[0] / reach_time_s[1]
    hi = MIN_JERK_PEAK_SPEED_FACTOR * amplitude_m[1] / reach_time_s[0]
    if (speed == "slow" and lo >= split_mps) or (speed == "fast" and hi < split_mps):
        raise DeltaInputError(
            f"no {speed} reach exists: peak speeds span [{lo:.3f}, {hi:.3f}] m/s, split at {split_mps} m/s"
        )


def reaching_motion(
    rng: np.random.Generator,
    start_m: ArrayLike,
    duration_s: float,
    params: DeltaParams = DEFAULT_PARAMS,
    amplitude_m: tuple[float, float] = (0.02, 0.10),
    reach_time_s: tuple[float, float] = (0.3, 1.5),
    pause_s: tuple[float, float] = (0.1, 0.6),
    speed: SpeedClass = "any",
    speed_split_mps: float = SLOW_FAST_SPLIT_MPS,
    margin_rad: float = DEFAULT_MARGIN_RAD,
    batch: int = 64,
    max_batches: int = 50,
) -> MinimumJerkPath:
    """Random point-to-point reaching from ``start_m`` lasting at least ``duration_s``.

    Each reach goes to a target at a distance drawn uniformly from ``amplitude_m`` in a uniformly
    random direction, lasts a time drawn uniformly from ``reach_time_s`` and is followed by a pause
    drawn from ``pause_s``. Targets and the straight segment to them are ``safe_segments``.
    ``speed`` restricts the reaches by peak speed 1.875 D / T: "slow" below ``speed_split_mps``,
    "fast" at or above it (drawn by rejection, so D and T are uniform conditioned on the class).
    All randomness comes from ``rng`` (the caller's seeded generator): same seed, same motion.
    Raises MotionGenerationError if no usable reach is found in ``batch * max_batches`` candidates.
    """
    duration_s = _check_duration(duration_s, "duration_s")
    amplitude_m = _check_range(amplitude_m, "amplitude_m")
    reach_time_s = _check_range(reach_time_s, "reach_time_s")
    pause_s = _check_range(pause_s, "pause_s", allow_zero=True)
    _check_speed(speed, speed_split_mps, amplitude_m, reach_time_s)
    start = current = _check_start(start_m, params, margin_rad)
    targets, reaches, pauses = [], [], []
    t = 0.0
    while t < duration_s:
        target, t_reach = _draw_reach(
            rng, current, params, amplitude_m, reach_time_s, speed, speed_split_mps, margin_rad, batch, max_batches
        )
        t_pause = float(rng.uniform(*pause_s))
        targets.append(target)
        reaches.append(t_reach)
        pauses.append(t_pause)
        t += t_reach + t_pause
        current = target
    return MinimumJerkPath.from_reaches(start, targets, reaches, pauses)


def hold_motion(
    rng: np.random.Generator,
    start_m: ArrayLike,
    duration_s: float,
    params: DeltaParams = DEFAULT_PARAMS,
    move_first: bool = False,
    amplitude_m: tuple[float, float] = (0.02, 0.10),
    reach_time_s: tuple[float, float] = (0.3, 1.5),
    margin_rad: float = DEFAULT_MARGIN_RAD,
    batch: int = 64,
    max_batches: int = 50,
) -> MinimumJerkPath:
    """Hold a point for ``duration_s`` in total: ``start_m`` itself, or (``move_first``) a random
    usable point at a distance in ``amplitude_m``, reached first by one minimum-jerk reach and then
    held for the rest of the time (at least until the reach ends). ``rng`` is used only if
    ``move_first``."""
    duration_s = _check_duration(duration_s, "duration_s")
    start = _check_start(start_m, params, margin_rad)
    if not move_first:
        return MinimumJerkPath.hold(start, duration_s)
    amplitude_m = _check_range(amplitude_m, "amplitude_m")
    reach_time_s = _check_range(reach_time_s, "reach_time_s")
    target, t_reach = _draw_reach(
        rng, start, params, amplitude_m, reach_time_s, "any", SLOW_FAST_SPLIT_MPS, margin_rad, batch, max_batches
    )
    rest = duration_s - t_reach
    return MinimumJerkPath.from_reaches(start, [target], [t_reach], [rest if rest > 0 else 0.0])

"""The simulated operator: intended minimum-jerk motions and a compliant hand that holds the handle.

Pure numpy: this module knows nothing of PyBullet or Gymnasium. Base frame as everywhere in the
package (X from the device towards the operator, Z up), SI units.

The hand model is an arm impedance (mass-damper-spring about the intended motion x_d) in series
with a compliant grip between the hand and the handle:

    M xdd_h = M xdd_d + B (xd_d - xd_h) + K (x_d - x_h) - F_grip
    F_grip  = k_g (x_h - x_handle) + b_g (xd_h - xd_handle)

F_grip is the force the hand applies to the handle; the operator feels -F_grip. With no interaction
(F_grip = 0) the hand follows the intended path exactly. A handle held still while the intended
point moves a distance d away settles at the force of the two springs in series,
F = k_g K / (k_g + K) d.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, fields
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.errors import DeltaInputError, as_vec3
from delta_gym.kinematics import forward_kinematics_masked, inverse_kinematics_masked, near_singularity
from delta_gym.params import DEFAULT_PARAMS, DeltaParams

#: Peak speed of a minimum-jerk reach of length D and duration T is this times D / T.
MIN_JERK_PEAK_SPEED_FACTOR = 1.875

#: Default boundary between "slow" and "fast" reaches (peak speed, m/s). With the default amplitude
#: (0.02-0.10 m) and reach-time (0.3-1.5 s) ranges peak speeds span 0.025-0.625 m/s; 0.15 m/s
#: splits them roughly in half.
SLOW_FAST_SPLIT_MPS = 0.15

#: Default margin kept from the joint limits by usable targets (rad).
DEFAULT_MARGIN_RAD = math.radians(5.0)

SpeedClass = Literal["any", "slow", "fast"]


class MotionGenerationError(DeltaInputError):
    """No usable target was found: the start is at the workspace edge or the ranges are too tight."""


# ----------------------------------------------------------------------------------------------
# Arm parameters


@dataclass(frozen=True)
class ArmParams:
    """Impedance of the operator's arm and grip (SI units), all positive and finite.

    Arm: M = 0.554 kg, B = 6.45 N s/m, K = 135 N/m, the mass-damper-spring fit of human arms on a
    HapticMaster (Scientific Reports 5, 18004, 2015, "srep18004").

    Grip: the compliant coupling between hand and handle. Hasser and Cutkosky (grasp of a haptic
    knob) and Fu and Cavusoglu found grip impedance rising with grip force, so there is no single
    value. k_g = 400 N/m and b_g = 4 N s/m are an assumption, not a fit: a light, relaxed grip
    (hundreds of N/m), stiffer than the arm's 135 N/m so that at low frequency the arm dominates the
    series stiffness (k_g K / (k_g + K) ~ 101 N/m) while the grip shapes the high-frequency coupling
    to the handle; raise both for a firm grip. The hand's natural frequency against a fixed handle,
    sqrt((K + k_g) / M) ~ 31 rad/s (5 Hz), is far below a 1 kHz loop, so explicit stepping is safe.
    """

    mass_kg: float = 0.554
    damping_nspm: float = 6.45
    stiffness_npm: float = 135.0
    grip_stiffness_npm: float = 400.0
    grip_damping_nspm: float = 4.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            try:
                ok = math.isfinite(float(value)) and float(value) > 0
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise DeltaInputError(f"ArmParams.{f.name} must be positive and finite, got {value!r}")

    @property
    def series_stiffness_npm(self) -> float:
        """Static stiffness of arm and grip in series, k_g K / (k_g + K) (N/m): what a still handle feels."""
        k, kg = self.stiffness_npm, self.grip_stiffness_npm
        return k * kg / (k + kg)


DEFAULT_ARM = ArmParams()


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
# Usable workspace


def usable_positions(
    positions: ArrayLike, params: DeltaParams = DEFAULT_PARAMS, margin_rad: float = DEFAULT_MARGIN_RAD
) -> np.ndarray:
    """Mask (...) of handle positions (..., 3) a motion may visit: reachable by the IK, every disk
    angle inside [alpha_min + margin, alpha_max - margin], and not near a singularity
    (``kinematics.near_singularity`` with its default tolerances). Never raises on bad positions
    (only on bad shapes / NaN)."""
    pos = as_vec3(positions, "positions")
    with np.errstate(divide="ignore", invalid="ignore"):  # the IK divides by zero at x = 0 (masked out)
        alpha, ok = inverse_kinematics_masked(pos, params)
    safe = np.where(ok[..., None], alpha, 0.0)
    ok &= (safe >= params.alpha_min_rad + margin_rad).all(axis=-1) & (safe <= params.alpha_max_rad - margin_rad).all(
        axis=-1
    )
    safe = np.where(ok[..., None], safe, 0.0)
    _, fk_ok = forward_kinematics_masked(safe, params)  # guards near_singularity, which needs a valid FK
    ok &= fk_ok
    safe = np.where(ok[..., None], safe, 0.0)
    return ok & ~near_singularity(safe, params)


def usable_points_in_ball(
    rng: np.random.Generator,
    centre_m: ArrayLike,
    radius_m: float,
    n: int,
    params: DeltaParams = DEFAULT_PARAMS,
    margin_rad: float = DEFAULT_MARGIN_RAD,
    batch: int = 32,
    max_batches: int = 1000,
) -> np.ndarray:
    """``n`` points (n, 3) drawn uniformly in the ball of ``radius_m`` around ``centre_m`` and kept
    where ``usable_positions``; candidates come in batches of ``batch`` (rejection sampling)."""
    centre = as_vec3(centre_m, "centre_m").reshape(3)
    out: list[np.ndarray] = []
    for _ in range(max_batches):
        d = rng.normal(size=(batch, 3))
        d *= radius_m * rng.uniform(size=(batch, 1)) ** (1 / 3) / np.linalg.norm(d, axis=1, keepdims=True)
        pts = centre + d
        out.extend(pts[usable_positions(pts, params, margin_rad)])
        if len(out) >= n:
            return np.array(out[:n])
    raise MotionGenerationError(f"fewer than {n} usable points in {max_batches} batches around {centre}")


def usable_segments(
    start_m: ArrayLike,
    ends_m: ArrayLike,
    params: DeltaParams = DEFAULT_PARAMS,
    margin_rad: float = DEFAULT_MARGIN_RAD,
    n_checks: int = 8,
) -> np.ndarray:
    """Mask (...) of straight segments from ``start_m`` (broadcast against ``ends_m`` (..., 3)) whose
    end and ``n_checks`` evenly spaced interior points are all ``usable_positions``. A minimum-jerk
    reach stays on its straight segment, so this covers the whole reach."""
    start = as_vec3(start_m, "start_m")
    ends = as_vec3(ends_m, "ends_m")
    frac = np.linspace(0.0, 1.0, n_checks + 2)[1:]  # interior points and the end
    pts = start[..., None, :] + frac[:, None] * (ends - start)[..., None, :]
    return usable_positions(pts, params, margin_rad).all(axis=-1)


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
        good = usable_segments(current, targets[cand], params, margin_rad)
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
    if not usable_positions(start, params, margin_rad):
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
    drawn from ``pause_s``. Targets and the straight segment to them are ``usable_segments``.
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


# ----------------------------------------------------------------------------------------------
# The hand


@dataclass(frozen=True)
class HandState:
    """Snapshot of an OperatorHand (see ``OperatorHand.get_state``)."""

    time_s: float
    error_m: tuple[float, float, float]
    error_rate_mps: tuple[float, float, float]
    last_force_n: tuple[float, float, float]
    segment_hint: int
    motion: MinimumJerkPath | None


class OperatorHand:
    """The operator's hand: arm impedance about an intended ``MinimumJerkPath`` plus a compliant grip.

    The state is kept as the deviation e = x_h - x_d from the intended motion and its rate, so the
    equation of motion reads M e'' = -B e' - K e - F_grip. Stepping it (semi-implicit Euler) and
    adding the analytic x_d(t) keeps the hand exactly on the intended path whenever the grip force
    is zero, with no discretisation drift. Inner loop on plain floats: a step costs a few us.
    """

    def __init__(self, params: ArmParams = DEFAULT_ARM) -> None:
        if not isinstance(params, ArmParams):
            raise DeltaInputError(f"params must be an ArmParams, got {type(params).__name__}")
        self.params = params
        self._m = params.mass_kg
        self._b = params.damping_nspm
        self._k = params.stiffness_npm
        self._kg = params.grip_stiffness_npm
        self._bg = params.grip_damping_nspm
        self._motion: MinimumJerkPath | None = None
        self._t = 0.0
        self._e = [0.0, 0.0, 0.0]
        self._ed = [0.0, 0.0, 0.0]
        self._f = (0.0, 0.0, 0.0)
        self._hint = 0

    # -- setup
    def reset(
        self, motion: MinimumJerkPath, position_m: ArrayLike | None = None, velocity_mps: ArrayLike | None = None
    ) -> None:
        """Start ``motion`` at t = 0. By default the hand is on the intended motion (its state at t = 0);
        ``position_m``/``velocity_mps`` (3,) put it elsewhere (velocity 0 if only a position is given)."""
        if not isinstance(motion, MinimumJerkPath):
            raise DeltaInputError(f"motion must be a MinimumJerkPath, got {type(motion).__name__}")
        self._motion = motion
        self._t = 0.0
        self._hint = 0
        s, self._hint = motion.sample_floats(0.0)
        if position_m is None:
            self._e = [0.0, 0.0, 0.0]
        else:
            p = as_vec3(position_m, "position_m").reshape(3)
            self._e = [float(p[i]) - s[i] for i in range(3)]
        if velocity_mps is None:
            self._ed = [0.0, 0.0, 0.0] if position_m is None else [-s[3], -s[4], -s[5]]
        else:
            v = as_vec3(velocity_mps, "velocity_mps").reshape(3)
            self._ed = [float(v[i]) - s[3 + i] for i in range(3)]
        self._f = (0.0, 0.0, 0.0)

    def _require_motion(self) -> MinimumJerkPath:
        if self._motion is None:
            raise DeltaInputError("OperatorHand.reset(motion) must be called first")
        return self._motion

    def _hand_floats(self) -> tuple[float, ...]:
        """(x, y, z, vx, vy, vz) of the hand now."""
        s, self._hint = self._require_motion().sample_floats(self._t, self._hint)
        e, ed = self._e, self._ed
        return (s[0] + e[0], s[1] + e[1], s[2] + e[2], s[3] + ed[0], s[4] + ed[1], s[5] + ed[2])

    # -- forces
    def force_on_handle(self, handle_pos: ArrayLike, handle_vel: ArrayLike) -> np.ndarray:
        """Grip force (N, (3,)) the hand would apply to a handle at ``handle_pos`` (m) moving at
        ``handle_vel`` (m/s), from the current hand state; changes nothing."""
        h = self._hand_floats()
        px, py, pz = as_vec3(handle_pos, "handle_pos").reshape(3).tolist()
        vx, vy, vz = as_vec3(handle_vel, "handle_vel").reshape(3).tolist()
        kg, bg = self._kg, self._bg
        return np.array(
            [
                kg * (h[0] - px) + bg * (h[3] - vx),
                kg * (h[1] - py) + bg * (h[4] - vy),
                kg * (h[2] - pz) + bg * (h[5] - vz),
            ]
        )

    def step(self, dt_s: float, handle_pos: ArrayLike, handle_vel: ArrayLike) -> np.ndarray:
        """Advance the hand by ``dt_s`` against a handle at ``handle_pos``/``handle_vel`` (held fixed
        over the step) and return the grip force (N, (3,)) it applied to the handle during the step
        (evaluated at the start of the step, as a zero-order hold)."""
        if not dt_s > 0.0:
            raise DeltaInputError(f"dt_s must be positive, got {dt_s}")
        motion = self._require_motion()
        s, self._hint = motion.sample_floats(self._t, self._hint)
        p = np.asarray(handle_pos, dtype=float).ravel().tolist()
        v = np.asarray(handle_vel, dtype=float).ravel().tolist()
        if len(p) != 3 or len(v) != 3:
            raise DeltaInputError("handle_pos and handle_vel must have shape (3,)")
        e, ed = self._e, self._ed
        kg, bg = self._kg, self._bg
        f = [kg * (s[i] + e[i] - p[i]) + bg * (s[3 + i] + ed[i] - v[i]) for i in range(3)]
        if not (math.isfinite(f[0]) and math.isfinite(f[1]) and math.isfinite(f[2])):
            raise DeltaInputError(f"OperatorHand.step: non-finite handle state {p}, {v}")
        k, b, inv_m = self._k, self._b, 1.0 / self._m
        for i in range(3):
            edi = ed[i] + dt_s * (-b * ed[i] - k * e[i] - f[i]) * inv_m
            ed[i] = edi
            e[i] += dt_s * edi
        self._t += dt_s
        self._f = (f[0], f[1], f[2])
        return np.array(f)

    # -- state
    @property
    def motion(self) -> MinimumJerkPath | None:
        return self._motion

    @property
    def time_s(self) -> float:
        """Time since ``reset`` (s)."""
        return self._t

    @property
    def position_m(self) -> np.ndarray:
        """Hand position (m), (3,)."""
        return np.array(self._hand_floats()[0:3])

    @property
    def velocity_mps(self) -> np.ndarray:
        """Hand velocity (m/s), (3,)."""
        return np.array(self._hand_floats()[3:6])

    @property
    def intended(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Intended (position, velocity, acceleration) now, each (3,)."""
        return self._require_motion().sample(self._t)

    @property
    def deviation_m(self) -> np.ndarray:
        """Hand position minus intended position (m), (3,)."""
        return np.array(self._e)

    @property
    def last_force_on_handle_n(self) -> np.ndarray:
        """Grip force the hand applied to the handle in the last ``step`` (N), (3,); 0 after reset."""
        return np.array(self._f)

    @property
    def felt_force_n(self) -> np.ndarray:
        """Force the handle applied to the hand in the last ``step`` (N): what the operator feels,
        -last_force_on_handle_n."""
        f = self._f
        return np.array([-f[0], -f[1], -f[2]])

    def get_state(self) -> HandState:
        """An immutable snapshot; ``set_state`` restores it exactly (motion included)."""
        return HandState(self._t, tuple(self._e), tuple(self._ed), self._f, self._hint, self._motion)

    def set_state(self, state: HandState) -> None:
        """Restore a snapshot from ``get_state``."""
        if not isinstance(state, HandState):
            raise DeltaInputError(f"state must be a HandState, got {type(state).__name__}")
        self._t = float(state.time_s)
        self._e = list(state.error_m)
        self._ed = list(state.error_rate_mps)
        self._f = tuple(state.last_force_n)
        self._hint = int(state.segment_hint)
        self._motion = state.motion

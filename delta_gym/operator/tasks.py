"""Tasks: what the operator intends and what the virtual world should feel like, per episode.

A task draws, from the env's seeded generator, a start point, the operator's intended motion for the
whole episode and the virtual environment that gives F_des. It knows nothing of PyBullet or of
Gymnasium; ``DeltaHapticEnv`` composes a task with the device and the hand (as panda-gym composes
a robot and a task).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from delta_gym.errors import DeltaInputError, MotionGenerationError, check_choice
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.trajectory import MinimumJerkPath, SpeedClass, hold_motion, reaching_motion
from delta_gym.model.workspace import safe_points_in_ball, safe_segments
from delta_gym.operator.hand import ARM_RANGES, ArmParams, draw_arm
from delta_gym.operator.world import FreeSpace, VirtualEnvironment, VirtualWall

#: Centre of the region where episodes start: on the X axis, where a ball of 8 cm radius is usable.
WORKSPACE_CENTRE_M = np.array([0.22, 0.0, 0.0])
#: Episodes start uniformly inside this ball around WORKSPACE_CENTRE_M (m).
START_RADIUS_M = 0.05
#: Margin from the joint limits that intended targets keep (rad): the hand overshoots a little.
TARGET_MARGIN_RAD = np.deg2rad(8.0)


@dataclass
class Episode:
    """What a task gives for one episode: where it starts, what the operator intends, what the world
    renders; optionally when the operator lets go of the handle (s from the start; None: never) and
    the operator's own arm and grip (None: the env's)."""

    start_m: np.ndarray
    motion: MinimumJerkPath
    world: VirtualEnvironment
    release_s: float | None = None
    arm: ArmParams | None = None
    kind: str = ""  # what a mixed task drew (MixTask.KINDS), for per-kind statistics


def random_start(
    rng: np.random.Generator, params: DeltaParams = DEFAULT_PARAMS, radius_m: float = START_RADIUS_M
) -> np.ndarray:
    """A usable point drawn uniformly in the ball of ``radius_m`` around WORKSPACE_CENTRE_M."""
    try:
        return safe_points_in_ball(rng, WORKSPACE_CENTRE_M, radius_m, 1, params, TARGET_MARGIN_RAD, 32, 100)[0]
    except MotionGenerationError as exc:
        raise MotionGenerationError("no usable start point found around the workspace centre") from exc


class Task:
    """Base class: ``sample(rng, duration_s)`` returns an Episode."""

    name = "task"

    def __init__(self, params: DeltaParams = DEFAULT_PARAMS) -> None:
        self.params = params

    def sample(self, rng: np.random.Generator, duration_s: float) -> Episode:
        raise NotImplementedError


class FreeSpaceTask(Task):
    """Free space: minimum-jerk reaches between random targets with pauses; F_des = 0."""

    name = "free"

    def __init__(
        self,
        params: DeltaParams = DEFAULT_PARAMS,
        speed: SpeedClass = "any",
        amplitude_m: tuple[float, float] = (0.02, 0.10),
        reach_time_s: tuple[float, float] = (0.3, 1.5),
        pause_s: tuple[float, float] = (0.1, 0.6),
    ) -> None:
        super().__init__(params)
        self.speed, self.amplitude_m, self.reach_time_s, self.pause_s = speed, amplitude_m, reach_time_s, pause_s

    def sample(self, rng: np.random.Generator, duration_s: float) -> Episode:
        start = random_start(rng, self.params)
        motion = reaching_motion(
            rng,
            start,
            duration_s,
            self.params,
            self.amplitude_m,
            self.reach_time_s,
            self.pause_s,
            self.speed,
            margin_rad=TARGET_MARGIN_RAD,
        )
        return Episode(start, motion, FreeSpace())


class HoldTask(Task):
    """The operator holds the handle still at a random point: gravity compensation alone."""

    name = "hold"

    def sample(self, rng: np.random.Generator, duration_s: float) -> Episode:
        start = random_start(rng, self.params)
        return Episode(start, hold_motion(rng, start, duration_s, self.params), FreeSpace())


class WallTask(Task):
    """A virtual wall a little in front of the start; the operator repeatedly reaches into it by
    5-20 mm (intending to go through, as one pushes on a table) and back out.

    By default the wall is a floor (normal +Z) 1-3 cm below the start. ``normal`` turns it (a unit
    vector pointing to the free side), ``normal=None`` draws a random orientation per episode, and
    ``stiffness_npm`` / ``damping_nspm`` given as (low, high) ranges are drawn per episode too."""

    name = "wall"

    def __init__(
        self,
        params: DeltaParams = DEFAULT_PARAMS,
        stiffness_npm: float | tuple[float, float] = 1500.0,
        damping_nspm: float | tuple[float, float] = 2.0,
        depth_m: tuple[float, float] = (0.005, 0.02),
        reach_time_s: tuple[float, float] = (0.4, 1.0),
        pause_s: tuple[float, float] = (0.2, 0.6),
        normal: tuple[float, float, float] | None = (0.0, 0.0, 1.0),
    ) -> None:
        super().__init__(params)
        self.stiffness_npm, self.damping_nspm = stiffness_npm, damping_nspm
        self.depth_m, self.reach_time_s, self.pause_s = depth_m, reach_time_s, pause_s
        self.normal = None if normal is None else tuple(float(v) for v in normal)

    def _wall_constants(self, rng: np.random.Generator) -> tuple[float, float]:
        k, b = self.stiffness_npm, self.damping_nspm
        k = float(rng.uniform(*k)) if isinstance(k, tuple) else float(k)
        b = float(rng.uniform(*b)) if isinstance(b, tuple) else float(b)
        return k, b

    def sample(self, rng: np.random.Generator, duration_s: float) -> Episode:
        if self.normal == (0.0, 0.0, 1.0):
            return self._sample_floor(rng, duration_s)
        return self._sample_oriented(rng, duration_s)

    def _taps(
        self, rng: np.random.Generator, start: np.ndarray, duration_s: float, target_of
    ) -> MinimumJerkPath | None:
        """Reaches from ``start`` alternately into the wall and back out, ``target_of(here, inward)``
        drawing each target, until ``duration_s`` is filled; None if a reach leaves the usable workspace."""
        targets, reaches, pauses = [], [], []
        t, here, inward = 0.0, start, True
        while t < duration_s:
            target = target_of(here, inward)
            if not safe_segments(here, target, self.params, TARGET_MARGIN_RAD):
                return None
            targets.append(target)
            reaches.append(rng.uniform(*self.reach_time_s))
            pauses.append(rng.uniform(*self.pause_s))
            t += reaches[-1] + pauses[-1]
            here, inward = target, not inward
        return MinimumJerkPath.from_reaches(start, targets, reaches, pauses)

    def _sample_floor(self, rng: np.random.Generator, duration_s: float) -> Episode:
        for _ in range(50):
            start = random_start(rng, self.params)
            wall_z = start[2] - rng.uniform(0.01, 0.03)

            def target_of(here: np.ndarray, down: bool, wall_z: float = wall_z) -> np.ndarray:
                xy = here[:2] + rng.uniform(-0.01, 0.01, size=2)
                z = wall_z - rng.uniform(*self.depth_m) if down else wall_z + rng.uniform(0.01, 0.02)
                return np.array([xy[0], xy[1], z])

            motion = self._taps(rng, start, duration_s, target_of)
            if motion is not None:
                k, b = self._wall_constants(rng)
                return Episode(start, motion, VirtualWall([0.0, 0.0, wall_z], [0.0, 0.0, 1.0], k, b))
        raise MotionGenerationError("no usable wall episode found")

    def _sample_oriented(self, rng: np.random.Generator, duration_s: float) -> Episode:
        for _ in range(50):
            start = random_start(rng, self.params)
            n = rng.standard_normal(3) if self.normal is None else np.array(self.normal)
            n = n / np.linalg.norm(n)
            # Two tangents of the wall, for the sideways jitter of each reach.
            t1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
            t1 /= np.linalg.norm(t1)
            t2 = np.cross(n, t1)
            point = start - rng.uniform(0.01, 0.03) * n

            def target_of(here: np.ndarray, inward: bool, point=point, n=n, t1=t1, t2=t2) -> np.ndarray:
                side = (here - point) - ((here - point) @ n) * n + rng.uniform(-0.01, 0.01, size=2) @ np.stack([t1, t2])
                depth = -rng.uniform(*self.depth_m) if inward else rng.uniform(0.01, 0.02)
                return point + side + depth * n

            motion = self._taps(rng, start, duration_s, target_of)
            if motion is not None:
                k, b = self._wall_constants(rng)
                return Episode(start, motion, VirtualWall(point, n, k, b))
        raise MotionGenerationError("no usable wall episode found")


class FixedPointTask(Task):
    """The operator holds one given point (benchmark grids): no randomness."""

    name = "fixed"

    def __init__(self, point_m, params: DeltaParams = DEFAULT_PARAMS) -> None:
        super().__init__(params)
        self.point_m = np.asarray(point_m, dtype=float)

    def sample(self, rng: np.random.Generator, duration_s: float) -> Episode:
        return Episode(self.point_m.copy(), MinimumJerkPath.hold(self.point_m, duration_s), FreeSpace())


#: The directions a ``TapTask`` taps in, and the z of its wall's normal (the floor faces up).
TAP_DIRECTIONS = {"down": 1.0, "up": -1.0}
#: The wall each direction meets.
TAP_WALLS = {"down": "floor", "up": "ceiling"}


class TapTask(Task):
    """The operator taps a horizontal virtual wall: from ``start_m`` (default the workspace centre),
    down to ``depth_m`` into a wall ``gap_m`` below, a hold, back up and a pause, again and again;
    with ``direction="up"``, up into a ceiling ``gap_m`` above (a static force error that presses
    the handle into a floor pulls it off a ceiling).
    ``depth_m`` may be a sequence: the taps then go to each depth in turn (``bench.zwidth.pooled_taps``
    taps at several, so that a Z-width does not hang on one contact equilibrium). No randomness: the
    Z-width benchmark bisects the wall's stiffness on the same taps."""

    name = "tap"

    def __init__(
        self,
        params: DeltaParams = DEFAULT_PARAMS,
        stiffness_npm: float = 1500.0,
        damping_nspm: float = 2.0,
        start_m: tuple[float, float, float] | None = None,
        gap_m: float = 0.01,
        depth_m: float | Sequence[float] = 0.01,
        press_s: float = 0.25,
        hold_s: float = 0.35,
        pause_s: float = 0.15,
        direction: str = "down",
    ) -> None:
        super().__init__(params)
        self.direction = check_choice(direction, "direction", tuple(TAP_DIRECTIONS))
        self.stiffness_npm, self.damping_nspm = stiffness_npm, damping_nspm
        self.start_m = np.array(WORKSPACE_CENTRE_M if start_m is None else start_m, dtype=float)
        self.gap_m = float(gap_m)
        depths = np.atleast_1d(np.asarray(depth_m, dtype=float))
        if depths.ndim != 1 or len(depths) == 0 or not np.all(np.isfinite(depths)) or np.any(depths <= 0.0):
            raise DeltaInputError(f"depth_m must be a positive depth or a sequence of them (m), got {depth_m!r}")
        self.depths_m = tuple(float(d) for d in depths)
        self.press_s, self.hold_s, self.pause_s = float(press_s), float(hold_s), float(pause_s)

    @property
    def cycle_s(self) -> float:
        """One tap: the press, the hold, the lift and the pause (s)."""
        return 2 * self.press_s + self.hold_s + self.pause_s

    @property
    def wall_normal(self) -> np.ndarray:
        """The wall's unit normal, pointing to its free side (towards the start)."""
        return np.array([0.0, 0.0, TAP_DIRECTIONS[self.direction]])

    @property
    def wall_z_m(self) -> float:
        return float(self.start_m[2] - TAP_DIRECTIONS[self.direction] * self.gap_m)

    def sample(self, rng: np.random.Generator, duration_s: float) -> Episode:
        targets, reaches, pauses = [], [], []
        t, tap = 0.0, 0
        while t < duration_s:
            depth = self.depths_m[tap % len(self.depths_m)]
            targets += [self.start_m - (self.gap_m + depth) * self.wall_normal, self.start_m]
            tap += 1
            reaches += [self.press_s, self.press_s]
            pauses += [self.hold_s, self.pause_s]
            t += self.cycle_s
        motion = MinimumJerkPath.from_reaches(self.start_m, targets, reaches, pauses)
        wall = VirtualWall([0.0, 0.0, self.wall_z_m], self.wall_normal, self.stiffness_npm, self.damping_nspm)
        return Episode(self.start_m.copy(), motion, wall)


class MixTask(Task):
    """The training world of a residual that must work everywhere: each episode draws one of

    - ``free``: reaches of 2-10 cm at any speed;
    - ``flick``: short fast reaches (1-4 cm in 0.15-0.3 s);
    - ``long``: 8-12 cm reaches;
    - ``wall``: a wall of random orientation, stiffness in ``wall_stiffness_npm`` and damping in
      ``wall_damping_nspm``;
    - ``hold``: a still hand;

    with probabilities ``weights``, an operator drawn from ``arm_ranges`` (``operator.hand.draw_arm``;
    None keeps the env's) and, with probability ``let_go_probability``, a release of the handle at a
    time uniform in ``let_go_s``. All of these are public: build any one case by passing one kind a
    weight of 1."""

    name = "mix"
    KINDS = ("free", "flick", "long", "wall", "hold")

    def __init__(
        self,
        params: DeltaParams = DEFAULT_PARAMS,
        weights: dict[str, float] | None = None,
        wall_stiffness_npm: tuple[float, float] = (1000.0, 4000.0),
        wall_damping_nspm: tuple[float, float] = (0.0, 5.0),
        let_go_probability: float = 0.25,
        let_go_s: tuple[float, float] = (0.5, 3.0),
        arm_ranges: dict[str, tuple[float, float]] | None = ARM_RANGES,
    ) -> None:
        super().__init__(params)
        weights = dict(weights or {"free": 0.3, "flick": 0.1, "long": 0.1, "wall": 0.35, "hold": 0.15})
        unknown = set(weights) - set(self.KINDS)
        total = sum(weights.values())
        if unknown or not total > 0 or any(w < 0 for w in weights.values()):
            raise MotionGenerationError(f"weights must be non-negative over {self.KINDS}, got {weights}")
        if not 0.0 <= let_go_probability <= 1.0:
            raise MotionGenerationError(f"let_go_probability must be in [0, 1], got {let_go_probability}")
        self.weights = {k: weights.get(k, 0.0) / total for k in self.KINDS}
        self.let_go_probability, self.let_go_s = float(let_go_probability), let_go_s
        self.arm_ranges = arm_ranges
        self.tasks: dict[str, Task] = {
            "free": FreeSpaceTask(params),
            "flick": FreeSpaceTask(params, amplitude_m=(0.01, 0.04), reach_time_s=(0.15, 0.3), pause_s=(0.1, 0.4)),
            "long": FreeSpaceTask(params, amplitude_m=(0.08, 0.12), reach_time_s=(0.5, 1.5)),
            "wall": WallTask(params, wall_stiffness_npm, wall_damping_nspm, normal=None),
            "hold": HoldTask(params),
        }

    def sample(self, rng: np.random.Generator, duration_s: float) -> Episode:
        kind = str(rng.choice(self.KINDS, p=[self.weights[k] for k in self.KINDS]))
        episode = self.tasks[kind].sample(rng, duration_s)
        if self.arm_ranges is not None:
            episode.arm = draw_arm(rng, self.arm_ranges)
        if rng.uniform() < self.let_go_probability:
            episode.release_s = float(rng.uniform(*self.let_go_s))
        episode.kind = kind
        return episode


#: The tasks a ``DeltaHapticEnv`` accepts by name.
TASKS: dict[str, type[Task]] = {"free": FreeSpaceTask, "hold": HoldTask, "wall": WallTask, "mix": MixTask}

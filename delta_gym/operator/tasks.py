"""Tasks: what the operator intends and what the virtual world should feel like, per episode.

A task draws, from the env's seeded generator, a start point, the operator's intended motion for the
whole episode and the virtual environment that gives F_des. It knows nothing of PyBullet or of
Gymnasium; ``DeltaHapticEnv`` composes a task with the device and the hand (as panda-gym composes
a robot and a task).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from delta_gym.errors import MotionGenerationError
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.model.trajectory import MinimumJerkPath, SpeedClass, hold_motion, reaching_motion
from delta_gym.model.workspace import safe_points_in_ball, safe_segments
from delta_gym.operator.world import FreeSpace, VirtualEnvironment, VirtualWall

#: Centre of the region where episodes start: on the X axis, where a ball of 8 cm radius is usable.
WORKSPACE_CENTRE_M = np.array([0.22, 0.0, 0.0])
#: Episodes start uniformly inside this ball around WORKSPACE_CENTRE_M (m).
START_RADIUS_M = 0.05
#: Margin from the joint limits that intended targets keep (rad): the hand overshoots a little.
TARGET_MARGIN_RAD = np.deg2rad(8.0)


@dataclass
class Episode:
    """What a task gives for one episode."""

    start_m: np.ndarray
    motion: MinimumJerkPath
    world: VirtualEnvironment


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
    """A horizontal virtual wall (a floor, normal +Z) a little below the start; the operator
    repeatedly reaches down into it by 5-20 mm (intending to go through, as one pushes on a
    table) and back up above it."""

    name = "wall"

    def __init__(
        self,
        params: DeltaParams = DEFAULT_PARAMS,
        stiffness_npm: float = 1500.0,
        damping_nspm: float = 2.0,
        depth_m: tuple[float, float] = (0.005, 0.02),
        reach_time_s: tuple[float, float] = (0.4, 1.0),
        pause_s: tuple[float, float] = (0.2, 0.6),
    ) -> None:
        super().__init__(params)
        self.stiffness_npm, self.damping_nspm = stiffness_npm, damping_nspm
        self.depth_m, self.reach_time_s, self.pause_s = depth_m, reach_time_s, pause_s

    def sample(self, rng: np.random.Generator, duration_s: float) -> Episode:
        for _ in range(50):
            start = random_start(rng, self.params)
            wall_z = start[2] - rng.uniform(0.01, 0.03)
            targets, reaches, pauses = [], [], []
            t, here, down = 0.0, start, True
            ok = True
            while t < duration_s:
                xy = here[:2] + rng.uniform(-0.01, 0.01, size=2)
                z = wall_z - rng.uniform(*self.depth_m) if down else wall_z + rng.uniform(0.01, 0.02)
                target = np.array([xy[0], xy[1], z])
                if not safe_segments(here, target, self.params, TARGET_MARGIN_RAD):
                    ok = False
                    break
                targets.append(target)
                reaches.append(rng.uniform(*self.reach_time_s))
                pauses.append(rng.uniform(*self.pause_s))
                t += reaches[-1] + pauses[-1]
                here, down = target, not down
            if ok:
                motion = MinimumJerkPath.from_reaches(start, targets, reaches, pauses)
                wall = VirtualWall([0.0, 0.0, wall_z], [0.0, 0.0, 1.0], self.stiffness_npm, self.damping_nspm)
                return Episode(start, motion, wall)
        raise MotionGenerationError("no usable wall episode found")


class FixedPointTask(Task):
    """The operator holds one given point (benchmark grids): no randomness."""

    name = "fixed"

    def __init__(self, point_m, params: DeltaParams = DEFAULT_PARAMS) -> None:
        super().__init__(params)
        self.point_m = np.asarray(point_m, dtype=float)

    def sample(self, rng: np.random.Generator, duration_s: float) -> Episode:
        return Episode(self.point_m.copy(), MinimumJerkPath.hold(self.point_m, duration_s), FreeSpace())


#: The tasks a ``DeltaHapticEnv`` accepts by name.
TASKS: dict[str, type[Task]] = {"free": FreeSpaceTask, "hold": HoldTask, "wall": WallTask}


class TapTask(Task):
    """The operator taps a horizontal virtual wall: from ``start_m`` (default the workspace centre),
    down to ``depth_m`` into a wall ``gap_m`` below, a hold, back up and a pause, again and again.
    No randomness: the Z-width benchmark bisects the wall's stiffness on the same taps."""

    name = "tap"

    def __init__(
        self,
        params: DeltaParams = DEFAULT_PARAMS,
        stiffness_npm: float = 1500.0,
        damping_nspm: float = 2.0,
        start_m: tuple[float, float, float] | None = None,
        gap_m: float = 0.01,
        depth_m: float = 0.01,
        press_s: float = 0.25,
        hold_s: float = 0.35,
        pause_s: float = 0.15,
    ) -> None:
        super().__init__(params)
        self.stiffness_npm, self.damping_nspm = stiffness_npm, damping_nspm
        self.start_m = np.array(WORKSPACE_CENTRE_M if start_m is None else start_m, dtype=float)
        self.gap_m, self.depth_m = float(gap_m), float(depth_m)
        self.press_s, self.hold_s, self.pause_s = float(press_s), float(hold_s), float(pause_s)

    @property
    def wall_z_m(self) -> float:
        return float(self.start_m[2] - self.gap_m)

    def sample(self, rng: np.random.Generator, duration_s: float) -> Episode:
        bottom = self.start_m - np.array([0.0, 0.0, self.gap_m + self.depth_m])
        targets, reaches, pauses = [], [], []
        t = 0.0
        while t < duration_s:
            targets += [bottom, self.start_m]
            reaches += [self.press_s, self.press_s]
            pauses += [self.hold_s, self.pause_s]
            t += 2 * self.press_s + self.hold_s + self.pause_s
        motion = MinimumJerkPath.from_reaches(self.start_m, targets, reaches, pauses)
        wall = VirtualWall([0.0, 0.0, self.wall_z_m], [0.0, 0.0, 1.0], self.stiffness_npm, self.damping_nspm)
        return Episode(self.start_m.copy(), motion, wall)

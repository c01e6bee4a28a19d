"""Pictures of an episode through PyBullet: the device, the operator's hand and a virtual wall."""

from __future__ import annotations

import os
import sys

import numpy as np

from delta_gym.device.bullet import pb
from delta_gym.device.sim import DeltaSim
from delta_gym.errors import DeltaInputError, check_int

#: Where the hand is drawn relative to the point it holds (the end of the handle), m.
HAND_VISUAL_OFFSET_M = np.array([0.08, 0.0, 0.0])


class EpisodeRenderer:
    """Draws the hand (a sphere) and the wall (a thin plate) into the device's physics client and
    takes camera frames with the tiny renderer (no display needed)."""

    def __init__(self, sim: DeltaSim, size: tuple[int, int] = (320, 240)) -> None:
        self.sim = sim
        self.size = size
        self._visuals: dict[str, int] = {}
        self._generation = sim.generation

    def update(self, hand_position_m: np.ndarray, wall_height_m: float | None) -> None:
        """Move the visuals: the hand at ``hand_position_m``, the wall at ``wall_height_m`` (None: no wall)."""
        cid = self.sim.client_id
        if self._generation != self.sim.generation:  # the sim rebuilt its world after a blow-up
            self._visuals, self._generation = {}, self.sim.generation
        if "hand" not in self._visuals:
            shape = pb.createVisualShape(
                pb.GEOM_SPHERE, radius=0.025, rgbaColor=[0.95, 0.75, 0.6, 1.0], physicsClientId=cid
            )
            self._visuals["hand"] = pb.createMultiBody(baseMass=0, baseVisualShapeIndex=shape, physicsClientId=cid)
        if wall_height_m is not None and "wall" not in self._visuals:
            shape = pb.createVisualShape(
                pb.GEOM_BOX, halfExtents=[0.06, 0.08, 0.001], rgbaColor=[0.4, 0.6, 0.9, 0.6], physicsClientId=cid
            )
            self._visuals["wall"] = pb.createMultiBody(baseMass=0, baseVisualShapeIndex=shape, physicsClientId=cid)
        if "wall" in self._visuals:
            z = float(wall_height_m) if wall_height_m is not None else -10.0
            x, y = (float(v) for v in self.sim.handle_pos_m[:2])
            pb.resetBasePositionAndOrientation(self._visuals["wall"], [x, y, z], [0, 0, 0, 1], physicsClientId=cid)
        # The hand grasps the end of the handle, HAND_VISUAL_OFFSET_M in front of the point P it drives.
        pb.resetBasePositionAndOrientation(
            self._visuals["hand"],
            (np.asarray(hand_position_m) + HAND_VISUAL_OFFSET_M).tolist(),
            [0, 0, 0, 1],
            physicsClientId=cid,
        )

    def frame(self) -> np.ndarray:
        """An RGB frame (height, width, 3) uint8."""
        cid = self.sim.client_id
        w, h = self.size
        view = pb.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[0.12, 0, 0],
            distance=0.9,
            yaw=50,
            pitch=-25,
            roll=0,
            upAxisIndex=2,
            physicsClientId=cid,
        )
        proj = pb.computeProjectionMatrixFOV(fov=50, aspect=w / h, nearVal=0.05, farVal=3.0, physicsClientId=cid)
        img = pb.getCameraImage(w, h, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=cid)
        return np.reshape(np.asarray(img[2], dtype=np.uint8), (h, w, 4))[:, :, :3].copy()


def check_render_size(size: object) -> tuple[int, int]:
    """(width, height) in pixels, each in [1, 4096]."""
    try:
        w, h = size  # type: ignore[misc]
    except (TypeError, ValueError):
        raise DeltaInputError(f"render_size must be a pair (width, height) of pixels, got {size!r}") from None
    return check_int(w, "render_size[0]", 1, 4096), check_int(h, "render_size[1]", 1, 4096)


def display_available() -> bool:
    """False on Linux without an X display (PyBullet's GUI would exit the interpreter)."""
    return not (sys.platform.startswith("linux") and not os.environ.get("DISPLAY"))

"""What the firmware asks of a device: the small interface between the controller and the hardware.

A simulator (``delta_gym.device.sim.DeltaSim``), a driver of a real device or another simulator
serves the firmware by providing these members; the firmware imports no implementation of them.

- ``DeviceProtocol``: what the 1 kHz servo loop needs (read the encoders, command the motor torques,
  advance one tick), with the device's geometry and servo period;
- ``BenchDevice``: what calibration and identification need besides (place the device at a pose,
  read the joint state the holding controller feeds back on);
- ``DriveDatasheet``: the drive's figures that identification compares its result with.

A force sensor on the handle, where there is one, is read by whoever runs the loop and handed to it
(``ServoLoop.set_hand_force_reading``): the loop itself never waits on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from delta_gym.model.params import DeltaParams


@runtime_checkable
class DeviceProtocol(Protocol):
    """A device as the servo loop sees it (SI units, disk angles in rad, disk torques in N m)."""

    @property
    def params(self) -> DeltaParams:
        """The device's geometry and masses (its datasheet), for the kinematics of the encoders."""
        ...

    @property
    def dt_s(self) -> float:
        """One tick: the servo period (s)."""
        ...

    @property
    def time_s(self) -> float:
        """The device's clock (s), advanced by ``dt_s`` each tick."""
        ...

    @property
    def torque_limit_nm(self) -> float:
        """The largest torque the drive delivers at a disk (N m): commands beyond it are clipped."""
        ...

    def read_encoders(self) -> tuple[float, float, float]:
        """The disk angles as the encoders count them now (rad, quantised)."""
        ...

    def command_torques(self, torque_nm: Sequence[float]) -> None:
        """Set the disk torques (N m, three values) the drive applies from the next tick on."""
        ...

    def advance(self) -> None:
        """Run one tick (``dt_s``) with the commanded torques."""
        ...


@runtime_checkable
class BenchDevice(DeviceProtocol, Protocol):
    """A device on the calibration bench: one that can be placed at a pose and whose joint state the
    holding controller can read (a simulator's exact state; a driver's best estimate)."""

    def reset(self, alpha: ArrayLike) -> object:
        """Place the device at rest at disk angles ``alpha`` (rad), its clock at zero."""
        ...

    @property
    def alpha_rad(self) -> np.ndarray:
        """The disk angles (rad), (3,)."""
        ...

    @property
    def alpha_dot_radps(self) -> np.ndarray:
        """The disk speeds (rad/s), (3,)."""
        ...


class DriveDatasheet(Protocol):
    """The drive's datasheet figures at the disk (a ``device.drive.DriveParams`` has them)."""

    @property
    def reflected_inertia_kgm2(self) -> float:
        """The motor's inertia reflected to a disk (kg m^2)."""
        ...

    @property
    def joint_coulomb_nm(self) -> float:
        """Coulomb friction at a disk (N m)."""
        ...

    @property
    def joint_viscous_nms(self) -> float:
        """Viscous friction at a disk (N m s/rad)."""
        ...

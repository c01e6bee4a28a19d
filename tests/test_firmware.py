"""The firmware runs on any device that serves its protocol, not only on the PyBullet simulation."""

import math

import numpy as np
import pytest

from delta_gym.device.sim import DeltaSim
from delta_gym.errors import DeltaInputError
from delta_gym.firmware.calibration import hold_pose
from delta_gym.firmware.protocol import BenchDevice, DeviceProtocol
from delta_gym.firmware.servo import ServoLoop
from delta_gym.model.params import DEFAULT_PARAMS
from delta_gym.model.statics import make_compensator


class JointSpaceDevice:
    """A device without PyBullet: three independent disks of inertia ``inertia_kgm2`` that integrate
    the commanded torque (semi-implicit Euler), read through 0.26 mrad encoders."""

    params = DEFAULT_PARAMS
    dt_s = 1e-3
    torque_limit_nm = 2.0
    inertia_kgm2 = 0.01
    resolution_rad = 2.6e-4

    def __init__(self) -> None:
        self.reset(np.zeros(3))

    def reset(self, alpha) -> None:
        self.alpha = np.array(alpha, dtype=float)
        self.speed = np.zeros(3)
        self.command = np.zeros(3)
        self.time_s = 0.0

    @property
    def alpha_rad(self) -> np.ndarray:
        return self.alpha.copy()

    @property
    def alpha_dot_radps(self) -> np.ndarray:
        return self.speed.copy()

    def read_encoders(self) -> tuple[float, float, float]:
        res = self.resolution_rad
        return tuple(math.floor(a / res) * res for a in self.alpha)

    def command_torques(self, torque_nm) -> None:
        self.command = np.clip(np.asarray(torque_nm, dtype=float), -self.torque_limit_nm, self.torque_limit_nm)

    def advance(self) -> None:
        self.speed += self.command / self.inertia_kgm2 * self.dt_s
        self.alpha += self.speed * self.dt_s
        self.time_s += self.dt_s


def test_the_simulated_device_serves_the_protocol():
    sim = DeltaSim()
    try:
        assert isinstance(sim, DeviceProtocol) and isinstance(sim, BenchDevice)
        sim.reset(np.array([0.2, -0.1, 0.3]))
        tau = (0.01, -0.02, 0.03)
        sim.command_torques(tau)
        sim.advance()
        assert sim.read_encoders() == sim.encoder_floats()
        assert sim.time_s == pytest.approx(sim.dt_s)
        assert sim.state.joint_torque_nm.tolist() == list(tau)
    finally:
        sim.close()


def test_the_servo_loop_runs_on_another_device():
    device = JointSpaceDevice()
    assert isinstance(device, BenchDevice)
    servo = ServoLoop(device, make_compensator("analytic"))
    state = servo.reset()
    servo.set_residual((0.1, 0.0, 0.0))
    for _ in range(10):
        servo.tick()
    assert device.time_s == pytest.approx(10 * device.dt_s)
    assert state.time_s == device.time_s
    assert np.array_equal(state.command_torque_nm, state.compensator_torque_nm + [0.1, 0.0, 0.0])
    assert state.alpha_rad.tolist() == list(device.read_encoders())


def test_the_holding_procedure_runs_on_another_device():
    """Without gravity, the holding PID brings the disks to the pose and holds them with no torque."""
    target = np.array([0.1, -0.05, 0.2])
    held = hold_pose(JointSpaceDevice(), target, np.zeros(3), settle_s=3.0, average_s=0.2)
    assert np.abs(held).max() < 1e-3


def test_the_servo_loop_refuses_what_is_not_a_device():
    with pytest.raises(DeltaInputError, match="DeviceProtocol"):
        ServoLoop(object(), make_compensator("analytic"))

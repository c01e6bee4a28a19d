"""The 1 kHz servo loop: its reading, its command, the held residual and the residual law."""

import numpy as np
import pytest

from delta_gym.device.sim import DeltaSim
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.envs.observation import ObservationLayout
from delta_gym.firmware.servo import ServoLoop, ServoState, encoder_fk
from delta_gym.model.kinematics import forward_kinematics
from delta_gym.model.statics import make_compensator

POSE = np.array([0.2, -0.1, 0.3])


class ConstantLaw:
    """A 1 kHz law that returns a fixed torque and counts its calls."""

    def __init__(self, torque_nm):
        self.torque_nm = np.asarray(torque_nm, dtype=float)
        self.calls = 0
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1
        self.calls = 0

    def torque(self, state: ServoState) -> np.ndarray:
        assert isinstance(state, ServoState)
        self.calls += 1
        return self.torque_nm


@pytest.fixture
def sim():
    s = DeltaSim()
    yield s
    s.close()


def test_reading_and_command_follow_the_model(sim):
    sim.reset(POSE)
    comp = make_compensator("analytic")
    servo = ServoLoop(sim, comp)
    state = servo.reset()
    assert np.array_equal(state.alpha_rad, sim.encoder_alpha_rad())
    assert np.abs(state.handle_pos_m - forward_kinematics(POSE)).max() < 1e-3  # encoder quantisation only
    assert np.array_equal(state.handle_pos_m, encoder_fk(state.alpha_rad, sim.params))
    assert np.array_equal(state.compensator_torque_nm, comp.torque(state.alpha_rad, np.zeros(3)))
    assert np.array_equal(state.command_torque_nm, state.compensator_torque_nm)
    servo.set_residual(np.array([0.1, 0.0, -0.1]))
    assert np.array_equal(state.command_torque_nm, state.compensator_torque_nm + [0.1, 0.0, -0.1])
    t0 = sim.time_s
    servo.tick()
    assert sim.time_s == pytest.approx(t0 + sim.dt_s)
    assert state.time_s == sim.time_s


def test_a_constant_law_equals_the_same_held_residual(sim):
    """A law that returns a constant torque drives the device exactly as the same residual action."""
    torque = np.array([0.05, -0.02, 0.03])
    runs = []
    for law, residual in ((ConstantLaw(torque), np.zeros(3)), (None, torque)):
        sim.reset(POSE)
        servo = ServoLoop(sim, make_compensator("analytic"), residual_law=law)
        servo.reset()
        servo.set_residual(residual)
        for _ in range(200):
            servo.tick()
        runs.append(sim.alpha_rad.copy())
        if law is not None:
            assert law.resets == 1 and law.calls == 201  # once per reading: the reset's and every tick's
    assert np.array_equal(runs[0], runs[1])
    assert np.abs(runs[0] - POSE).max() > 1e-3  # the torque did move the device


def test_env_runs_a_residual_law_every_servo_tick():
    law = ConstantLaw(np.zeros(3))
    env = DeltaHapticEnv(episode_s=0.2, residual_law=law)
    try:
        env.reset(seed=0)
        for _ in range(5):
            env.step(np.zeros(3, dtype=np.float32))
        assert law.calls == 1 + 5 * env.n_substeps
    finally:
        env.close()


def test_observation_layout_names_every_slice():
    for sensor in (False, True):
        layout = ObservationLayout(1.8, force_sensor=sensor)
        assert layout.size == (27 if sensor else 24) == len(layout.bound)
        covered = sorted(i for s in layout.slices.values() for i in range(s.start, s.stop))
        assert covered == list(range(layout.size))
    layout = ObservationLayout(1.8)
    obs = layout.zeros()
    obs[layout.slices["alpha_ddot_radps2"]] = [0.5, 0.0, -0.5]
    assert np.allclose(layout.decode(obs)["alpha_ddot_radps2"], [50.0, 0.0, -50.0])
    assert layout.decode(np.stack([obs, obs]))["alpha_rad"].shape == (2, 3)

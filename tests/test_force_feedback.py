"""Force feedback at 1 kHz: the law is J^T (gain F_s) on the force sensor's reading, quiet on a released
handle, refused without a sensor, lighter to move than the compensator alone, and it exports."""

import numpy as np
import pytest

from delta_gym.bench import sections as S
from delta_gym.bench.config import BenchConfig
from delta_gym.control import ForceFeedbackController, StaticController
from delta_gym.control.base import controller_env_kwargs
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.errors import DeltaInputError
from delta_gym.firmware.dynamics_law import make_residual_law
from delta_gym.firmware.force_feedback import FORCE_FEEDBACK_GAIN, OBSERVER_FEEDBACK_GAIN, ForceFeedbackLaw
from delta_gym.model.kinematics import jacobian
from delta_gym.model.params import DEFAULT_PARAMS


def _env(ctrl, **kwargs) -> DeltaHapticEnv:
    return DeltaHapticEnv(**{**controller_env_kwargs(ctrl), **kwargs})


def test_the_law_is_the_jacobian_transpose_of_the_amplified_reading():
    env = _env(ForceFeedbackController(), hand_gate={"release_force_n": 0.1, "hold_s": 0.02, "start_released": False})
    try:
        env.reset(seed=3)
        servo = env.servo
        servo.set_hand_force_reading((0.3, -0.2, 0.5))
        state = servo.state
        assert state.hand_gate_weight == 1.0
        np.testing.assert_array_equal(state.hand_force_reading_n, [0.3, -0.2, 0.5])
        law = ForceFeedbackLaw(2.5)
        expected = jacobian(state.alpha_rad, DEFAULT_PARAMS).T @ (2.5 * np.array([0.3, -0.2, 0.5]))
        np.testing.assert_allclose(law.torque(state), expected, rtol=1e-9, atol=1e-12)
    finally:
        env.close()


def test_a_released_handle_gets_no_push_from_the_sensor():
    ctrl = ForceFeedbackController()
    env = _env(ctrl)  # the hand gate starts released
    try:
        env.reset(seed=3)
        env.servo.set_hand_force_reading((1.0, 1.0, 1.0))
        assert env.servo.state.hand_gate_weight == 0.0
        assert ctrl.residual_law.torque(env.servo.state) == (0.0, 0.0, 0.0)
    finally:
        env.close()


def test_the_law_needs_what_it_reads():
    with pytest.raises(DeltaInputError, match="force_sensor=True"):
        DeltaHapticEnv(residual_law="force-feedback")
    with pytest.raises(DeltaInputError, match="observer=True"):
        DeltaHapticEnv(residual_law="force-feedback-observer")
    with pytest.raises(DeltaInputError):
        ForceFeedbackLaw(0.0)
    with pytest.raises(DeltaInputError, match="force source"):
        ForceFeedbackLaw(2.0, source="strain gauge")


def test_the_observer_law_feeds_back_the_virtual_force_sensor():
    env = DeltaHapticEnv(observer=True, residual_law="force-feedback-observer")
    try:
        env.reset(seed=3)
        law = env.servo.residual_law
        assert law.source == "observer" and law.gain == OBSERVER_FEEDBACK_GAIN
        for _ in range(30):  # the hand starts reaching
            env.step(np.zeros(3))
        state = env.servo.state
        assert np.abs(state.hand_force_est_n).max() > 0.0
        expected = jacobian(state.alpha_rad, DEFAULT_PARAMS).T @ (law.gain * state.hand_force_est_n)
        np.testing.assert_allclose(law.torque(state), expected, rtol=1e-9, atol=1e-12)
    finally:
        env.close()


def test_the_law_builds_from_its_name_and_its_file_form():
    assert make_residual_law("force-feedback").gain == FORCE_FEEDBACK_GAIN
    law = make_residual_law(ForceFeedbackLaw(3.0, source="observer").spec())
    assert isinstance(law, ForceFeedbackLaw) and law.gain == 3.0 and law.source == "observer"
    with pytest.raises(DeltaInputError, match="law type"):
        make_residual_law({"type": "pid"})
    with pytest.raises(DeltaInputError, match="force_feedback"):
        make_residual_law({"type": "force_feedback"})


def test_force_feedback_makes_free_space_lighter_and_keeps_a_released_handle_still():
    cfg = BenchConfig(seed_base=60_000, episodes=2, episode_s=2.0, letgo_episodes=2)
    ff, base = ForceFeedbackController(), StaticController("calibrated")
    felt = {c.name: S.free_section(c, cfg, kind="slow")["values"]["free_slow_rms_n"] for c in (ff, base)}
    assert felt[ff.name] < 0.5 * felt["calibrated"], felt
    assert S.letgo_section(ff, cfg)["values"]["letgo_drift_mmps"] < 1.0

"""A learned 1 kHz law: with ``action_mode="law-gain"`` the control-rate action schedules the gains of
observer feedback along x, y and z instead of adding a torque, in the env and in an exported
controller alike."""

import json
import math

import numpy as np
import pytest

from delta_gym.bench.compensation import default_controllers
from delta_gym.control.export import export_controller
from delta_gym.control.force_feedback import OBSERVER_FEEDBACK_ENV_KWARGS
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.errors import DeltaInputError
from delta_gym.firmware import load_controller
from delta_gym.firmware.force_feedback import (
    GAIN_SCALE_RANGE,
    OBSERVER_FEEDBACK_GAIN,
    ForceFeedbackLaw,
    law_gain_scales,
)
from delta_gym.model.kinematics import jacobian
from delta_gym.model.params import DEFAULT_PARAMS

LAW = "force-feedback-observer"


def _env(**kwargs) -> DeltaHapticEnv:
    base = {"compensator": "calibrated", "residual_law": LAW, **OBSERVER_FEEDBACK_ENV_KWARGS}
    return DeltaHapticEnv(**{**base, **kwargs})


def test_an_action_spans_no_feedback_to_the_top_of_the_range_and_zero_is_the_law_itself():
    lo, hi = GAIN_SCALE_RANGE
    assert law_gain_scales([-1.0, 0.0, 1.0]) == (lo, 1.0, hi)
    assert law_gain_scales([-5.0, 0.5, 7.0]) == (lo, 1.0 + 0.5 * (hi - 1.0), hi)  # clipped to [-1, 1]
    assert law_gain_scales([-0.5, 0.0, 0.0])[0] == pytest.approx(1.0 - 0.5 * (1.0 - lo))


def test_scheduled_gains_scale_each_axis_of_the_fed_back_force():
    env = _env(hand_gate={"release_force_n": 0.4, "hold_s": 0.086, "start_released": False})
    try:
        env.reset(seed=3)
        state = env.servo.state
        law = ForceFeedbackLaw(2.0, source="observer")
        law.schedule((0.5, 1.0, 2.0))
        assert law.gains == (1.0, 2.0, 4.0)
        f = np.asarray(state.hand_force_est_n)
        expected = jacobian(state.alpha_rad, DEFAULT_PARAMS).T @ (np.array([1.0, 2.0, 4.0]) * f)
        np.testing.assert_allclose(law.torque(state), expected, rtol=1e-9, atol=1e-12)
        law.reset()
        assert law.gains == (2.0, 2.0, 2.0)
        for bad in ((-0.1, 1.0, 1.0), (math.nan, 1.0, 1.0)):
            with pytest.raises(DeltaInputError, match="gain scales"):
                law.schedule(bad)
    finally:
        env.close()


def _felt(env: DeltaHapticEnv, action, steps: int = 60) -> np.ndarray:
    env.reset(seed=50_001)
    out = []
    for _ in range(steps):
        _, _, term, trunc, info = env.step(np.asarray(action, dtype=np.float32))
        out.append(info["felt_force_n"])
        assert np.all(info["residual_torque_nm"] == 0.0) or env.action_mode == "torque"
        if term or trunc:
            break
    return np.array(out)


def test_a_zero_gain_action_is_observer_feedback_and_minus_one_turns_it_off():
    gain = _env(action_mode="law-gain")
    torque = _env()
    bare = DeltaHapticEnv(compensator="calibrated", **OBSERVER_FEEDBACK_ENV_KWARGS)
    try:
        np.testing.assert_array_equal(_felt(gain, [0.0, 0.0, 0.0]), _felt(torque, [0.0, 0.0, 0.0]))
        assert gain.servo.residual_law.gains == (OBSERVER_FEEDBACK_GAIN,) * 3
        off = _felt(gain, [-1.0, -1.0, -1.0])
        assert gain.servo.residual_law.gains == (0.0, 0.0, 0.0)
        np.testing.assert_allclose(off, _felt(bare, [0.0, 0.0, 0.0]), atol=1e-9)
        high = _felt(gain, [1.0, 1.0, 1.0])
        assert not np.allclose(high, off)  # the law pushes, harder than at its own gain
    finally:
        for env in (gain, torque, bare):
            env.close()


def test_a_gain_action_needs_a_law_with_gains():
    for law in (None, "fitted"):
        with pytest.raises(DeltaInputError, match="law-gain"):
            DeltaHapticEnv(compensator="calibrated", residual_law=law, observer=True, action_mode="law-gain")
    with pytest.raises(DeltaInputError, match="action_mode"):
        _env(action_mode="gains")


def test_an_exported_gain_schedule_sets_its_laws_gains_and_adds_no_torque(tmp_path):
    ctrl = next(
        c
        for c in default_controllers()
        if isinstance(c.residual_law, ForceFeedbackLaw) and c.residual_law.source == "observer" and hasattr(c, "model")
    )
    export_controller(ctrl, tmp_path)
    spec = json.loads((tmp_path / "controller.json").read_text())
    spec["env_kwargs"]["action_mode"] = "law-gain"
    (tmp_path / "controller.json").write_text(json.dumps(spec))
    fw = load_controller(tmp_path)
    obs = np.zeros(fw.observation_size, dtype=np.float32)
    action = fw.action(obs)
    fw.reset()
    np.testing.assert_array_equal(fw.act(obs), np.zeros(3, dtype=np.float32))
    expected = tuple(OBSERVER_FEEDBACK_GAIN * s for s in law_gain_scales(action))
    assert fw.residual_law.gains == pytest.approx(expected, rel=1e-12)
    if (tmp_path / "network.onnx").is_file():
        pytest.importorskip("onnxruntime")
        rt = load_controller(tmp_path, backend="onnxruntime")
        np.testing.assert_array_equal(rt.act(obs), np.zeros(3, dtype=np.float32))
        assert rt.residual_law.gains == pytest.approx(expected, abs=1e-5)
    spec["law"] = None
    (tmp_path / "controller.json").write_text(json.dumps(spec))
    with pytest.raises(DeltaInputError, match="law-gain"):
        load_controller(tmp_path)


def test_a_smoothed_schedule_follows_through_its_low_pass_and_keeps_its_time_constant_in_the_file():
    from delta_gym.firmware.dynamics_law import make_residual_law

    env = _env(hand_gate={"release_force_n": 0.4, "hold_s": 0.086, "start_released": False})
    try:
        env.reset(seed=3)
        law = ForceFeedbackLaw(2.0, source="observer", schedule_tau_s=0.05)
        law.schedule((2.0, 2.0, 0.0))
        assert law.gains == (2.0, 2.0, 2.0)  # nothing has ticked yet
        servo = env.servo
        law.torque(servo.state)
        for _ in range(50):  # one time constant of 1 kHz ticks
            servo.tick()
            law.torque(servo.state)
        expected = 1.0 + (1.0 - math.exp(-1.0))  # scale 1 -> 2 over one time constant
        assert law.gains[0] == pytest.approx(2.0 * expected, rel=1e-9)
        assert law.gains[2] == pytest.approx(2.0 * math.exp(-1.0), rel=1e-9)
        again = make_residual_law(law.spec())
        assert again.schedule_tau_s == 0.05 and again.gain == 2.0 and again.source == "observer"
        assert "schedule_tau_s" not in ForceFeedbackLaw(2.0, source="observer").spec()
    finally:
        env.close()

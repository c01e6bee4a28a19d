"""Dither: a periodic torque per joint that carries the joints past static friction."""

import math

import numpy as np
import pytest

from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.errors import DeltaInputError
from delta_gym.firmware.dither import Dither, DitherSource, as_dither


def test_options_are_checked():
    assert as_dither(True) == Dither() and as_dither(False) is None and as_dither(None) is None
    assert as_dither({"frequency_hz": 25.0}).frequency_hz == 25.0
    for bad in ({"amplitude_nm": -0.01}, {"frequency_hz": 0.0}, {"frequency_hz": 600.0}, {"amplitude_nm": math.nan}):
        with pytest.raises(DeltaInputError):
            Dither(**bad)
    with pytest.raises(DeltaInputError, match="dither"):
        as_dither({"amplitude": 0.01})


def test_the_three_joints_are_a_third_of_a_period_apart():
    src = DitherSource(Dither(amplitude_nm=0.02, frequency_hz=40.0))
    t = np.arange(0.0, 0.025, 1e-3)  # one period
    d = np.array([src.torque(float(s)) for s in t])
    assert np.abs(d).max() <= 0.02 and np.abs(d.sum(axis=1)).max() < 1e-15
    assert d[:, 1] == pytest.approx(0.02 * np.sin(2 * np.pi * 40.0 * t + 2 * np.pi / 3), abs=1e-15)
    assert np.abs(d.mean(axis=0)).max() < 1e-15


def _command_less_compensator(env: DeltaHapticEnv, ticks: int) -> tuple[np.ndarray, np.ndarray]:
    """The servo loop's command less its static compensator's torque, and the time since reset."""
    servo, out, times = env.servo, [], []
    t0 = env.sim.time_s
    for _ in range(ticks):
        s = servo.state
        out.append(np.asarray(s.command_torque_nm) - np.asarray(s.compensator_torque_nm))
        times.append(env.sim.time_s - t0)
        servo.tick()
    return np.array(out), np.array(times)


def test_the_servo_loop_adds_it_and_the_hand_gate_holds_it_back():
    dither = {"amplitude_nm": 0.02, "frequency_hz": 40.0, "gated": False}
    env = DeltaHapticEnv(dither=dither, operator=False)
    try:
        env.reset(seed=1)
        d, t = _command_less_compensator(env, 60)
        src = DitherSource(Dither(**dither))
        assert d == pytest.approx(np.array([src.torque(float(s)) for s in t]), abs=1e-12)
    finally:
        env.close()
    # Gated: off on a handle nobody holds (the hand gate starts released and no hand is on it).
    gate = {"start_released": True}
    env = DeltaHapticEnv(dither={**dither, "gated": True}, observer=True, hand_gate=gate, operator=False)
    try:
        env.reset(seed=1)
        d, _ = _command_less_compensator(env, 60)
        assert np.abs(d).max() == 0.0
    finally:
        env.close()


def test_it_breaks_static_friction():
    """A joint torque under the breakaway torque leaves the handle (nearly) stuck; with dither it moves."""
    travel = {}
    for name, dither in (("still", False), ("dithered", {"amplitude_nm": 0.03, "frequency_hz": 40.0})):
        env = DeltaHapticEnv(compensator="exact", operator=False, dither=dither, residual_limit_nm=0.045)
        try:
            env.reset(seed=2)
            start = env.sim.handle_pos_m.copy()
            for _ in range(100):  # 1 s of 0.045 N m on joint 1, under its 0.053 N m of friction
                env.step(np.array([1.0, 0.0, 0.0]))
            travel[name] = float(np.linalg.norm(env.sim.handle_pos_m - start))
        finally:
            env.close()
    # the solver's friction constraint lets a held joint creep a little (0.05 mm in 1 s here)
    assert travel["still"] < 1e-4 and travel["dithered"] > 5 * travel["still"]

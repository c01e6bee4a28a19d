"""The oscillation gate: the held residual comes down while the hand's force rings, and only then."""

import cmath
import math

import numpy as np
import pytest

from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.errors import DeltaInputError
from delta_gym.firmware.gate import OscillationDetector, OscillationGate, as_oscillation_gate

DT_S = 1e-3


def _feed(detector: OscillationDetector, amplitude_n: float, hz: float, seconds: float, t0: float = 0.0):
    """Weights and envelopes of ``seconds`` of a sinusoid along x and y (N) at 1 kHz."""
    weights, amps = [], []
    for k in range(int(round(seconds / DT_S))):
        s = amplitude_n * math.sin(2 * math.pi * hz * (t0 + k * DT_S))
        weights.append(detector.weight((s, -s, 0.0)))
        amps.append(detector.amplitude_n)
    return np.array(weights), np.array(amps)


def test_the_operators_motion_passes_and_a_ring_takes_the_residual_down():
    gate = OscillationGate()
    det = OscillationDetector(gate, DT_S)
    w, amp = _feed(det, 5.0, 1.5, 3.0)  # a reach: 5 N at 1.5 Hz on two axes
    assert np.all(w == 1.0) and amp.max() < 0.5 * gate.threshold_n
    w, amp = _feed(det, 2.5, 13.6, 0.5, 3.0)  # the firm grip's ring
    # two first-order high-passes at 8 Hz keep |H|^2 of it, on each of two axes
    a, z = math.exp(-2 * math.pi * gate.highpass_hz * DT_S), cmath.exp(2j * math.pi * 13.6 * DT_S)
    expected = 2.5 * abs(a * (1 - 1 / z) / (1 - a / z)) ** 2 * math.sqrt(2.0)
    assert math.sqrt(np.mean(amp[-200:] ** 2)) == pytest.approx(expected, rel=0.02)
    first = int(np.argmax(w < 1.0))
    assert 0 < first < 100 and w[first : first + int(3 * gate.fall_s / DT_S)].min() == gate.min_weight
    w, _ = _feed(det, 0.0, 1.0, 1.0)  # quiet again: the weight climbs back by 1 per rise_s
    assert 0.0 < w[-1] < 1.0 / gate.rise_s
    assert np.all(np.diff(w) >= 0.0)
    det.reset()
    assert det.value == 1.0 and det.amplitude_n == 0.0


def test_the_weight_recovers_at_its_rate_and_stops_at_its_floor():
    det = OscillationDetector(OscillationGate(rise_s=0.5, min_weight=0.25), DT_S)
    w, _ = _feed(det, 5.0, 20.0, 0.3)
    assert w.min() == 0.25
    w, _ = _feed(det, 0.0, 1.0, 1.0)
    assert w[-1] == 1.0


def test_gate_options_are_checked():
    assert as_oscillation_gate(True) == OscillationGate() and as_oscillation_gate(False) is None
    assert as_oscillation_gate({"threshold_n": 1.0}).threshold_n == 1.0
    for bad in ({"threshold_n": 0.0}, {"fall_s": -1.0}, {"min_weight": 1.5}, {"highpass_hz": math.nan}):
        with pytest.raises(DeltaInputError):
            OscillationGate(**bad)
    with pytest.raises(DeltaInputError, match="oscillation_gate"):
        as_oscillation_gate({"threshold": 1.0})
    with pytest.raises(DeltaInputError, match="force_sensor=True or observer=True"):
        DeltaHapticEnv(oscillation_gate=True)


def test_the_env_takes_a_ringing_residual_down_and_leaves_the_law():
    """A residual switched at 12.5 Hz shakes the handle: its share falls, the 1 kHz law's does not."""
    env = DeltaHapticEnv(observer=True, oscillation_gate={"threshold_n": 1.0})
    try:
        env.reset(seed=3)
        weights, residual = [], []
        for k in range(100):
            env.step(np.full(3, 1.0 if (k // 4) % 2 == 0 else -1.0))
            s = env.servo.state
            weights.append(s.oscillation_gate_weight)
            residual.append(np.abs(s.command_torque_nm - s.compensator_torque_nm).max())
        w = np.array(weights)
        assert w[0] == 1.0 and w.min() < 0.5
        k = int(np.argmin(w))
        assert residual[k] == pytest.approx(w[k] * env.residual_limit_nm, rel=1e-9)
    finally:
        env.close()


def test_the_nominal_operator_never_trips_it():
    """Observer feedback alone on the nominal operator's fast reaches: the weight stays 1 throughout."""
    env = DeltaHapticEnv(
        task="free",
        task_kwargs={"speed": "fast"},
        residual_law="force-feedback-observer",
        observer=True,
        hand_gate=True,
        oscillation_gate=True,
    )
    try:
        env.reset(seed=50_000)
        amps = []
        for _ in range(int(env.episode_s * env.control_hz)):
            env.step(np.zeros(3))
            assert env.servo.state.oscillation_gate_weight == 1.0
            amps.append(env.servo._osc.amplitude_n)
        assert 0.0 < max(amps) < OscillationGate().threshold_n
    finally:
        env.close()

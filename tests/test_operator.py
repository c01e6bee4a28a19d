"""Operator model: minimum-jerk paths, motion generators, usable workspace, the compliant hand."""

import math

import numpy as np
import pytest

from delta_gym import DeltaInputError
from delta_gym.errors import MotionGenerationError
from delta_gym.model.kinematics import forward_kinematics
from delta_gym.model.trajectory import (
    MIN_JERK_PEAK_SPEED_FACTOR,
    SLOW_FAST_SPLIT_MPS,
    MinimumJerkPath,
    hold_motion,
    reaching_motion,
)
from delta_gym.model.workspace import safe_positions, safe_segments
from delta_gym.operator.hand import ArmParams, OperatorHand

HOME = forward_kinematics([0.0, 0.0, 0.0])
START = HOME + np.array([0.04, 0.0, 0.0])  # well inside the usable workspace
DT = 1e-3


def simple_path() -> MinimumJerkPath:
    return MinimumJerkPath.from_reaches(
        START, [START + [0.0, 0.05, 0.0], START + [0.03, 0.0, -0.04]], [0.8, 0.5], [0.3, 0.0]
    )


# ---------------------------------------------------------------------------------------------
# Minimum-jerk path


def test_min_jerk_endpoints_and_rest_at_segment_ends():
    path = simple_path()
    wp, starts = path.waypoints_m, path.start_times_s
    assert len(path.durations_s) == 3 and path.duration_s == pytest.approx(1.6)
    for i, t in enumerate(starts):
        pos, vel, acc = path.sample(t)
        np.testing.assert_allclose(pos, wp[i], atol=1e-15)
        np.testing.assert_allclose(vel, 0.0, atol=1e-12)
        np.testing.assert_allclose(acc, 0.0, atol=1e-9)
    # before the start and beyond the end: hold
    for t, point in ((-1.0, wp[0]), (path.duration_s + 5.0, wp[-1])):
        pos, vel, acc = path.sample(t)
        np.testing.assert_array_equal(pos, point)
        assert not vel.any() and not acc.any()


def test_min_jerk_formula_and_peak_speed():
    x0, xf, T = np.array([0.2, 0.0, 0.0]), np.array([0.2, 0.06, 0.08]), 0.7
    path = MinimumJerkPath([x0, xf], [T])
    s = 0.3
    pos, _, _ = path.sample(s * T)
    np.testing.assert_allclose(pos, x0 + (xf - x0) * (10 * s**3 - 15 * s**4 + 6 * s**5), atol=1e-15)
    _, vel, acc = path.sample(T / 2)
    dist = np.linalg.norm(xf - x0)
    assert np.linalg.norm(vel) == pytest.approx(MIN_JERK_PEAK_SPEED_FACTOR * dist / T, rel=1e-12)
    np.testing.assert_allclose(acc, 0.0, atol=1e-12)  # speed peaks at mid-reach
    t = np.linspace(0, T, 2001)
    _, v, _ = path.sample_many(t)
    assert np.linalg.norm(v, axis=-1).max() == pytest.approx(1.875 * dist / T, rel=1e-9)
    assert path.peak_speeds_mps[0] == pytest.approx(1.875 * dist / T)


def test_min_jerk_derivatives_match_finite_differences():
    path = simple_path()
    h = 1e-6
    for t in np.linspace(0.01, path.duration_s - 0.01, 37):
        p_plus, v_plus, _ = path.sample(t + h)
        p_minus, v_minus, _ = path.sample(t - h)
        _, vel, acc = path.sample(t)
        np.testing.assert_allclose((p_plus - p_minus) / (2 * h), vel, atol=1e-8)
        np.testing.assert_allclose((v_plus - v_minus) / (2 * h), acc, atol=1e-5)


def test_sample_many_matches_scalar():
    path = simple_path()
    t = np.linspace(-0.2, path.duration_s + 0.2, 333).reshape(3, 111)
    pos, vel, acc = path.sample_many(t)
    assert pos.shape == (3, 111, 3)
    for idx in np.ndindex(t.shape):
        p, v, a = path.sample(t[idx])
        np.testing.assert_allclose(pos[idx], p, atol=1e-14)
        np.testing.assert_allclose(vel[idx], v, atol=1e-12)
        np.testing.assert_allclose(acc[idx], a, atol=1e-9)


def test_path_bad_input():
    with pytest.raises(DeltaInputError):
        MinimumJerkPath([START, START], [0.0])
    with pytest.raises(DeltaInputError):
        MinimumJerkPath([START, START], [1.0, 2.0])
    with pytest.raises(DeltaInputError):
        MinimumJerkPath([[0.1, np.nan, 0.0], START], [1.0])
    with pytest.raises(DeltaInputError):
        MinimumJerkPath.hold(START, -1.0)
    with pytest.raises(DeltaInputError):
        simple_path().sample_many([0.0, np.inf])


# ---------------------------------------------------------------------------------------------
# Usable workspace and generators


def test_usable_positions_mask():
    pts = np.array([HOME + [0.04, 0, 0], [-0.1, 0.0, 0.0], [0.16, 0.5, 0.0], HOME, HOME - [0.06, 0.0, 0.0]])
    mask = safe_positions(pts)
    assert mask.shape == (5,)
    np.testing.assert_array_equal(mask, [True, False, False, True, False])  # the last one: disks past alpha_min
    assert bool(safe_positions(START)) is True
    assert safe_positions(np.tile(START, (2, 5, 1))).shape == (2, 5)


def test_usable_segments_reject_crossing_outside():
    ends = np.array([START + [0.0, 0.05, 0.0], START + [0.0, 0.0, 0.5]])
    np.testing.assert_array_equal(safe_segments(START, ends), [True, False])


def assert_path_usable(path: MinimumJerkPath) -> None:
    wp = path.waypoints_m
    assert safe_positions(wp).all()
    assert all(safe_segments(wp[i], wp[i + 1][None])[0] for i in range(len(wp) - 1))


@pytest.mark.parametrize("speed", ["any", "slow", "fast"])
def test_reaching_motion_ranges_and_speed_class(speed):
    amp, reach, pause = (0.02, 0.08), (0.3, 1.2), (0.1, 0.4)
    path = reaching_motion(
        np.random.default_rng(3), START, 12.0, amplitude_m=amp, reach_time_s=reach, pause_s=pause, speed=speed
    )
    assert path.duration_s >= 12.0
    np.testing.assert_array_equal(path.start_m, START)
    assert_path_usable(path)
    moving = path.reach_mask
    # reaches and pauses alternate, starting with a reach
    np.testing.assert_array_equal(moving, np.arange(len(moving)) % 2 == 0)
    a, d, v = path.amplitudes_m[moving], path.durations_s[moving], path.peak_speeds_mps[moving]
    assert ((a >= amp[0] - 1e-12) & (a <= amp[1] + 1e-12)).all()
    assert ((d >= reach[0]) & (d <= reach[1])).all()
    dp = path.durations_s[~moving]
    assert ((dp >= pause[0]) & (dp <= pause[1])).all()
    if speed == "slow":
        assert (v < SLOW_FAST_SPLIT_MPS).all()
    elif speed == "fast":
        assert (v >= SLOW_FAST_SPLIT_MPS).all()
    # the path itself stays usable at every sampled time
    pos, _, _ = path.sample_many(np.linspace(0, path.duration_s, 400))
    assert safe_positions(pos).all()


def test_reaching_motion_is_reproducible():
    a = reaching_motion(np.random.default_rng(42), START, 5.0)
    b = reaching_motion(np.random.default_rng(42), START, 5.0)
    c = reaching_motion(np.random.default_rng(43), START, 5.0)
    np.testing.assert_array_equal(a.waypoints_m, b.waypoints_m)
    np.testing.assert_array_equal(a.durations_s, b.durations_s)
    assert not np.array_equal(a.waypoints_m, c.waypoints_m)


def test_hold_motion():
    path = hold_motion(np.random.default_rng(0), START, 2.0)
    assert path.duration_s == pytest.approx(2.0)
    assert not path.reach_mask.any()
    np.testing.assert_array_equal(path.sample(1.3)[0], START)
    moved = hold_motion(np.random.default_rng(0), START, 3.0, move_first=True)
    assert moved.duration_s >= 3.0 - 1e-12
    assert moved.reach_mask[0] and not moved.reach_mask[1:].any()
    assert 0.02 <= moved.amplitudes_m[0] <= 0.10
    assert_path_usable(moved)
    np.testing.assert_array_equal(moved.sample(100.0)[0], moved.waypoints_m[1])


def test_generator_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(MotionGenerationError):
        reaching_motion(rng, [0.0, 0.0, 0.5], 1.0)  # start outside the workspace
    with pytest.raises(MotionGenerationError):
        reaching_motion(rng, START, 1.0, amplitude_m=(0.5, 0.6), max_batches=3)  # no target that far
    with pytest.raises(DeltaInputError):
        reaching_motion(rng, START, 1.0, amplitude_m=(0.05, 0.02))
    with pytest.raises(DeltaInputError):
        reaching_motion(rng, START, 1.0, speed="medium")
    with pytest.raises(DeltaInputError):  # every reach here is slower than the split
        reaching_motion(rng, START, 1.0, amplitude_m=(0.02, 0.03), reach_time_s=(1.0, 1.5), speed="fast")
    with pytest.raises(DeltaInputError):
        reaching_motion(rng, START, 0.0)
    assert issubclass(MotionGenerationError, DeltaInputError)


# ---------------------------------------------------------------------------------------------
# Arm parameters and hand


def test_arm_params_defaults_and_validation():
    p = ArmParams()
    assert (p.mass_kg, p.damping_nspm, p.stiffness_npm) == (0.554, 6.45, 135.0)
    assert p.series_stiffness_npm == pytest.approx(400 * 135 / 535)
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(DeltaInputError):
            ArmParams(grip_stiffness_npm=bad)
    with pytest.raises(DeltaInputError):
        ArmParams(mass_kg="heavy")


def test_hand_follows_path_exactly_with_zero_grip_force():
    path = reaching_motion(np.random.default_rng(1), START, 3.0, speed="fast")
    hand = OperatorHand()
    hand.reset(path)
    np.testing.assert_array_equal(hand.position_m, START)
    for _ in range(int(path.duration_s / DT) + 10):
        pos, vel, _ = hand.intended
        f = hand.step(DT, pos, vel)  # the handle moves along with the intended motion
        assert not f.any()
        np.testing.assert_allclose(hand.position_m, hand.intended[0], atol=1e-15)
        np.testing.assert_allclose(hand.velocity_mps, hand.intended[1], atol=1e-15)
    assert hand.time_s == pytest.approx((int(path.duration_s / DT) + 10) * DT)
    np.testing.assert_allclose(hand.position_m, path.end_m, atol=1e-15)


def test_static_handle_feels_series_springs():
    """Handle held at x_c, intended point moves to x_d and stays. At rest the arm spring and the grip
    carry the same force: K (x_d - x_h) = k_g (x_h - x_c), so x_h = (K x_d + k_g x_c)/(K + k_g) and
    the grip force is F = k_g K / (k_g + K) (x_d - x_c)."""
    arm = ArmParams()
    disp = np.array([0.0, 0.03, -0.02])
    path = MinimumJerkPath.from_reaches(START, [START + disp], [0.5], [3.0])
    hand = OperatorHand(arm)
    hand.reset(path)
    handle, still = START.copy(), np.zeros(3)
    for _ in range(int(3.5 / DT)):
        f = hand.step(DT, handle, still)
    k, kg = arm.stiffness_npm, arm.grip_stiffness_npm
    expected = kg * k / (kg + k) * disp
    np.testing.assert_allclose(f, expected, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(hand.force_on_handle(handle, still), expected, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(hand.felt_force_n, -f)
    np.testing.assert_allclose(hand.position_m, (k * (START + disp) + kg * START) / (k + kg), atol=1e-7)
    np.testing.assert_allclose(hand.velocity_mps, 0.0, atol=1e-6)


def test_force_on_handle_is_pure_and_matches_step():
    path = simple_path()
    hand = OperatorHand()
    hand.reset(path)
    for _ in range(200):
        hand.step(DT, START, np.zeros(3))
    handle_p, handle_v = START + [0.001, -0.002, 0.0], np.array([0.01, 0.0, -0.02])
    before = hand.get_state()
    f_query = hand.force_on_handle(handle_p, handle_v)
    assert hand.get_state() == before
    kg, bg = hand.params.grip_stiffness_npm, hand.params.grip_damping_nspm
    np.testing.assert_allclose(f_query, kg * (hand.position_m - handle_p) + bg * (hand.velocity_mps - handle_v))
    np.testing.assert_array_equal(hand.step(DT, handle_p, handle_v), f_query)


def test_state_snapshot_round_trip():
    path = simple_path()
    hand = OperatorHand()
    hand.reset(path)
    for i in range(300):
        hand.step(DT, START + [0.0, 1e-4 * i, 0.0], [0.0, 0.1, 0.0])
    snap = hand.get_state()
    run1 = [hand.step(DT, START, np.zeros(3)) for _ in range(300)]
    end1 = hand.position_m
    hand.set_state(snap)
    run2 = [hand.step(DT, START, np.zeros(3)) for _ in range(300)]
    np.testing.assert_array_equal(np.array(run1), np.array(run2))
    np.testing.assert_array_equal(hand.position_m, end1)


def test_reset_at_rest_elsewhere():
    hand = OperatorHand()
    path = MinimumJerkPath.hold(START, 1.0)
    hand.reset(path, position_m=START + [0.0, 0.0, 0.01])
    np.testing.assert_allclose(hand.position_m, START + [0.0, 0.0, 0.01])
    np.testing.assert_allclose(hand.velocity_mps, 0.0)
    # free hand (handle following it): the arm spring pulls it back to the intended point
    for _ in range(3000):
        hand.step(DT, hand.position_m, hand.velocity_mps)
    np.testing.assert_allclose(hand.position_m, START, atol=1e-5)


def test_hand_bad_input():
    hand = OperatorHand()
    with pytest.raises(DeltaInputError):
        hand.step(DT, START, np.zeros(3))  # no reset yet
    with pytest.raises(DeltaInputError):
        hand.reset("not a path")
    hand.reset(simple_path())
    with pytest.raises(DeltaInputError):
        hand.step(0.0, START, np.zeros(3))
    with pytest.raises(DeltaInputError):
        hand.step(DT, [np.nan, 0.0, 0.0], np.zeros(3))
    with pytest.raises(DeltaInputError):
        hand.step(DT, [0.1, 0.0], np.zeros(3))
    with pytest.raises(DeltaInputError):
        hand.force_on_handle([0.1, 0.0, np.inf], np.zeros(3))
    np.testing.assert_array_equal(hand.position_m, START)  # failed steps left the state alone
    with pytest.raises(DeltaInputError):
        OperatorHand(params="soft")

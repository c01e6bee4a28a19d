"""The soft virtual boundary near the joint limits, on its own and in the servo loop."""

import itertools
import math

import numpy as np
import pytest

from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.errors import DeltaInputError
from delta_gym.firmware.safety import SoftBoundary, as_boundary
from delta_gym.model.params import DEFAULT_PARAMS


def test_boundary_is_silent_inside_and_pushes_back_past_its_edges():
    b = SoftBoundary(margin_rad=math.radians(6.0), brake_accel_radps2=50.0, stiffness_nm_per_rad=10.0)
    p = DEFAULT_PARAMS
    lo, hi = p.alpha_min_rad, p.alpha_max_rad
    assert b.joint_torque(0.3, 1.0, lo, hi) is None
    assert np.array_equal(b.torque(np.array([0.0, 0.3, -0.3]), np.ones(3), p), np.zeros(3))
    hi_edge, lo_edge = hi - b.margin_rad, lo + b.margin_rad
    # Past the static edges, moving out: spring and damper.
    assert b.joint_torque(hi_edge + 0.01, 0.5, lo, hi) == pytest.approx(-10.0 * 0.01 - 0.3 * 0.5)
    assert b.joint_torque(lo_edge - 0.02, -0.5, lo, hi) == pytest.approx(10.0 * 0.02 + 0.3 * 0.5)
    # Moving back inside: the spring alone (the damper does not hold the joint at the wall).
    assert b.joint_torque(hi_edge + 0.01, -0.5, lo, hi) == pytest.approx(-0.1)
    # Fast towards a limit: held before the static edge (the edge moved in by v^2 / 2a = 0.16 rad),
    # by the damper alone; the same speed away from the limit is left alone.
    assert b.joint_torque(hi_edge - 0.1, 4.0, lo, hi) == pytest.approx(-0.3 * 4.0)
    assert b.joint_torque(hi_edge - 0.1, -4.0, lo, hi) is None
    assert b.joint_torque(hi_edge - 0.2, 4.0, lo, hi) is None


def test_boundary_rejects_bad_settings():
    with pytest.raises(DeltaInputError, match="stiffness"):
        SoftBoundary(stiffness_nm_per_rad=float("nan"))
    with pytest.raises(DeltaInputError, match="brake_accel"):
        SoftBoundary(brake_accel_radps2=0.0)
    with pytest.raises(DeltaInputError, match="soft_boundary"):
        as_boundary({"margin": 0.1})
    with pytest.raises(DeltaInputError, match="yes does not exist"):  # a string is a config file
        as_boundary("yes")
    assert as_boundary(True) == SoftBoundary() and as_boundary(False) is None


@pytest.mark.parametrize("signs", [(1, -1, -1), (1, 1, 1), (-1, 1, 1)])
def test_boundary_stops_a_full_scale_residual_with_no_hand(signs):
    """A constant full-scale residual on a released handle runs into the joint limits within a
    second without the boundary; with it the episode ends without a failure."""
    outcomes = {}
    for boundary in (False, True):
        env = DeltaHapticEnv(operator=False, soft_boundary=boundary, episode_s=2.0)
        try:
            env.reset(seed=40_000)
            action = np.array(signs, dtype=np.float32)
            while True:
                _, _, terminated, truncated, info = env.step(action)
                if terminated or truncated:
                    break
            outcomes[boundary] = (terminated, info.get("boundary_ticks"))
        finally:
            env.close()
    assert outcomes[False][0], "the residual should reach the limits without the boundary"
    assert not outcomes[True][0]
    assert outcomes[True][1] > 0


def test_boundary_is_silent_on_ordinary_reaches():
    env = DeltaHapticEnv(soft_boundary=True, episode_s=2.0)
    try:
        for seed in range(3):
            env.reset(seed=seed)
            for _ in itertools.count():
                _, _, terminated, truncated, info = env.step(np.zeros(3, dtype=np.float32))
                if terminated or truncated:
                    break
            assert info["boundary_ticks"] == 0
    finally:
        env.close()

"""The soft virtual boundary near the joint limits."""

import math

import numpy as np
import pytest

from delta_gym.device.safety import SoftBoundary
from delta_gym.errors import DeltaInputError
from delta_gym.model.params import DEFAULT_PARAMS


def test_boundary_is_silent_inside_and_pushes_back_past_its_edges():
    b = SoftBoundary(margin_rad=math.radians(6.0), stiffness_nm_per_rad=10.0, damping_nms_per_rad=0.1)
    p = DEFAULT_PARAMS
    inside = np.array([0.0, 0.3, -0.3])
    assert np.array_equal(b.torque(inside, np.ones(3), p), np.zeros(3))
    hi_edge, lo_edge = p.alpha_max_rad - b.margin_rad, p.alpha_min_rad + b.margin_rad
    alpha = np.array([hi_edge + 0.01, lo_edge - 0.02, 0.0])
    tau = b.torque(alpha, np.array([0.5, -0.5, 0.0]), p)
    assert tau[0] == pytest.approx(-10.0 * 0.01 - 0.1 * 0.5)
    assert tau[1] == pytest.approx(10.0 * 0.02 + 0.1 * 0.5)
    assert tau[2] == 0.0
    # Moving back inside: the damper does not hold the joint at the wall.
    back = b.torque(alpha, np.array([-0.5, 0.5, 0.0]), p)
    assert back[0] == pytest.approx(-0.1) and back[1] == pytest.approx(0.2)


def test_boundary_rejects_bad_settings():
    with pytest.raises(DeltaInputError, match="stiffness"):
        SoftBoundary(stiffness_nm_per_rad=float("nan"))

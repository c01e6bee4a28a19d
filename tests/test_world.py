"""Virtual world: free space and the spring-damper wall."""

import numpy as np
import pytest

from delta_gym import DeltaInputError
from delta_gym.operator.world import (
    DEFAULT_WALL_DAMPING_NSPM,
    DEFAULT_WALL_STIFFNESS_NPM,
    FreeSpace,
    VirtualEnvironment,
    VirtualWall,
)

POINT = np.array([0.20, 0.0, -0.03])


def test_free_space_is_zero():
    env = FreeSpace()
    assert isinstance(env, VirtualEnvironment)
    f = env.force([0.2, 0.01, 0.0], [0.1, 0.0, 0.0])
    assert f.shape == (3,) and not f.any()
    assert env.force(np.zeros((4, 5, 3)), np.ones((4, 5, 3))).shape == (4, 5, 3)
    assert env.in_contact([0.2, 0.0, 0.0]) is False
    assert env.in_contact(np.zeros((7, 3))).shape == (7,)


def test_wall_zero_outside_spring_inside():
    wall = VirtualWall(POINT, [0.0, 0.0, 2.0], stiffness_npm=1500.0, damping_nspm=0.0)
    np.testing.assert_array_equal(wall.normal, [0.0, 0.0, 1.0])
    outside = POINT + [0.01, -0.02, 0.005]
    assert not wall.force(outside, [0.0, 0.0, -1.0]).any()  # even moving fast towards the wall
    assert wall.in_contact(outside) is False
    inside = POINT + [0.01, 0.02, -0.004]
    assert wall.in_contact(inside) is True
    np.testing.assert_allclose(wall.force(inside, np.zeros(3)), [0.0, 0.0, 1500.0 * 0.004])
    np.testing.assert_allclose(wall.penetration_m(inside), 0.004)
    np.testing.assert_allclose(wall.signed_distance_m(outside), 0.005)


def test_wall_tilted_normal_and_damping():
    n = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    wall = VirtualWall(POINT, [3.0, 3.0, 0.0], stiffness_npm=2000.0, damping_nspm=5.0)
    np.testing.assert_allclose(wall.normal, n)
    x = POINT - 0.002 * n + [0.0, 0.0, 0.05]  # tangential offsets do not matter
    v_in = -0.1 * n + [0.0, 0.0, 0.3]  # moving into the wall: damping adds to the spring
    np.testing.assert_allclose(wall.force(x, v_in), (2000.0 * 0.002 + 5.0 * 0.1) * n)
    v_out = 0.2 * n
    np.testing.assert_allclose(wall.force(x, v_out), (2000.0 * 0.002 - 5.0 * 0.2) * n)


def test_wall_never_pulls():
    wall = VirtualWall(POINT, [0.0, 0.0, 1.0])
    rng = np.random.default_rng(0)
    pos = POINT + rng.uniform(-0.02, 0.02, (2000, 3))
    vel = rng.uniform(-2.0, 2.0, (2000, 3))  # fast exits make k d - b v.n negative
    f = wall.force(pos, vel)
    assert f.shape == (2000, 3)
    fn = f @ wall.normal
    assert (fn >= 0).all()
    np.testing.assert_allclose(f[:, :2], 0.0)  # along the normal only
    contact = wall.in_contact(pos)
    assert not f[~contact].any()
    assert (fn[contact] > 0).any() and (fn[contact] == 0).any()  # clipping happened somewhere
    expected = np.maximum(0.0, wall.stiffness_npm * wall.penetration_m(pos) - wall.damping_nspm * vel[:, 2])
    np.testing.assert_allclose(fn, np.where(contact, expected, 0.0))


def test_wall_defaults_and_broadcast():
    wall = VirtualWall(POINT, [0.0, 1.0, 0.0])
    assert wall.stiffness_npm == DEFAULT_WALL_STIFFNESS_NPM and wall.damping_nspm == DEFAULT_WALL_DAMPING_NSPM
    assert 1000.0 <= DEFAULT_WALL_STIFFNESS_NPM <= 3000.0  # inside delta-class K_max (CHAI3D: 5000 N/m)
    pos = np.broadcast_to(POINT - [0.0, 0.001, 0.0], (3, 4, 3))
    assert wall.force(pos, np.zeros(3)).shape == (3, 4, 3)
    assert wall.in_contact(pos).shape == (3, 4)
    assert "VirtualWall" in repr(wall)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"normal": [0.0, 0.0, 0.0]},
        {"normal": [0.0, np.nan, 1.0]},
        {"normal": [0.0, 1.0]},
        {"point_m": [[0.2, 0.0, 0.0]] * 2},
        {"stiffness_npm": 0.0},
        {"stiffness_npm": -100.0},
        {"stiffness_npm": np.inf},
        {"damping_nspm": -1.0},
    ],
)
def test_wall_bad_input(kwargs):
    args = {"point_m": POINT, "normal": [0.0, 0.0, 1.0]} | kwargs
    with pytest.raises(DeltaInputError):
        VirtualWall(**args)


def test_force_bad_input():
    wall = VirtualWall(POINT, [0.0, 0.0, 1.0])
    with pytest.raises(DeltaInputError):
        wall.force([0.2, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(DeltaInputError):
        wall.force(POINT, [np.nan, 0.0, 0.0])
    with pytest.raises(DeltaInputError):
        FreeSpace().force(POINT, [0.0, 0.0])

"""Virtual-work static model and the analytic gravity compensator."""

import numpy as np
import pytest

from delta_gym import DeltaInputError, GravityCompensator, LumpedMasses, UnreachablePoseError
from delta_gym.model.kinematics import jacobian
from tests.test_kinematics import random_working_poses


def test_torque_equals_energy_gradient():
    comp = GravityCompensator()
    alpha = random_working_poses(300, seed=5)
    h = 1e-5
    grad = np.stack(
        [(comp.potential_energy(alpha + h * e) - comp.potential_energy(alpha - h * e)) / (2 * h) for e in np.eye(3)],
        axis=-1,
    )
    assert np.max(np.abs(comp.torque(alpha) - grad)) < 1e-9


def test_force_term_is_jacobian_transpose():
    comp = GravityCompensator()
    alpha = random_working_poses(100, seed=6)
    force = np.random.default_rng(0).normal(size=alpha.shape)
    diff = comp.torque(alpha, force) - comp.torque(alpha)
    expected = np.einsum("...ji,...j->...i", jacobian(alpha), force)
    assert np.max(np.abs(diff - expected)) < 1e-12


def test_single_pose_path_equals_vectorised():
    comp = GravityCompensator()
    alpha = random_working_poses(50, seed=7)
    force = np.random.default_rng(1).normal(size=alpha.shape)
    batch = comp.torque(alpha, force)
    single = np.array([comp.torque(a, f) for a, f in zip(alpha, force, strict=True)])
    assert np.max(np.abs(batch - single)) < 1e-12


def test_symmetry_joints_2_and_3():
    comp = GravityCompensator()
    for deg in np.linspace(-20, 40, 13):
        a = np.deg2rad([deg * 0.7, deg, deg])
        for f in (None, [0, 0, 3.0], [0, 0, 5.0]):
            t = comp.torque(a, f)
            assert t[1] == pytest.approx(t[2], abs=1e-12)


def test_regressor_is_linear_model():
    comp = GravityCompensator()
    alpha = random_working_poses(100, seed=8)
    assert np.allclose(comp.regressor(alpha) @ comp.masses.as_array(), comp.torque(alpha), atol=1e-12)


def test_paper_lumping():
    m = LumpedMasses.from_params()
    assert m.upper_mass_kg == pytest.approx(2 / 3 * 0.0846)
    assert m.lower_mass_kg == pytest.approx(0.0846 + 0.7688)


def test_compensator_bad_input():
    comp = GravityCompensator()
    with pytest.raises(DeltaInputError):
        comp.torque([0.0, np.nan, 0.0])
    with pytest.raises(DeltaInputError):
        comp.torque(np.zeros((5, 3)), force=np.full((5, 3), np.nan))
    with pytest.raises(DeltaInputError):
        comp.torque([0.0, 0.0])
    with pytest.raises(UnreachablePoseError):
        comp.torque([0.0, 0.0, np.pi])
    with pytest.raises(UnreachablePoseError):
        comp.torque(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, np.pi]]))

"""M(alpha) from the link table against the simulation's torque response, for both mechanisms."""

import numpy as np
import pytest

from delta_gym.device.drive import DriveParams
from delta_gym.device.dynamics import mass_matrix, response_check
from delta_gym.device.sim import DeltaSim
from delta_gym.model.workspace import random_workspace_poses

POSE = np.array([0.2, -0.1, 0.35])


@pytest.fixture(scope="module")
def ideal():
    sim = DeltaSim(drive=DriveParams().ideal())
    yield sim
    sim.close()


def test_mass_matrix_is_symmetric_positive_and_the_same_for_both_trees():
    drive = DriveParams()
    for alpha in [np.zeros(3), POSE, *random_workspace_poses(3, seed=4)]:
        m = mass_matrix(alpha, mechanism="reduced")
        assert np.abs(m - m.T).max() < 1e-9 * np.abs(m).max()
        assert np.linalg.eigvalsh(m).min() > drive.reflected_inertia_kgm2  # the rotor alone is a floor
        full = mass_matrix(alpha, mechanism="full")
        # the reduced tree drops only the lower short links' spin about their own axis
        assert np.linalg.norm(m - full) / np.linalg.norm(full) < 1e-4
    # the rotor's reflected inertia adds N^2 J on the diagonal, nothing else
    bare = mass_matrix(POSE, drive=drive.replace(rotor_inertia_kgm2=0.0))
    assert np.allclose(mass_matrix(POSE) - bare, drive.reflected_inertia_kgm2 * np.eye(3), atol=1e-12)


def test_twenty_ms_response_matches_the_analytic_inertia(ideal):
    """The converged (20 ms) torque response is M(alpha) to well under 1 %."""
    for alpha in (POSE, np.zeros(3)):
        res = response_check(ideal, alpha, n_steps=20, torque_step_nm=0.01)
        assert res.frobenius_error < 0.005, res


def test_one_ms_response_is_linear_and_within_the_full_trees_error(ideal):
    """With the early exit off the first step's response is linear in the torque step, and no
    worse than the full tree's 8.2 % at its default settings (issue 9)."""
    small = response_check(ideal, POSE, n_steps=1, torque_step_nm=0.005)
    large = response_check(ideal, POSE, n_steps=1, torque_step_nm=0.1)
    assert abs(small.frobenius_error - large.frobenius_error) < 1e-4
    assert np.allclose(small.response_inertia, large.response_inertia, rtol=1e-3)
    assert small.frobenius_error <= 0.082

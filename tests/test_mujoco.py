"""The PyBullet device against an independent MuJoCo model of the same link table (optional)."""

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from delta_gym.checks.mujoco_model import MujocoDelta, mujoco_comparison, reduced_inertia  # noqa: E402
from delta_gym.device.dynamics import mass_matrix  # noqa: E402
from delta_gym.model.kinematics import forward_kinematics  # noqa: E402
from delta_gym.model.statics import GravityCompensator, LumpedMasses  # noqa: E402


@pytest.mark.parametrize("mechanism", ["reduced", "full"])
def test_mujoco_closes_the_loops_and_holds(mechanism):
    model = MujocoDelta(mechanism=mechanism)
    alpha = np.array([0.2, -0.1, 0.35])
    model.reset(alpha)
    hold = GravityCompensator(masses=LumpedMasses.exact_split()).torque(alpha)
    for _ in range(100):
        model.step(hold)
    disks = model.data.qpos[[model._qadr[f"disk_{i}"] for i in (1, 2, 3)]]
    assert np.linalg.norm(model.handle_pos_m - forward_kinematics(disks)) < 1e-5  # loops closed
    assert np.abs(disks - alpha).max() < 1e-3  # the exact gravity torque holds it
    # M(alpha) from MuJoCo's own tree inertia equals the link-table derivation
    m = reduced_inertia(model, alpha)
    ana = mass_matrix(alpha, mechanism=mechanism)
    assert np.linalg.norm(m - ana) / np.linalg.norm(ana) < 1e-4


def test_default_device_follows_mujoco():
    """Issue 9: within 0.05 mm at 0.5 s of open-loop motion with a spring hand, M within 1 %."""
    res = mujoco_comparison(n_poses=3)
    r = res["reduced"]
    assert r["open_loop_travel_m"] > 0.05
    assert r["open_loop_vs_pybullet_default_at_end_m"] < 5e-5
    assert r["inertia_vs_analytic_max"] < 0.01

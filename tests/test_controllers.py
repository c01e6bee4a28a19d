"""Static compensators and the static controller."""

import json
import math

import numpy as np
import pytest

from delta_gym.control import FeedforwardController, StaticController
from delta_gym.device.drive import DriveParams
from delta_gym.device.sim import DeltaSim
from delta_gym.envs.observation import ObservationLayout
from delta_gym.errors import DeltaInputError
from delta_gym.model.kinematics import inverse_kinematics, jacobian
from delta_gym.model.params import DEFAULT_PARAMS
from delta_gym.model.statics import COMPENSATORS, GravityCompensator, LumpedMasses, load_calibration, make_compensator

# Three poses around the workspace centre, off the symmetric ones: three different joint loads.
POSES = inverse_kinematics(np.array([[0.22, 0.0, 0.0], [0.19, -0.03, 0.04], [0.25, 0.035, -0.03]]))
FORCES = np.array([[0.0, 0.0, 0.0], [1.0, -2.0, 3.0], [-0.5, 0.25, -4.0]])


def test_none_is_the_jacobian_transpose():
    comp = make_compensator("none")
    assert comp.masses == LumpedMasses(0.0, 0.0, 0.0)
    for alpha in POSES:
        assert np.all(comp.torque(alpha) == 0.0)
        assert np.all(comp.torque(alpha, np.zeros(3)) == 0.0)
        for f in FORCES[1:]:
            expected = jacobian(alpha).T @ f
            assert np.allclose(comp.torque(alpha, f), expected, rtol=1e-10, atol=1e-12)
    # batched evaluation agrees with the single-pose path
    batch = comp.torque(POSES, FORCES)
    assert np.allclose(batch, [comp.torque(a, f) for a, f in zip(POSES, FORCES, strict=True)], rtol=1e-12, atol=1e-14)


def test_exact_is_the_simulations_gravity_truth():
    comp = make_compensator("exact")
    sim = DeltaSim(drive=DriveParams().ideal())
    try:
        for alpha in POSES:
            truth = sim.gravity_torque_truth(alpha)
            assert np.abs(truth).max() > 0.1  # a real gravity load
            assert np.allclose(comp.torque(alpha), truth, rtol=1e-12, atol=1e-14)
        # F_des adds J^T F on top of gravity
        f = FORCES[1]
        added = comp.torque(POSES[1], f) - sim.gravity_torque_truth(POSES[1])
        assert np.allclose(added, jacobian(POSES[1]).T @ f, rtol=1e-9, atol=1e-10)
    finally:
        sim.close()


def test_analytic_is_the_papers_lumping_and_differs_from_exact():
    analytic, exact = make_compensator("analytic"), make_compensator("exact")
    assert analytic.masses == LumpedMasses.from_params()
    assert not np.allclose(analytic.torque(POSES[1]), exact.torque(POSES[1]), rtol=1e-3)


def test_calibrated_loads_the_shipped_calibration():
    from importlib import resources

    shipped = json.loads((resources.files("delta_gym") / "data" / "calibration.json").read_text())["masses"]
    comp = make_compensator("calibrated")
    assert comp.masses == LumpedMasses(shipped["disk_moment_kgm"], shipped["upper_mass_kg"], shipped["lower_mass_kg"])
    assert load_calibration() == comp.masses
    # close to the device's exact masses: it was identified on the simulated device
    exact = LumpedMasses.exact_split()
    assert np.allclose(comp.masses.as_array(), exact.as_array(), rtol=0.5)


def test_calibrated_from_a_given_file(tmp_path):
    path = tmp_path / "cal.json"
    path.write_text(json.dumps({"masses": {"disk_moment_kgm": 0.01, "upper_mass_kg": 0.02, "lower_mass_kg": 0.7}}))
    comp = make_compensator("calibrated", calibration=path)
    assert comp.masses == LumpedMasses(0.01, 0.02, 0.7)
    assert np.array_equal(
        comp.torque(POSES[0]), GravityCompensator(masses=LumpedMasses(0.01, 0.02, 0.7)).torque(POSES[0])
    )


def test_make_compensator_passes_an_instance_through():
    comp = GravityCompensator(masses=LumpedMasses(0.0, 0.1, 0.2))
    assert make_compensator(comp) is comp


@pytest.mark.parametrize("name", ["bogus", "Analytic", ""])
def test_unknown_compensator_raises(name):
    with pytest.raises(DeltaInputError):
        make_compensator(name)
    with pytest.raises(DeltaInputError):
        StaticController(name)
    assert issubclass(DeltaInputError, ValueError)


@pytest.mark.parametrize("name", COMPENSATORS)
def test_static_controller_acts_zero(name):
    ctrl = StaticController(name)
    assert ctrl.name == name and ctrl.compensator == name
    ctrl.reset()
    for obs in (np.zeros(24, dtype=np.float32), np.full(24, 3.0, dtype=np.float32)):
        action = ctrl.act(obs)
        assert action.shape == (3,) and action.dtype == np.float32
        assert np.array_equal(action, np.zeros(3))
    assert StaticController(name, "custom").name == "custom"


def test_feedforward_controller_friction_and_inertia():
    ctrl = FeedforwardController()
    layout = ObservationLayout(DriveParams().joint_torque_limit_nm)
    obs = layout.zeros()
    obs[layout.slices["alpha_rad"]] = [0.3, 0.2, 0.4]
    assert np.array_equal(ctrl.act(obs), np.zeros(3, dtype=np.float32))  # at rest: nothing to feed forward
    moving = obs.copy()
    moving[layout.slices["alpha_dot_radps"]] = [2.0, -2.0, 0.0]  # rad/s
    a = ctrl.act(moving)
    assert a[0] > 0 and a[1] < 0 and abs(a[2]) < 1e-6  # friction is compensated along the motion
    accel = obs.copy()
    accel[layout.slices["alpha_ddot_radps2"]] = [0.5, 0.0, 0.0]  # 0.01 x 50 rad/s^2
    b = ctrl.act(accel)
    assert b[0] > 0 and np.all(np.abs(b) <= 1.0)


def test_a_policy_carries_its_device_controller_into_the_benchmark(tmp_path):
    """A policy trained with the observer, the contact gate and the identified law is scored in envs
    built with them: its observation has the trained size and the law runs in the servo loop."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import SAC

    from delta_gym.bench.compensation import BenchConfig, evaluate_controller
    from delta_gym.control.base import controller_env_kwargs
    from delta_gym.control.policy_file import save_policy
    from delta_gym.control.residual import ResidualPolicyController
    from delta_gym.envs.haptic_env import DeltaHapticEnv
    from delta_gym.firmware.dynamics_law import IdentifiedDynamicsLaw

    kwargs = {"observer": True, "contact_gate": True, "residual_law": "identified", "soft_boundary": True}
    env = DeltaHapticEnv(**kwargs)
    model = SAC("MlpPolicy", env, policy_kwargs={"net_arch": [8]}, seed=0)
    env.close()
    path = save_policy(model, tmp_path / "p.zip", {"algo": "sac", "env_kwargs": {**kwargs, "task": "mix"}})
    ctrl = ResidualPolicyController.load(path)
    assert isinstance(ctrl.residual_law, IdentifiedDynamicsLaw)
    assert ctrl.env_kwargs == {"observer": True, "contact_gate": True, "soft_boundary": True}
    assert "identified" in ctrl.name
    env_kwargs = controller_env_kwargs(ctrl)
    assert env_kwargs["residual_law"] is ctrl.residual_law and "task" not in env_kwargs
    cfg = BenchConfig(episodes=1, wall_episodes=1, grid_per_axis=2, drift_points=1, episode_s=0.3, zwidth=None)
    out = evaluate_controller(ctrl, cfg)  # would fail on a 24-value observation
    assert math.isfinite(out["free_fast_rms_n"])
    with pytest.raises(DeltaInputError, match="env_kwargs"):
        ctrl.env_kwargs = {"task": "wall"}
        controller_env_kwargs(ctrl)


def test_float_jacobian_products_match_the_matrix():
    from delta_gym.model.kinematics import (
        forward_kinematics,
        jacobian,
        jacobian_inv_t_product_floats,
        jacobian_t_product_floats,
    )

    rng = np.random.default_rng(0)
    for _ in range(50):
        alpha = rng.uniform(-0.3, 0.9, 3)
        f = rng.normal(size=3)
        ca, sa, xyz = np.cos(alpha), np.sin(alpha), forward_kinematics(alpha)
        j = jacobian(alpha)
        assert np.allclose(jacobian_t_product_floats(ca, sa, xyz, f, DEFAULT_PARAMS), j.T @ f, rtol=1e-10, atol=1e-14)
        assert np.allclose(
            jacobian_inv_t_product_floats(ca, sa, xyz, f, DEFAULT_PARAMS), np.linalg.solve(j.T, f), rtol=1e-9
        )

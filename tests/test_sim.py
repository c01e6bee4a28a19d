"""The PyBullet device: exact reset, loop closure in motion, statics, drive, encoders, snapshots."""

import numpy as np
import pytest

from delta_gym.checks import validation as validate
from delta_gym.device.bullet import pb
from delta_gym.device.description import build_mechanism, link_frames
from delta_gym.device.drive import DriveParams, Encoders
from delta_gym.device.sim import DeltaSim, SolverSettings
from delta_gym.errors import DeltaInputError, SimulationError

POSE = np.array([0.2, -0.1, 0.35])  # off the symmetric home: three different joint loads


@pytest.fixture(scope="module")
def ideal():
    """Friction-free, rigid drive: comparable with the analytic model."""
    sim = DeltaSim(drive=DriveParams().ideal())
    yield sim
    sim.close()


@pytest.fixture(scope="module")
def real():
    """The default drive: friction, saturation, encoders."""
    sim = DeltaSim()
    yield sim
    sim.close()


def _quat_to_matrix(q) -> np.ndarray:
    return np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)


@pytest.fixture(scope="module")
def ideal_full():
    sim = DeltaSim(drive=DriveParams().ideal(), mechanism="full")
    yield sim
    sim.close()


@pytest.mark.parametrize("mechanism", ["reduced", "full"])
@pytest.mark.parametrize("alpha", [np.zeros(3), POSE, np.deg2rad([10.0, 10.0, 10.0]), np.deg2rad([-30.0, 60.0, 5.0])])
def test_reset_places_every_link_exactly(ideal, ideal_full, alpha, mechanism):
    ideal = ideal if mechanism == "reduced" else ideal_full
    assert ideal.mechanism == mechanism
    state = ideal.reset(alpha)
    frames = link_frames(alpha, mechanism=mechanism)
    assert len(ideal.link_index) == (13 if mechanism == "reduced" else 19)  # base + 12 or 18 moving links
    coms = {link.name: np.array(link.com_m) for link in build_mechanism(mechanism=mechanism)[0]}
    for name, idx in ideal.link_index.items():
        if idx < 0:
            continue
        ls = pb.getLinkState(ideal.body_id, idx, computeForwardKinematics=1, physicsClientId=ideal.client_id)
        pos, rot = frames[name]
        # getLinkState's centre-of-mass pose (entries 0, 1) is double precision: exact to 1e-9 m
        assert np.abs(np.array(ls[0]) - (pos + rot @ coms[name])).max() < 1e-9, name
        assert np.abs(_quat_to_matrix(ls[1]) - rot).max() < 1e-9, name  # inertial frames are unrotated
        # its link-frame pose (entries 4, 5) comes back rounded to float32 (~1e-8 m at 0.2 m)
        assert np.abs(np.array(ls[4]) - pos).max() < 5e-8, name
        assert np.abs(_quat_to_matrix(ls[5]) - rot).max() < 1e-6, name
    assert ideal.closure_error_m() < 1e-12
    assert np.array_equal(state.alpha_rad, alpha)
    assert np.abs(state.handle_pos_m - frames["platform"][0]).max() < 1e-9
    assert np.abs(state.alpha_dot_radps).max() == 0.0 and np.abs(state.handle_vel_mps).max() < 1e-12


def test_settings_defaults(ideal, ideal_full):
    s = SolverSettings()
    assert (s.iterations, s.inner_iterations, s.erp, s.residual_threshold) == (25, 4, 0.8, None)
    assert SolverSettings.for_mechanism("full") == s == ideal_full.solver
    r = SolverSettings.for_mechanism("reduced")
    assert r == ideal.solver and r.residual_threshold == 0.0  # the early exit off: fixed work per step
    with pytest.raises(DeltaInputError):
        SolverSettings.for_mechanism("half")
    with pytest.raises(DeltaInputError):
        DeltaSim(mechanism="half")


def test_loop_closure_in_fast_motion(ideal):
    res = validate.closure_in_motion(ideal, seed=0, duration_s=2.0)
    assert res.max_handle_speed_mps >= 0.4
    assert res.max_closure_error_m <= 1e-5  # 0.01 mm
    assert res.median_closure_error_m <= res.max_closure_error_m


def test_statics_holding_torque_matches_truth(ideal):
    res = validate.statics_check(ideal, n_poses=50, settle_s=0.4)
    assert res.n_poses == 50
    assert res.max_error_nm <= 1e-3
    # the paper's 2/3-1/3 lumping differs from the distributed masses by a few 10 mN m: a real gap
    assert 0.005 < res.max_truth_vs_analytic_nm < 0.1


def test_saturation(real):
    lim = real.drive.joint_torque_limit_nm
    assert lim == pytest.approx(0.15 * 12)
    real.reset(POSE)
    state = real.step([10.0, -10.0, 0.5])
    assert state.saturated.tolist() == [True, True, False]
    assert state.joint_torque_nm.tolist() == [lim, -lim, 0.5]
    after_clip = state.alpha_dot_radps
    real.reset(POSE)
    state = real.step([lim, -lim, 0.5])
    assert not state.saturated.any()
    assert np.array_equal(state.alpha_dot_radps, after_clip)  # the limit was delivered, not the command


@pytest.mark.parametrize("bad", [[np.nan, 0.0, 0.0], [0.0, np.inf, 0.0], [0.0, 0.0], [[0.0, 0.0, 0.0]] * 2])
def test_bad_torque_command_raises(real, bad):
    real.reset(POSE)
    with pytest.raises(DeltaInputError):
        real.step(bad)


def test_bad_construction_raises():
    with pytest.raises(DeltaInputError):
        DeltaSim(physics_hz=0.0)
    with pytest.raises(DeltaInputError):
        DriveParams(cable_stiffness_nm_per_rad=-1.0)


def test_huge_force_blow_up_raises():
    sim = DeltaSim()
    try:
        sim.reset(POSE)
        tau = sim.gravity_torque_truth(POSE)
        with pytest.raises(SimulationError, match="loop closure"):
            for _ in range(20):
                sim.apply_handle_force([1e5, 1e5, 1e5])
                sim.step(tau)
    finally:
        sim.close()


def test_tiny_closure_tolerance_raises():
    sim = DeltaSim(closure_tol_m=1e-12)
    try:
        with pytest.raises(SimulationError):
            for _ in range(100):
                sim.step([1.0, -1.0, 1.0])
    finally:
        sim.close()


def test_friction_holds_below_coulomb_and_slips_above(real):
    coulomb = real.drive.joint_coulomb_nm
    assert coulomb == pytest.approx(12 * 4e-3 + 5e-3)
    res = real.drive.joint_resolution_rad
    g = real.gravity_torque_truth(POSE)
    real.reset(POSE)
    for _ in range(200):
        real.step(g + [0.5 * coulomb, 0.0, 0.0])
    # Stiction holds to a few encoder counts in 0.2 s: the iterative solve leaves a small residual
    # velocity in the friction rows (0.3 mrad in 0.2 s on the reduced tree at 2/8, 0.1 mrad on the
    # full tree at 25/4; see the README, "Solver settings")
    assert np.abs(real.alpha_rad - POSE).max() < 2 * res
    real.reset(POSE)
    for _ in range(200):
        real.step(g + [2.0 * coulomb, 0.0, 0.0])
    assert real.alpha_rad[0] - POSE[0] > 0.02  # it slips, in the direction of the torque


def test_encoder_quantisation(real):
    drive = real.drive
    res = drive.joint_resolution_rad
    assert res == pytest.approx(2 * np.pi / (drive.encoder_counts_per_rev * drive.ratio), rel=1e-15)
    enc = Encoders(drive)
    vals = enc.read(np.array([0.4 * res, 1.6 * res, -0.4 * res]))
    assert np.allclose(vals, [0.0, res, -res], atol=1e-18)
    for alpha in (POSE, np.deg2rad([7.3, -11.1, 40.0])):
        state = real.reset(alpha)
        counts = state.encoder_alpha_rad / res
        assert np.allclose(counts, np.round(counts), atol=1e-6)
        diff = state.alpha_rad - state.encoder_alpha_rad
        assert (diff >= -1e-15).all() and (diff < res).all()
        assert np.array_equal(real.encoder_alpha_rad(), state.encoder_alpha_rad)


def test_handle_force_acts_for_one_step(ideal):
    g = ideal.gravity_torque_truth(POSE)
    ideal.reset(POSE)
    ideal.apply_handle_force([5.0, 0.0, 0.0])
    v1 = ideal.step(g).handle_vel_mps
    v2 = ideal.step(g).handle_vel_mps
    assert v1[0] > 1e-3  # pushed along +X
    assert abs(v2[0] - v1[0]) < 0.1 * v1[0]  # no second push
    ideal.reset(POSE)
    ideal.apply_handle_force([5.0, 0.0, 0.0])
    ideal.step(g)
    ideal.apply_handle_force([5.0, 0.0, 0.0])
    v2_twice = ideal.step(g).handle_vel_mps
    assert v2_twice[0] == pytest.approx(2 * v1[0], rel=0.1)


def test_save_restore_reproduces_a_trajectory(real):
    rng = np.random.default_rng(0)
    kicks = rng.normal(0.0, 0.3, size=(300, 3))
    real.reset(POSE)
    for k in range(50):
        real.step_fast(real.gravity_torque_truth(real.alpha_rad) + kicks[k])
    snapshot = real.save_state()

    def run() -> np.ndarray:
        out = []
        for k in range(300):
            a = real.alpha_rad
            real.step_fast(real.gravity_torque_truth(a) + kicks[k] + 5.0 * (POSE - a))
            out.append(np.concatenate([real.alpha_rad, real.state.alpha_dot_radps, real.handle_pos_m]))
        return np.array(out)

    first = run()
    real.restore_state(snapshot)
    second = run()
    assert np.abs(first[-1, :3] - first[0, :3]).max() > 1e-3  # it did move
    assert np.array_equal(first, second)


def test_two_instances_are_independent():
    a, b = DeltaSim(), DeltaSim()
    try:
        assert a.client_id != b.client_id
        a.reset(POSE)
        b.reset(POSE)
        tau = a.gravity_torque_truth(POSE) + [0.3, -0.2, 0.1]
        traj_a = []
        for _ in range(100):
            traj_a.append(a.step(tau).alpha_rad)
        untouched = pb.getJointStates(b.body_id, b.disk_joints, physicsClientId=b.client_id)
        assert [s[0] for s in untouched] == POSE.tolist()
        traj_b = [b.step(tau).alpha_rad for _ in range(100)]
        assert np.array_equal(np.array(traj_a), np.array(traj_b))  # same inputs, same trajectory
        a.close()
        assert np.isfinite(b.step(tau).alpha_rad).all()  # closing one leaves the other running
    finally:
        a.close()
        b.close()


def test_cable_compliance_is_stable_and_settles_near_rigid(ideal):
    k = 200.0  # N m/rad at the disk
    cable = DeltaSim(drive=DriveParams(cable_stiffness_nm_per_rad=k, friction=False))
    try:
        assert cable.rotor is not None
        rigid_hold = validate.holding_torque(ideal, POSE)
        cable_hold = validate.holding_torque(cable, POSE)
        assert np.abs(cable_hold - rigid_hold).max() < 1e-4
        assert np.abs(cable.alpha_rad - POSE).max() < 1e-5
        # the rotor winds up by tau / k behind the disk
        wind = cable.rotor.theta - cable.alpha_rad
        assert np.allclose(wind, cable.gravity_torque_truth(POSE) / k, atol=1e-5)
        res = validate.closure_in_motion(cable, duration_s=1.0)
        assert res.max_closure_error_m <= 1e-5 and res.max_handle_speed_mps > 0.2
    finally:
        cable.close()
    with_friction = DeltaSim(drive=DriveParams(cable_stiffness_nm_per_rad=k))
    try:
        validate.holding_torque(with_friction, POSE, settle_s=0.3, average_s=0.1)
        assert np.abs(with_friction.alpha_rad - POSE).max() < 1e-3
    finally:
        with_friction.close()


def test_closure_soak_runs_on_other_sweeps_with_the_soft_boundary():
    from delta_gym.bench.sim_speed import closure_soak
    from delta_gym.device.solver import SolverSettings

    out = closure_soak(2000, solver=SolverSettings(iterations=1, inner_iterations=20, residual_threshold=0.0),
                       soft_boundary=True)  # fmt: skip
    assert out["solver"] == "1 x 20" and out["soft_boundary"] is True
    assert out["physics_steps"] >= 2000 and out["simulation_failures"] == 0
    assert 0.0 < out["closure_max_m"] < 1e-4

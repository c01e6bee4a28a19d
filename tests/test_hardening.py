"""Regression tests of issue 12, one (or a few) per item of its "What was found" list.

Each test is named after its item (``test_item<N>_...``) and failed before the fix. The CLI's
items (3) are in ``test_cli_errors.py``; the property-based tests in ``test_properties.py``.
"""

import copy
import gc
import json
import math
import pickle
import tempfile

import gymnasium as gym
import numpy as np
import pytest

import delta_gym  # noqa: F401
from delta_gym.device.bullet import pb
from delta_gym.device.sim import DeltaSim, SolverSettings
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.envs.reward import Reward
from delta_gym.errors import ClosedError, DeltaInputError, SimulationError
from delta_gym.model.kinematics import (
    _COS_PHI_F,
    _SIN_PHI_F,
    elbow_points,
    forward_kinematics,
    forward_kinematics_masked,
    inverse_kinematics,
    jacobian,
)
from delta_gym.model.params import DeltaParams
from delta_gym.model.statics import GravityCompensator, LumpedMasses, load_calibration, make_compensator
from delta_gym.model.trajectory import MinimumJerkPath
from delta_gym.operator.hand import OperatorHand
from delta_gym.operator.world import FreeSpace, VirtualWall


class NaNOnceLaw:
    """A 1 kHz residual law that returns NaN on one chosen call: a blow-up from inside the loop."""

    def __init__(self, at_call: int) -> None:
        self.at_call, self.calls = at_call, 0

    def reset(self) -> None:
        pass

    def torque(self, state) -> np.ndarray:
        self.calls += 1
        return np.full(3, np.nan) if self.calls == self.at_call else np.zeros(3)


# --- 1. one NaN blow-up is permanent ----------------------------------------------------------------


def test_item1_sim_reset_recovers_from_a_nan_blowup():
    sim = DeltaSim()
    try:
        with pytest.raises(SimulationError, match="NaN"):
            sim.step_fast(np.full(3, np.nan))
        alpha = np.array([0.1, -0.05, 0.2])
        state = sim.reset(alpha)
        assert np.isfinite(state.handle_pos_m).all()
        assert np.allclose(state.handle_pos_m, forward_kinematics(alpha), atol=1e-9)
        assert sim.generation == 1
        tau = sim.gravity_torque_truth(alpha)
        for _ in range(200):
            sim.step_fast(tau)
        assert sim.closure_error_m() < 1e-5
    finally:
        sim.close()


def test_item1_sim_with_custom_params_rebuilds_after_blowup():
    sim = DeltaSim(DeltaParams(bar_length_m=0.26))
    try:
        with pytest.raises(SimulationError):
            sim.step_fast(np.full(3, np.nan))
        sim.reset(np.zeros(3))
        sim.step(np.zeros(3))
        assert np.isfinite(sim.handle_pos_m).all()
    finally:
        sim.close()


def test_item1_env_turns_a_blowup_into_a_termination_and_the_next_reset_works():
    env = gym.make("delta_gym:DeltaHaptic-v0", residual_law=NaNOnceLaw(at_call=5), render_mode="rgb_array")
    try:
        env.reset(seed=0)
        obs, reward, terminated, truncated, info = env.step(np.ones(3, np.float32))
        assert terminated and not truncated
        assert info["failure"].startswith("simulation:")
        assert np.isfinite(obs).all() and math.isfinite(reward)
        obs, _ = env.reset(seed=1)
        assert np.isfinite(obs).all()
        for _ in range(5):
            obs, _, terminated, _, info = env.step(np.zeros(3, np.float32))
            assert not terminated and np.isfinite(obs).all()
        assert env.render().shape == (240, 320, 3)  # the visuals came back after the rebuild
    finally:
        env.close()


# --- 2. numeric settings are not validated ----------------------------------------------------------


@pytest.mark.parametrize("bad", [math.nan, math.inf, -0.01, "1", None, 1j])
def test_item2_lumped_masses_reject_nan_negative_and_non_numbers(bad):
    with pytest.raises(DeltaInputError, match="LumpedMasses.upper_mass_kg"):
        LumpedMasses(0.01, bad, 0.9)


def test_item2_calibration_json_with_nan_is_rejected(tmp_path):
    path = tmp_path / "nan.json"
    path.write_text('{"masses": {"disk_moment_kgm": NaN, "upper_mass_kg": 0.02, "lower_mass_kg": 0.9}}')
    with pytest.raises(DeltaInputError, match="nan.json.*disk_moment_kgm"):
        load_calibration(path)
    with pytest.raises(DeltaInputError):
        make_compensator("calibrated", calibration=path)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"force_scale_n": math.nan},
        {"force_scale_n": 0.0},
        {"force_scale_n": -1.0},
        {"action_penalty": math.nan},
        {"action_penalty": -0.01},
        {"failure_penalty": -1.0},
        {"max_step_cost": 0.0},
        {"residual_limit_nm": math.nan},
        {"residual_limit_nm": -0.5},
        {"velocity_cutoff_hz": math.nan},
        {"accel_cutoff_hz": math.nan},
        {"accel_cutoff_hz": 0.0},
        {"velocity_cutoff_hz": 600.0},  # above the 500 Hz Nyquist limit of a 1 kHz loop
        {"episode_s": 0.0},
        {"physics_hz": "1000"},
        {"control_hz": math.inf},
    ],
)
def test_item2_env_numeric_settings_are_validated(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(DeltaInputError, match=name):
        DeltaHapticEnv(**kwargs)


def test_item2_reward_rejects_bad_constants():
    with pytest.raises(DeltaInputError, match="force_scale_n"):
        Reward(force_scale_n=0.0)
    with pytest.raises(DeltaInputError, match="action_penalty"):
        Reward(action_penalty=-1.0)


@pytest.mark.parametrize("tol", [math.nan, 0.0, -1e-3, math.inf])
def test_item2_closure_tolerance_is_validated(tol):
    with pytest.raises(DeltaInputError, match="closure_tol_m"):
        DeltaSim(closure_tol_m=tol)


def test_item2_solver_settings_are_validated():
    with pytest.raises(DeltaInputError, match="iterations"):
        SolverSettings(iterations=0)
    with pytest.raises(DeltaInputError, match="erp"):
        SolverSettings(erp=math.nan)


# --- 4. errors that are not DeltaInputError ---------------------------------------------------------


def test_item4_unknown_task_is_a_delta_input_error():
    with pytest.raises(DeltaInputError, match="task must be one of 'free', 'hold', 'wall'"):
        DeltaHapticEnv(task="bogus")
    with pytest.raises(DeltaInputError, match="task_kwargs"):
        DeltaHapticEnv(task="free", task_kwargs={"bogus": 1})


def test_item4_calibration_file_with_a_missing_key(tmp_path):
    path = tmp_path / "partial.json"
    path.write_text(json.dumps({"masses": {"disk_moment_kgm": 0.01, "upper_mass_kg": 0.02}}))
    with pytest.raises(DeltaInputError, match="lower_mass_kg"):
        load_calibration(path)
    for text, match in (("{not json", "not valid JSON"), ("[1, 2]", "masses")):
        path.write_text(text)
        with pytest.raises(DeltaInputError, match=match):
            load_calibration(path)
    with pytest.raises(DeltaInputError, match="cannot be read"):
        load_calibration(tmp_path / "missing.json")


def test_item4_torque_force_shapes_broadcast_or_raise_delta_errors():
    comp = GravityCompensator()
    alpha = np.zeros(3)
    one = comp.torque(alpha, force=[0.0, 0.0, 3.0])
    batch = comp.torque(alpha, force=[[0.0, 0.0, 3.0]])
    assert batch.shape == (1, 3) and np.allclose(batch[0], one, atol=1e-15)
    assert comp.torque(np.zeros((4, 3)), force=np.zeros((1, 3))).shape == (4, 3)
    with pytest.raises(DeltaInputError, match="does not broadcast"):
        comp.torque(np.zeros((4, 3)), force=np.zeros((5, 3)))


def test_item4_restore_of_an_unknown_state_id():
    sim = DeltaSim()
    try:
        with pytest.raises(DeltaInputError, match="state_id"):
            sim.restore_state(12345)
        with pytest.raises(DeltaInputError, match="state_id"):
            sim.restore_state("0")
        sid = sim.save_state()
        sim.step(np.zeros(3))
        sim.restore_state(sid)
        assert sim.time_s > 0  # time is the sim's own counter; the physics state came back
    finally:
        sim.close()


def test_item4_render_before_reset():
    env = DeltaHapticEnv(render_mode="rgb_array")
    try:
        with pytest.raises(DeltaInputError, match=r"call reset\(\) before render\(\)"):
            env.render()
    finally:
        env.close()


@pytest.mark.parametrize(
    "bad", [["a", "b", "c"], [[0.0, 0.0, 0.0], [0.0, 0.0]], np.zeros(3) + 1j, np.array([None, 1, 2]), "abc"]
)
def test_item4_strings_ragged_complex_and_objects_are_delta_input_errors(bad):
    comp = GravityCompensator()
    wall = VirtualWall([0.2, 0.0, 0.0], [0.0, 0.0, 1.0])
    hand = OperatorHand()
    calls = [
        lambda: forward_kinematics(bad),
        lambda: forward_kinematics_masked(bad),
        lambda: inverse_kinematics(bad),
        lambda: jacobian(bad),
        lambda: comp.torque(bad),
        lambda: comp.torque(np.zeros(3), force=bad),
        lambda: FreeSpace().force(bad, np.zeros(3)),
        lambda: wall.force(bad, np.zeros(3)),
        lambda: hand.reset(MinimumJerkPath.hold(np.array([0.2, 0.0, 0.0]), 1.0), position_m=bad),
    ]
    for call in calls:
        with pytest.raises(DeltaInputError):
            call()


# --- 5. use after close() -------------------------------------------------------------------------------


def test_item5_sim_after_close_raises_closed_error():
    sim = DeltaSim()
    sim.close()
    sim.close()  # idempotent
    assert sim.closed
    for call in (
        lambda: sim.step(np.zeros(3)),
        lambda: sim.step_fast(np.zeros(3)),
        lambda: sim.reset(np.zeros(3)),
        lambda: sim.save_state(),
        lambda: sim.restore_state(0),
        lambda: sim.apply_handle_force(np.zeros(3)),
        lambda: sim.set_dynamics(disk_mass_scale=1.1),
    ):
        with pytest.raises(ClosedError, match="closed"):
            call()


def test_item5_env_after_close_raises_closed_error():
    env = gym.make("delta_gym:DeltaHaptic-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.close()
    env.close()
    for call in (lambda: env.step(np.zeros(3, np.float32)), lambda: env.reset(seed=1), lambda: env.render()):
        with pytest.raises(ClosedError):
            call()


# --- 6. copy.deepcopy(DeltaSim) shares the physics client ------------------------------------------------


def test_item6_copies_of_a_sim_are_refused_and_the_original_survives():
    sim = DeltaSim()
    try:
        for copier in (copy.deepcopy, copy.copy, pickle.dumps):
            with pytest.raises(DeltaInputError, match="cannot be copied"):
                copier(sim)
        gc.collect()
        assert pb.isConnected(sim.client_id)
        sim.step(np.zeros(3))
    finally:
        sim.close()


def test_item6_an_env_deepcopy_is_a_new_env_with_its_own_client():
    env = DeltaHapticEnv(episode_s=0.2)
    try:
        twin = copy.deepcopy(env)
        assert twin.sim.client_id != env.sim.client_id
        twin.close()
        del twin
        gc.collect()
        env.reset(seed=0)
        env.step(np.zeros(3, np.float32))
    finally:
        env.close()


# --- 7. temporary URDF folders leak ------------------------------------------------------------------


def _urdf_temp_dirs(root) -> list:
    return sorted(p.name for p in root.iterdir() if p.name.startswith("delta_gym_urdf_"))


def test_item7_no_temporary_urdf_folder_is_left_behind(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    sim = DeltaSim(DeltaParams(bar_length_m=0.26))
    assert _urdf_temp_dirs(tmp_path) == []
    sim.close()
    assert _urdf_temp_dirs(tmp_path) == []


def test_item7_failed_construction_leaves_no_folder_and_no_client(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    clients = []
    real_connect = pb.connect

    def connect(*args, **kwargs):
        clients.append(real_connect(*args, **kwargs))
        return clients[-1]

    def broken(self, closures):
        raise RuntimeError("closing the loops failed")

    monkeypatch.setattr(pb, "connect", connect)
    monkeypatch.setattr(DeltaSim, "_close_loops", broken)
    with pytest.raises(RuntimeError, match="closing the loops"):
        DeltaSim(DeltaParams(bar_length_m=0.26))
    assert _urdf_temp_dirs(tmp_path) == []
    assert clients and not pb.isConnected(clients[0])


# --- 8. geometry validation gaps ----------------------------------------------------------------------


def test_item8_elbows_meeting_on_the_axis_are_rejected():
    with pytest.raises(DeltaInputError, match="a - b \\+ R"):
        DeltaParams(platform_radius_m=0.26)  # a - b + R = 0


def test_item8_a_bar_just_long_enough_to_reach_is_rejected():
    rho = 0.140 - 0.065 + 0.120
    with pytest.raises(DeltaInputError, match="nearly singular"):
        DeltaParams(bar_length_m=math.hypot(rho, 0.0006))  # home at x = 0.6 mm
    p = DeltaParams(bar_length_m=0.26)  # a valid neighbour: its home condition is the Jacobian's
    cond = np.linalg.cond(jacobian(np.zeros(3), p))
    assert p.home_condition == pytest.approx(cond, rel=1e-9)


@pytest.mark.parametrize(
    "limits",
    [{"alpha_max_rad": math.inf}, {"alpha_min_rad": -math.inf}, {"alpha_max_rad": 4.0}, {"alpha_min_rad": -4.0}],
)
def test_item8_infinite_or_out_of_circle_joint_limits_are_rejected(limits):
    with pytest.raises(DeltaInputError, match="alpha_m"):
        DeltaParams(**limits)


def test_item8_joint_travel_beyond_the_cable_arc_is_rejected():
    with pytest.raises(DeltaInputError, match="travel"):
        DeltaParams(alpha_min_rad=-1.6, alpha_max_rad=1.6)


# --- 9. FK near the collinear-elbow surface ---------------------------------------------------------


def _yz_det(alpha, p: DeltaParams) -> float:
    """det of the elbows' y-z differences: zero where the three elbows are collinear in the y-z plane."""
    rho = [p.base_radius_m - p.platform_radius_m + p.disk_radius_m * math.cos(a) for a in alpha]
    by = [-_SIN_PHI_F[i] * rho[i] for i in range(3)]
    bz = [_COS_PHI_F[i] * rho[i] for i in range(3)]
    return (by[1] - by[0]) * (bz[2] - bz[0]) - (bz[1] - bz[0]) * (by[2] - by[0])


def _surface_poses(p: DeltaParams) -> list[np.ndarray]:
    """Poses on the collinear surface: bisection in alpha_1 for a grid of (alpha_2, alpha_3)."""
    out = []
    grid = np.linspace(-math.pi, math.pi, 721)
    for a2 in np.linspace(-3.0, 3.0, 7):
        for a3 in np.linspace(-3.0, 3.0, 7):
            d = np.array([_yz_det([a, a2, a3], p) for a in grid])
            for i in np.nonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0]:
                lo, hi = grid[i], grid[i + 1]
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    same = np.sign(_yz_det([mid, a2, a3], p)) == np.sign(_yz_det([lo, a2, a3], p))
                    lo, hi = (mid, hi) if same else (lo, mid)
                out.append(np.array([lo, a2, a3]))
    return out


def _circumradius(points: np.ndarray) -> float:
    a, b, c = (np.linalg.norm(points[i] - points[j]) for i, j in ((0, 1), (1, 2), (2, 0)))
    area2 = np.linalg.norm(np.cross(points[1] - points[0], points[2] - points[0]))
    return a * b * c / (2.0 * area2) if area2 > 0 else math.inf


def test_item9_fk_near_the_collinear_elbow_surface_is_exact():
    p = DeltaParams()
    poses = _surface_poses(p)
    assert len(poses) > 20
    checked = 0
    for pose in poses:
        for eps in (0.0, 1e-6, -1e-6, 1e-9):
            alpha = pose + np.array([eps, 0.0, 0.0])
            elbows = elbow_points(alpha, p)
            truly = _circumradius(elbows) < p.bar_length_m - 1e-12
            pos, ok = forward_kinematics_masked(alpha, p)
            if truly:
                assert ok, f"reachable pose {alpha} reported unreachable"
                residual = np.abs(np.linalg.norm(pos - elbows, axis=-1) - p.bar_length_m).max()
                assert residual < 1e-12, f"FK error {residual:.2e} m at {alpha}"
                checked += 1
            elif _circumradius(elbows) > p.bar_length_m + 1e-12:
                assert not ok
    assert checked > 50

"""The lumped dynamic model, its identification from excitation data and the 1 kHz feed-forward law."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from delta_gym.control.dynamics_ff import IdentifiedDynamicsController, IdentifiedDynamicsLaw
from delta_gym.device.sim import DeltaSim
from delta_gym.errors import DeltaInputError
from delta_gym.firmware.identification import fit_dynamics, identify, zero_phase_lowpass
from delta_gym.firmware.servo import ServoState
from delta_gym.model.dynamics import LumpedDynamics, load_dynamics, regressor
from delta_gym.model.kinematics import forward_kinematics, jacobian
from delta_gym.model.statics import make_compensator

POSE = np.array([0.2, -0.1, 0.3])


def test_torque_is_the_regressor_times_the_parameters():
    dyn = LumpedDynamics(0.9, 4e-3, 0.05, 1e-3)
    qd, qdd, acc = np.array([0.5, -0.2, 0.0]), np.array([3.0, 1.0, -2.0]), np.array([0.1, -0.4, 0.3])
    expected = 0.9 * jacobian(POSE).T @ acc + 4e-3 * qdd + 0.05 * np.tanh(qd / dyn.stiction_speed_radps) + 1e-3 * qd
    assert np.allclose(dyn.torque(POSE, qd, qdd, acc), expected, atol=1e-15)
    batch = regressor(np.stack([POSE, POSE]), np.stack([qd, qd]), np.stack([qdd, qdd]), np.stack([acc, acc]))
    assert batch.shape == (2, 3, 4)


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_lumped_dynamics_rejects_bad_values(bad):
    with pytest.raises(DeltaInputError, match="platform_mass_kg"):
        LumpedDynamics(bad, 1e-3, 0.0, 0.0)


def test_zero_phase_lowpass_has_no_lag():
    t = np.arange(4000) * 1e-3
    x = np.sin(2 * np.pi * 1.0 * t)[:, None] * np.ones((1, 3))
    y = zero_phase_lowpass(x, 1e-3, 12.0)
    mid = slice(500, 3500)
    lag = np.argmax(np.correlate(y[mid, 0], x[mid, 0], mode="full")) - (3000 - 1)
    assert lag == 0 and np.abs(y[mid] - x[mid]).max() < 0.02


def test_identification_recovers_the_dynamics_from_encoders_and_commands():
    """Five seconds of excitation on the nominal device (friction on) identify the moving mass and the
    Coulomb friction close to what the masses and the datasheet say, and explain most of the torque."""
    sim = DeltaSim()
    try:
        result = identify(sim, sim.drive, duration_s=5.0)
    finally:
        sim.close()
    ref, dyn = result.reference, result.dynamics
    assert dyn.platform_mass_kg == pytest.approx(ref["platform_mass_kg"], rel=0.15)
    assert dyn.coulomb_nm == pytest.approx(ref["coulomb_nm"], rel=0.3)
    assert ref["disk_inertia_kgm2"] < dyn.disk_inertia_kgm2 < 3 * ref["disk_inertia_kgm2"]  # + the bars' upper parts
    assert result.explained_fraction > 0.9


def test_fit_rejects_mismatched_data():
    grav = make_compensator("analytic")
    with pytest.raises(DeltaInputError):
        fit_dynamics(np.zeros((100, 3)), np.zeros((99, 3)), grav, 1e-3, grav.params)


def test_shipped_dynamics_load_and_bad_files_are_refused(tmp_path):
    dyn = load_dynamics()
    assert dyn.platform_mass_kg > 0.5
    path = dyn.write(tmp_path / "d.json", note="test")
    assert load_dynamics(path) == dyn
    (tmp_path / "bad.json").write_text(json.dumps({"masses": {}}))
    with pytest.raises(DeltaInputError, match="not a dynamics file"):
        load_dynamics(tmp_path / "bad.json")


def _state(f_des=(0.0, 0.0, 0.0), time_s=0.0, vel=(0.0, 0.0, 0.0)) -> SimpleNamespace:
    """A fixed stand-in of the loop's ``ServoState`` (a live view of a ServoLoop): the same fields."""
    z = np.zeros(3)
    values = dict(
        time_s=time_s,
        alpha_rad=POSE.copy(),
        alpha_dot_radps=np.array([1.0, -1.0, 0.5]),
        alpha_ddot_radps2=np.array([2.0, 0.0, 0.0]),
        handle_pos_m=forward_kinematics(POSE),  # the loop's FK of the encoder angles
        handle_vel_mps=np.array(vel),
        f_des_n=np.array(f_des),
        compensator_torque_nm=z,
        residual_torque_nm=z,
        hand_force_est_n=z,
        hand_force_reading_n=z,
        law_torque_nm=z,
        command_torque_nm=z,
    )
    assert set(values) == {"time_s", *ServoState.FLOATS}
    return SimpleNamespace(**values)


def test_law_feeds_friction_forward_and_switches_off_in_contact():
    law = IdentifiedDynamicsLaw(LumpedDynamics(0.9, 4e-3, 0.05, 0.0), inertia_gain=0.0, friction_gain=1.0)
    tau = law.torque(_state())
    assert np.allclose(tau, 0.05 * np.tanh(np.array([1.0, -1.0, 0.5]) / 0.2))
    assert np.array_equal(law.torque(_state(f_des=(0.0, 0.0, 2.0), time_s=1e-3)), np.zeros(3))


def test_law_estimates_the_handle_acceleration_from_its_velocity():
    law = IdentifiedDynamicsLaw(LumpedDynamics(1.0, 0.0, 0.0, 0.0), inertia_gain=1.0, friction_gain=0.0)
    for k in range(200):  # a steady 1 m/s^2 along +x
        tau = law.torque(_state(time_s=k * 1e-3, vel=(k * 1e-3, 0.0, 0.0)))
    assert np.allclose(tau, jacobian(POSE).T @ np.array([1.0, 0.0, 0.0]), rtol=1e-3)


def test_controller_carries_its_law():
    ctrl = IdentifiedDynamicsController()
    assert isinstance(ctrl.residual_law, IdentifiedDynamicsLaw)
    assert np.array_equal(ctrl.act(np.zeros(24)), np.zeros(3))
    assert "identified" in ctrl.name


def test_law_gravity_correction_is_the_regressor_times_the_delta():
    from delta_gym.model.statics import make_compensator

    delta = (0.002, -0.03, 0.05)
    law = IdentifiedDynamicsLaw(load_dynamics(), inertia_gain=0.0, friction_gain=0.0, gravity_delta=delta)
    tau = law.torque(_state())
    y = make_compensator("analytic").regressor(POSE)
    assert np.allclose(tau, y @ np.array(delta), rtol=1e-12, atol=1e-15)


def test_law_scales_its_dynamic_terms_once_the_hand_is_released():
    dyn = LumpedDynamics(0.0, 0.0, 0.05, 0.0)
    law = IdentifiedDynamicsLaw(dyn, friction_gain=1.0, release_force_n=0.2, release_hold_s=0.01, released_gain=0.25)
    full = np.asarray(law.torque(_state(time_s=0.0)))  # no estimate yet: quiet since t = 0
    assert np.allclose(law.torque(_state(time_s=0.005)), full)  # quiet for less than the hold time
    assert np.allclose(law.torque(_state(time_s=0.02)), 0.25 * full)  # released
    held = _state(time_s=0.021)
    held.hand_force_est_n = np.array([0.0, 0.3, 0.0])  # the hand is back
    assert np.allclose(law.torque(held), full)
    with pytest.raises(DeltaInputError, match="released_gain"):
        IdentifiedDynamicsLaw(dyn, released_gain=1.5)


def test_law_cancels_friction_only_where_the_hand_pushes_along_the_motion():
    """The push gate: per joint, the friction term scales with the estimated hand torque along the
    joint's motion, from 0 (no hand, or a braking hand) to 1 at ``push_torque_nm``."""
    from delta_gym.model.kinematics import jacobian

    dyn = LumpedDynamics(0.0, 0.0, 0.05, 0.0)
    full = np.asarray(IdentifiedDynamicsLaw(dyn, inertia_gain=0.0, friction_gain=1.0).torque(_state()))
    law = IdentifiedDynamicsLaw(dyn, inertia_gain=0.0, friction_gain=1.0, push_torque_nm=0.02)
    assert np.allclose(law.torque(_state()), 0.0)  # no hand on the handle: the friction stays
    qd = np.array([1.0, -1.0, 0.5])  # the stand-in's joint speeds
    tau_hand = np.array([0.04, -0.01, -0.03])  # pushes joint 0 fully, joint 1 half-way, brakes joint 2
    pushing = _state()
    pushing.hand_force_est_n = np.linalg.solve(jacobian(POSE).T, tau_hand)
    assert np.allclose(law.torque(pushing), full * np.array([1.0, 0.5, 0.0]), atol=1e-12)
    assert np.all(np.sign(tau_hand[:2]) == np.sign(qd[:2]))


def test_law_files_round_trip_and_bad_ones_are_refused(tmp_path):
    from delta_gym.firmware.dynamics_law import load_law_file, make_residual_law, write_law_file

    law = {"inertia_gain": 0.4, "friction_gain": 0.5, "gravity_delta": [0.0, -0.01, 0.02]}
    path = write_law_file(tmp_path / "law.json", law, fit={"trials": 1})
    assert load_law_file(path) == {**law, "gravity_delta": (0.0, -0.01, 0.02)}
    assert IdentifiedDynamicsLaw(load_dynamics(), **load_law_file(path)).gravity_delta == (0.0, -0.01, 0.02)
    with pytest.raises(DeltaInputError, match="law file"):
        write_law_file(tmp_path / "bad.json", {"gain": 1.0})
    (tmp_path / "bad.json").write_text('{"law": {"gain": 1.0}}')
    with pytest.raises(DeltaInputError, match="unknown law parameters"):
        load_law_file(tmp_path / "bad.json")
    with pytest.raises(DeltaInputError, match="unknown residual law"):
        make_residual_law("learned")

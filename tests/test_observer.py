"""The virtual force sensor: the closed-form M(alpha) and the observer of the hand's force."""

import numpy as np
import pytest

from delta_gym.device.drive import DriveParams
from delta_gym.device.sim import DeltaSim
from delta_gym.firmware.observer import ForceObserver
from delta_gym.firmware.servo import ServoLoop
from delta_gym.model.dynamics import LumpedDynamics, kinetic_energy_gradient, mass_matrix
from delta_gym.model.kinematics import jacobian

POSE = np.array([0.2, -0.1, 0.3])


def test_mass_matrix_is_symmetric_positive_and_gives_the_kinetic_energy():
    m = mass_matrix(POSE, rotor_inertia_kgm2=1e-3)
    assert np.allclose(m, m.T) and np.linalg.eigvalsh(m).min() > 0
    assert mass_matrix(np.stack([POSE, POSE])).shape == (2, 3, 3)
    # The platform alone moving at the handle's speed: at least m_platform v^2 / 2 of kinetic energy.
    qd = np.array([0.5, -0.3, 0.2])
    v = jacobian(POSE) @ qd
    assert 0.5 * qd @ m @ qd > 0.5 * 0.65 * v @ v


def test_kinetic_energy_gradient_matches_finite_differences_of_t():
    qd = np.array([1.0, -2.0, 0.5])
    grad = kinetic_energy_gradient(POSE, qd)
    h = 1e-5
    fd = [
        (0.5 * qd @ mass_matrix(POSE + h * e) @ qd - 0.5 * qd @ mass_matrix(POSE - h * e) @ qd) / (2 * h)
        for e in np.eye(3)
    ]
    assert np.allclose(grad, fd, rtol=1e-4, atol=1e-9)


def test_observer_tracks_a_known_hand_force_on_the_friction_free_device():
    """A 2 Hz force of up to 2.3 N on a device held by a PD: the observer follows it to about 0.1 N."""
    drive = DriveParams().ideal()
    sim = DeltaSim(drive=drive)
    try:
        sim.reset(POSE)
        from delta_gym.model.statics import make_compensator

        exact = make_compensator("exact")
        servo = ServoLoop(sim, exact)
        state = servo.reset()
        obs = ForceObserver(
            sim.params,
            exact,
            LumpedDynamics(0.0, 0.0, 0.0, 0.0),
            drive.reflected_inertia_kgm2,
            drive.joint_torque_limit_nm,
            drive.joint_resolution_rad,
            sim.dt_s,
        )
        obs.reset(state.alpha_rad)
        peak = np.array([0.5, -1.0, -2.0])
        errors = []
        for k in range(1000):
            force = peak * (0.5 + 0.5 * np.sin(2 * np.pi * 2.0 * k * sim.dt_s))
            servo.set_residual(5.0 * (POSE - state.alpha_rad) - 0.1 * state.alpha_dot_radps)
            applied = state.command_torque_nm.copy()
            sim.apply_handle_force(force)
            servo.tick()
            estimate = obs.update(state.alpha_rad, applied)
            if k > 200:
                errors.append(estimate - force)
        rms = np.sqrt(np.mean(np.square(errors), axis=0))
        assert rms.max() < 0.15, rms
        assert np.abs(np.mean(errors, axis=0)).max() < 0.03
    finally:
        sim.close()


@pytest.mark.parametrize("every", [1, 10])
def test_observer_output_is_zero_at_rest_without_a_force(every):
    from delta_gym.model.statics import make_compensator

    exact = make_compensator("exact")
    obs = ForceObserver(exact.params, exact, LumpedDynamics(0, 0, 0, 0), 0.0, 1.8, 2.6e-4, 1e-3, model_every=every)
    obs.reset(POSE)
    for _ in range(50):
        out = obs.update(POSE, exact.torque(POSE))
    assert np.abs(out).max() < 1e-9


def test_env_puts_the_observer_estimate_in_the_observation():
    """observer=True: 27 values, the last three the estimate, which follows a wall's normal force."""
    from delta_gym.envs.haptic_env import DeltaHapticEnv

    env = DeltaHapticEnv(task="wall", observer=True, compensator="calibrated")
    try:
        obs, _ = env.reset(seed=1)
        assert obs.shape == env.observation_space.shape == (27,)
        assert env.layout.names[-1] == "hand_force_est_n"
        est, true = [], []
        for _ in range(400):
            obs, _, term, trunc, info = env.step(np.zeros(3, dtype=np.float32))
            est.append(env.layout.decode(obs)["hand_force_est_n"][2])
            true.append(-info["felt_force_n"][2])
            if term or trunc:
                break
        assert np.corrcoef(est[50:], true[50:])[0, 1] > 0.8  # measured 0.94 along the wall's normal
    finally:
        env.close()


def test_the_observers_friction_model_takes_a_margin():
    """``observer_friction_scale`` scales the identified Coulomb and viscous friction the estimate assumes;
    a model with more friction than the device reads a moving, released handle as pushed along its motion."""
    from delta_gym.envs.haptic_env import DeltaHapticEnv
    from delta_gym.errors import DeltaInputError
    from delta_gym.model.dynamics import load_dynamics

    ident = load_dynamics()
    env = DeltaHapticEnv(observer=True, observer_friction_scale=0.5)
    try:
        f = env.servo.observer.friction
        assert f.coulomb_nm == pytest.approx(0.5 * ident.coulomb_nm) and f.viscous_nms == 0.5 * ident.viscous_nms
        assert f.platform_mass_kg == ident.platform_mass_kg
    finally:
        env.close()
    for bad in (-0.1, 2.5, float("nan")):
        with pytest.raises(DeltaInputError, match="observer_friction_scale"):
            DeltaHapticEnv(observer=True, observer_friction_scale=bad)


def test_the_observation_can_carry_the_identified_friction():
    """``observe_friction``: the observation ends with the virtual force sensor's friction model
    (Coulomb, viscous, 0), which follows each drawn device under ``observer_per_device`` and the
    identified scale of a deployed one; the field is refused without the virtual force sensor."""
    from delta_gym.envs.haptic_env import DeltaHapticEnv
    from delta_gym.envs.observation import ObservationLayout
    from delta_gym.errors import DeltaInputError
    from delta_gym.model.dynamics import load_dynamics

    ident = load_dynamics()
    ranges = {"motor_coulomb_nm": (0.5, 1.1), "bearing_coulomb_nm": (0.5, 1.1)}
    env = DeltaHapticEnv(observer=True, observer_per_device=True, observe_friction=True, randomize=ranges)
    deployed = DeltaHapticEnv(observer=True, observe_friction=True, observer_friction_scale=0.6)
    try:
        assert env.layout.names[-1] == "friction_model" and env.layout.size == 30
        seen = set()
        for seed in range(3):
            obs, _ = env.reset(seed=seed)
            for _ in range(3):
                field = env.layout.decode(obs)["friction_model"]
                friction = env.servo.observer.friction
                assert field == pytest.approx([friction.coulomb_nm, friction.viscous_nms, 0.0], rel=1e-6)
                obs, *_ = env.step(np.zeros(3, dtype=np.float32))
            seen.add(round(float(field[0]), 6))
        assert len(seen) == 3
        obs, _ = deployed.reset(seed=0)
        assert deployed.layout.decode(obs)["friction_model"][0] == pytest.approx(0.6 * ident.coulomb_nm, rel=1e-6)
    finally:
        env.close()
        deployed.close()
    with pytest.raises(DeltaInputError, match="observe_friction needs observer"):
        DeltaHapticEnv(observe_friction=True)
    with pytest.raises(DeltaInputError, match="observe_friction"):
        DeltaHapticEnv(observer=True, observe_friction=1)
    with pytest.raises(DeltaInputError, match="virtual force sensor"):
        ObservationLayout(1.0, friction=True)


def test_the_observer_is_identified_on_each_drawn_device():
    """``observer_per_device``: the virtual force sensor's Coulomb friction follows the device drawn at
    each reset (the drawn joint friction over the nominal, times the margin); a draw that could take it
    past its bound, or the option without the virtual force sensor, is refused when the env is built."""
    from delta_gym.envs.haptic_env import DeltaHapticEnv
    from delta_gym.envs.randomization import identified_coulomb_scale
    from delta_gym.errors import DeltaInputError
    from delta_gym.model.dynamics import load_dynamics

    ident = load_dynamics()
    nominal = DriveParams()
    ranges = {"motor_coulomb_nm": (0.5, 1.1), "bearing_coulomb_nm": (0.5, 1.1)}
    env = DeltaHapticEnv(observer=True, observer_per_device=True, observer_friction_scale=0.8, randomize=ranges)
    plain = DeltaHapticEnv(observer=True, randomize=ranges)
    try:
        seen = []
        for seed in range(3):
            _, info = env.reset(seed=seed)
            plain.reset(seed=seed)
            d = info["dynamics"]
            drawn = nominal.replace(motor_coulomb_nm=d["motor_coulomb_nm"] * nominal.motor_coulomb_nm).replace(
                bearing_coulomb_nm=d["bearing_coulomb_nm"] * nominal.bearing_coulomb_nm
            )
            scale = identified_coulomb_scale(drawn, nominal)
            assert 0.5 <= scale <= 1.1 and scale == pytest.approx(identified_coulomb_scale(env.sim.drive, nominal))
            f = env.servo.observer.friction
            assert f.coulomb_nm == pytest.approx(0.8 * scale * ident.coulomb_nm, rel=1e-12)
            assert plain.servo.observer.friction.coulomb_nm == ident.coulomb_nm  # off: the shipped model
            seen.append(scale)
        assert len(set(seen)) == 3
    finally:
        env.close()
        plain.close()
    with pytest.raises(DeltaInputError, match="observer_per_device"):
        DeltaHapticEnv(observer=True, observer_per_device="yes")
    with pytest.raises(DeltaInputError, match="observer_per_device needs observer"):
        DeltaHapticEnv(observer_per_device=True, randomize=ranges)
    too_much = {"motor_coulomb_nm": (1.0, 1.9), "bearing_coulomb_nm": (1.0, 1.9)}
    with pytest.raises(DeltaInputError, match="largest Coulomb friction"):
        DeltaHapticEnv(observer=True, observer_per_device=True, observer_friction_scale=1.1, randomize=too_much)
    DeltaHapticEnv(observer=True, observer_per_device=True, randomize=too_much).close()  # 1.9 is within it
    with pytest.raises(DeltaInputError, match="largest Coulomb friction"):  # 2.5 is not, whatever the margin
        DeltaHapticEnv(
            observer=True,
            observer_per_device=True,
            observer_friction_scale=0.5,
            randomize={"motor_coulomb_nm": (1.0, 2.5), "bearing_coulomb_nm": (1.0, 2.5)},
        )

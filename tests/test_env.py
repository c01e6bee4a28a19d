"""The Gymnasium environments: API conformance, determinism, the zero-residual baseline, resets,
spaces and errors, rates, rendering, pickling and vectorisation, info, termination, randomisation."""

import os
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.utils.passive_env_checker import env_render_passive_checker

import delta_gym
from delta_gym.device.bullet import pb
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.envs.observation import ObservationLayout
from delta_gym.envs.randomization import RANDOMIZATION
from delta_gym.envs.registration import ENV_IDS, MAX_EPISODE_STEPS
from delta_gym.errors import DeltaInputError
from delta_gym.model.statics import GravityCompensator

INFO_KEYS = (
    "felt_force_n",
    "f_des_n",
    "force_error_n",
    "compensator_torque_nm",
    "total_torque_nm",
    "torque_limit_hit",
)
# The observation layout, by name (the same slices with and without the force sensor).
_SLICES = ObservationLayout(1.0, force_sensor=True).slices
ALPHA, POS, VEL, TAU, F_DES, LAST_ACTION, HAND = (
    _SLICES[name]
    for name in (
        "alpha_rad",
        "handle_pos_m",
        "handle_vel_mps",
        "compensator_torque_nm",
        "f_des_n",
        "last_action",
        "hand_force_n",
    )
)


def _make(env_id: str, **kwargs) -> gym.Env:
    return gym.make(f"delta_gym:{env_id}", **kwargs)


def _check_env_warnings(env_id: str) -> list[str]:
    env = _make(env_id)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            # With its defaults: the render check makes every render mode this instance offers
            # ("human" only where there is a display).
            check_env(env.unwrapped)
    finally:
        env.close()
    return [str(w.message) for w in caught]


# -- API conformance ----------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_check_env_passes(env_id):
    """check_env passes; the only warnings it gives are about the unbounded observation Box."""
    messages = _check_env_warnings(env_id)
    other = [m for m in messages if "infinity" not in m]
    assert other == []


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_check_env_gives_no_warnings(env_id):
    assert _check_env_warnings(env_id) == []


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_sb3_check_env_passes_with_defaults(env_id):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = _make(env_id)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            sb3_checker.check_env(env.unwrapped)
        assert [str(w.message) for w in caught] == []
    finally:
        env.close()


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_prefixed_ids_are_registered_too(env_id):
    """rl-zoo3 looks --env up in the registry: "delta_gym:<id>" is a key, with the same spec."""
    prefixed = gym.registry[f"delta_gym:{env_id}"]
    assert prefixed.entry_point == gym.registry[env_id].entry_point and prefixed.kwargs == gym.registry[env_id].kwargs
    env = gym.make(f"delta_gym:{env_id}")
    try:
        assert env.spec.id == env_id and env.spec.max_episode_steps is None  # gym.make strips the prefix
    finally:
        env.close()


def test_render_passes_the_passive_checker():
    env = DeltaHapticEnv(render_mode="rgb_array")
    try:
        env.reset(seed=0)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            env_render_passive_checker(env)
        assert [str(w.message) for w in caught] == []
    finally:
        env.close()


def _run_fresh(code: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env, cwd=os.getcwd()
    )


def test_gym_make_in_a_fresh_interpreter():
    """The "delta_gym:" prefix imports the package: no explicit import needed."""
    code = (
        "import gymnasium as gym\n"
        "env = gym.make('delta_gym:DeltaHaptic-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "obs, r, term, trunc, info = env.step(env.action_space.sample())\n"
        "print('RESULT', obs.shape, env.spec.max_episode_steps, env.unwrapped.max_episode_steps)\n"
    )
    proc = _run_fresh(code)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"RESULT (24,) None {MAX_EPISODE_STEPS}" in proc.stdout


def test_human_render_mode_without_display_runs_headless_instead_of_exiting():
    code = (
        "import gymnasium as gym\n"
        "env = gym.make('delta_gym:DeltaHaptic-v0', render_mode='human')\n"
        "env.reset(seed=0)\n"
        "env.step(env.action_space.sample())\n"
        "print('RESULT', env.render(), env.unwrapped.metadata['render_modes'])\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    proc = _run_fresh(code, env)
    assert proc.returncode == 0, proc.stdout[-500:]
    assert "RESULT None ['rgb_array', 'human']" in proc.stdout
    assert "needs a display" in proc.stderr


# -- determinism ---------------------------------------------------------------------------------------
def _rollout(env: gym.Env, seed: int, actions: np.ndarray):
    obs, info0 = env.reset(seed=seed)
    observations, rewards, infos = [obs], [], [info0]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        observations.append(obs)
        rewards.append(r)
        infos.append(info)
        if term or trunc:
            break
    return observations, rewards, infos


def _assert_identical(a, b):
    (oa, ra, ia), (ob, rb, ib) = a, b
    assert len(oa) == len(ob)
    for x, y in zip(oa, ob, strict=True):
        assert np.array_equal(x, y)
    assert ra == rb
    for x, y in zip(ia, ib, strict=True):
        assert x.keys() == y.keys()
        for k in x:
            if isinstance(x[k], dict):
                assert x[k] == y[k], k
            else:
                assert np.array_equal(x[k], y[k]), k


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_same_seed_same_actions_identical_rollouts(env_id):
    actions = np.random.default_rng(123).uniform(-0.3, 0.3, size=(25, 3)).astype(np.float32)
    env = _make(env_id)
    other = None
    try:
        first = _rollout(env, 7, actions)
        assert len(first[1]) == len(actions)  # no early termination: the comparison covers 25 steps
        _rollout(env, 1, actions[::-1])
        _rollout(env, 2, -actions)
        _assert_identical(first, _rollout(env, 7, actions))
        other = _make(env_id)
        _rollout(other, 3, actions)
        _assert_identical(first, _rollout(other, 7, actions))
        _assert_identical(first, _rollout(env, 7, actions))  # and the first env after the second ran
    finally:
        env.close()
        if other is not None:
            other.close()


def test_different_seeds_differ():
    env = _make("DeltaHaptic-v0")
    try:
        a, _ = env.reset(seed=0)
        b, _ = env.reset(seed=1)
        assert not np.array_equal(a, b)
    finally:
        env.close()


# -- the zero residual is the analytic baseline -------------------------------------------------------
@pytest.mark.parametrize("env_id", ["DeltaHaptic-v0", "DeltaHapticWall-v0"])
def test_zero_residual_is_the_compensator(env_id):
    env = _make(env_id)
    try:
        base = env.unwrapped
        analytic = GravityCompensator()
        obs, _ = env.reset(seed=0)
        contact = False
        for _ in range(80):
            obs, _, term, trunc, info = env.step(np.zeros(3, dtype=np.float32))
            assert not (term or trunc)
            tau = info["compensator_torque_nm"]
            assert np.array_equal(info["total_torque_nm"], tau)
            assert np.array_equal(info["residual_torque_nm"], np.zeros(3))
            # The compensator is eq. 19 on the encoder angles and F_des the controller had.
            alpha = base.sim.encoder_alpha_rad()
            assert np.array_equal(tau, analytic.torque(alpha, info["f_des_n"]))
            # The observation carries exactly those, rounded to float32 ...
            assert np.array_equal(obs[ALPHA], alpha.astype(np.float32))
            assert np.array_equal(obs[TAU], tau.astype(np.float32))
            assert np.array_equal(obs[F_DES], info["f_des_n"].astype(np.float32))
            assert np.array_equal(obs[LAST_ACTION], np.zeros(3, dtype=np.float32))
            # ... so the torque is recomputable from the observation alone (to float32 rounding).
            recomputed = analytic.torque(obs[ALPHA].astype(float), obs[F_DES].astype(float))
            assert np.abs(recomputed - tau).max() < 1e-4
            contact |= bool(info["f_des_n"].any())
        if env_id == "DeltaHapticWall-v0":
            assert contact, "the wall check needs a step with F_des != 0"
    finally:
        env.close()


def test_observation_position_and_velocity_layout():
    """pos is the FK of the encoder angles (close to the true handle), vel its derivative estimate."""
    env = _make("DeltaHaptic-v0")
    try:
        obs, _ = env.reset(seed=0)
        positions, velocities = [], []
        for _ in range(60):
            obs, _, _, _, info = env.step(np.zeros(3, dtype=np.float32))
            assert np.abs(obs[POS] - info["handle_pos_m"]).max() < 1e-3
            positions.append(obs[POS].astype(float))
            velocities.append(obs[VEL].astype(float))
        dt = 1.0 / env.unwrapped.control_hz
        numeric = (np.array(positions[-1]) - np.array(positions[-11])) / (10 * dt)
        mean_vel = np.mean(velocities[-10:], axis=0)
        assert np.abs(numeric).max() > 0.01  # the hand is moving: the comparison means something
        assert np.abs(numeric - mean_vel).max() < 2e-3 + 0.2 * np.abs(numeric).max()
    finally:
        env.close()


# -- reset keeps the PyBullet world -----------------------------------------------------------------
def test_reset_does_not_reload_the_urdf():
    env = DeltaHapticEnv(task="wall", render_mode="rgb_array", render_size=(64, 48))
    try:
        env.reset(seed=0)
        env.render()  # adds the hand and wall visuals once
        cid, body = env.sim.client_id, env.sim.body_id
        n_bodies = pb.getNumBodies(physicsClientId=cid)
        n_constraints = pb.getNumConstraints(physicsClientId=cid)
        for seed in range(20):
            env.reset(seed=seed)
            env.step(np.zeros(3, dtype=np.float32))
            if seed % 5 == 0:
                env.render()
            assert env.sim.client_id == cid and env.sim.body_id == body
        assert pb.getNumBodies(physicsClientId=cid) == n_bodies
        assert pb.getNumConstraints(physicsClientId=cid) == n_constraints
    finally:
        env.close()


# -- spaces and errors ----------------------------------------------------------------------------------
def test_observations_are_float32_in_the_space():
    env = _make("DeltaHapticWall-v0")
    try:
        obs, _ = env.reset(seed=1)
        assert obs.dtype == np.float32 and obs.shape == (24,)
        assert env.observation_space.contains(obs)
        for _ in range(10):
            obs, reward, *_ = env.step(env.action_space.sample())
            assert obs.dtype == np.float32 and env.observation_space.contains(obs)
            assert isinstance(reward, float)
    finally:
        env.close()


def test_force_sensor_adds_the_hand_force():
    env = DeltaHapticEnv(force_sensor=True)
    try:
        obs, _ = env.reset(seed=0)
        assert obs.shape == (27,) and env.observation_space.shape == (27,)
        obs, *_, info = env.step(np.zeros(3))
        # the measured hand force is the force on the handle: minus the felt force
        assert np.array_equal(obs[HAND], (-info["felt_force_n"]).astype(np.float32))
    finally:
        env.close()


def test_actions_are_clipped_and_bad_actions_raise():
    env = DeltaHapticEnv(residual_limit_nm=0.5)
    try:
        with pytest.raises(DeltaInputError):
            env.step(np.zeros(3))  # before reset
        env.reset(seed=0)
        obs, *_, info = env.step(np.array([3.0, -3.0, 0.5]))
        assert np.array_equal(info["residual_torque_nm"], [0.5, -0.5, 0.25])
        assert np.array_equal(obs[LAST_ACTION], np.array([1.0, -1.0, 0.5], dtype=np.float32))
        assert np.allclose(info["total_torque_nm"] - info["compensator_torque_nm"], [0.5, -0.5, 0.25], atol=1e-15)
        for bad in ([np.nan, 0.0, 0.0], [0.0, np.inf, 0.0], [0.0, 0.0], np.zeros(4)):
            with pytest.raises(DeltaInputError) as err:
                env.step(np.array(bad))
            assert isinstance(err.value, ValueError)
    finally:
        env.close()


def test_step_before_reset_raises_through_gym_make():
    env = _make("DeltaHaptic-v0")
    try:
        with pytest.raises(gym.error.ResetNeeded):  # the OrderEnforcing wrapper
            env.step(np.zeros(3, dtype=np.float32))
        with pytest.raises(DeltaInputError):  # and the env itself
            env.unwrapped.step(np.zeros(3, dtype=np.float32))
    finally:
        env.close()


# -- rates ----------------------------------------------------------------------------------------------
def test_physics_and_control_rates():
    env = DeltaHapticEnv(physics_hz=1000, control_hz=100)
    try:
        assert env.n_substeps == 10
        assert env.metadata["render_fps"] == 100
    finally:
        env.close()
    env = DeltaHapticEnv(physics_hz=2000, control_hz=50)
    try:
        assert env.n_substeps == 40 and env.metadata["render_fps"] == 50
        env.reset(seed=0)
        *_, info = env.step(np.zeros(3))
        assert info["time_s"] == pytest.approx(1 / 50, abs=1e-9)
        *_, info = env.step(np.zeros(3))
        assert info["time_s"] == pytest.approx(2 / 50, abs=1e-9)
    finally:
        env.close()
    assert DeltaHapticEnv.metadata["render_fps"] == 100  # the class attribute is not mutated
    for physics_hz, control_hz in ((1000, 300), (50, 100), (-1000, 100), (-1000, -100), (1000, 0.3)):
        with pytest.raises(DeltaInputError):
            DeltaHapticEnv(physics_hz=physics_hz, control_hz=control_hz)


def test_zero_control_rate_raises_input_error():
    with pytest.raises(DeltaInputError):
        DeltaHapticEnv(physics_hz=1000, control_hz=0)


def test_registered_ids():
    assert set(ENV_IDS) == {
        "DeltaHaptic-v0",
        "DeltaHapticWall-v0",
        "DeltaHapticHold-v0",
        "DeltaHapticRandomized-v0",
        "DeltaHapticMix-v0",
    }
    assert set(ENV_IDS) <= set(delta_gym.ENV_IDS)
    for env_id in ENV_IDS:
        assert gym.spec(env_id).max_episode_steps is None  # the env truncates itself (episode_s * control_hz)


# -- rendering -------------------------------------------------------------------------------------------
def test_rgb_array_render_shows_the_device():
    env = _make("DeltaHaptic-v0", render_mode="rgb_array")
    try:
        env.reset(seed=0)
        img = env.render()
        w, h = env.unwrapped.render_size
        assert isinstance(img, np.ndarray) and img.shape == (h, w, 3) and img.dtype == np.uint8
        assert img.min() != img.max()
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 20  # shaded links, not a flat background
        for _ in range(20):
            env.step(np.zeros(3, dtype=np.float32))
        assert env.render().shape == (h, w, 3)
    finally:
        env.close()


def test_render_without_render_mode_warns_and_returns_none():
    env = DeltaHapticEnv()
    try:
        env.reset(seed=0)
        with pytest.warns(UserWarning, match="render_mode"):
            assert env.render() is None
    finally:
        env.close()
    with pytest.raises(DeltaInputError):
        DeltaHapticEnv(render_mode="ansi")


# -- pickling and vectorisation ------------------------------------------------------------------------
def test_pickle_round_trip_gives_a_working_env():
    env = DeltaHapticEnv(task="hold", episode_s=1.0, residual_limit_nm=0.3)
    clone = None
    try:
        clone = pickle.loads(pickle.dumps(env))
        assert clone.sim.client_id != env.sim.client_id  # its own physics client
        assert clone.task.name == "hold" and clone.episode_s == 1.0 and clone.residual_limit_nm == 0.3
        actions = np.full((5, 3), 0.2)
        _assert_identical(_rollout(env, 4, actions), _rollout(clone, 4, actions))
    finally:
        env.close()
        if clone is not None:
            clone.close()


def test_subproc_vec_env():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env("delta_gym:DeltaHaptic-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    try:
        obs = venv.reset()
        assert obs.shape == (2, 24) and obs.dtype == np.float32
        assert not np.array_equal(obs[0], obs[1])  # seeds 0 and 1
        for _ in range(3):
            obs, rewards, dones, infos = venv.step(np.zeros((2, 3), dtype=np.float32))
        assert obs.shape == (2, 24) and rewards.shape == (2,) and np.all(rewards <= 0)
        assert not dones.any() and all("felt_force_n" in i for i in infos)
    finally:
        venv.close()


# -- info ---------------------------------------------------------------------------------------------------
def test_info_keys_every_step():
    env = _make("DeltaHapticWall-v0")
    try:
        env.reset(seed=0)
        for _ in range(15):
            *_, info = env.step(env.action_space.sample())
            for k in INFO_KEYS:
                assert k in info, k
            for k in INFO_KEYS[:-1]:
                assert np.shape(info[k]) == (3,) and np.isfinite(info[k]).all(), k
            assert isinstance(info["torque_limit_hit"], bool)
            assert np.array_equal(info["force_error_n"], info["felt_force_n"] - info["f_des_n"])
    finally:
        env.close()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_wall_is_touched(seed):
    env = _make("DeltaHapticWall-v0")
    try:
        env.reset(seed=seed)
        for _ in range(MAX_EPISODE_STEPS):
            _, _, term, trunc, info = env.step(np.zeros(3, dtype=np.float32))
            assert not term
            if info["f_des_n"].any():
                break
        assert info["f_des_n"].any(), "no contact with the wall within the episode"
        # a floor with normal +Z pushes up
        assert info["f_des_n"][2] > 0 and np.all(info["f_des_n"][:2] == 0)
    finally:
        env.close()


def test_free_space_has_no_desired_force():
    env = _make("DeltaHaptic-v0")
    try:
        env.reset(seed=0)
        for _ in range(20):
            *_, info = env.step(np.zeros(3, dtype=np.float32))
            assert not info["f_des_n"].any()
    finally:
        env.close()


# -- termination and truncation ---------------------------------------------------------------------------
def test_huge_residual_terminates_with_failure():
    env = _make("DeltaHaptic-v0", residual_limit_nm=5.0)
    try:
        env.reset(seed=0)
        steps = 0
        for _ in range(MAX_EPISODE_STEPS):
            obs, reward, term, trunc, info = env.step(np.ones(3, dtype=np.float32))
            steps += 1
            if term or trunc:
                break
        assert term and not trunc
        assert steps < MAX_EPISODE_STEPS
        assert isinstance(info.get("failure"), str) and info["failure"]
        assert reward < -env.unwrapped.reward.failure_penalty
        assert np.isfinite(obs).all() and env.observation_space.contains(obs)
    finally:
        env.close()


def test_time_limit_truncates():
    env = _make("DeltaHapticHold-v0")
    try:
        env.reset(seed=0)
        steps = 0
        for _ in range(MAX_EPISODE_STEPS + 1):
            _, _, term, trunc, info = env.step(np.zeros(3, dtype=np.float32))
            steps += 1
            assert not term, info.get("failure")
            if trunc:
                break
        assert trunc and steps == MAX_EPISODE_STEPS and "failure" not in info
        assert info["time_s"] == pytest.approx(env.unwrapped.episode_s, abs=1e-6)
    finally:
        env.close()


@pytest.mark.parametrize(("control_hz", "episode_s", "steps"), [(50.0, 8.0, 400), (100.0, 8.0, 800), (100.0, 0.5, 50)])
def test_episode_length_follows_episode_s_and_control_hz(control_hz, episode_s, steps):
    """D2: no fixed 400-step limit; the episode lasts episode_s at any control rate."""
    env = _make("DeltaHapticHold-v0", control_hz=control_hz, episode_s=episode_s)
    try:
        assert env.unwrapped.max_episode_steps == steps
        env.reset(seed=0)
        n = 0
        trunc = False
        while not trunc:
            _, _, term, trunc, info = env.step(np.zeros(3, dtype=np.float32))
            n += 1
            assert not term and n <= steps
        assert n == steps and info["time_s"] == pytest.approx(episode_s, abs=1e-6)
    finally:
        env.close()


# -- domain randomisation -----------------------------------------------------------------------------------
def test_randomized_dynamics():
    env = _make("DeltaHapticRandomized-v0")
    try:
        base = env.unwrapped
        nominal = base.nominal_drive
        draws, truths = {}, {}
        for seed in (0, 1, 0):
            _, info = env.reset(seed=seed)
            dyn = info["dynamics"]
            assert dyn.keys() == RANDOMIZATION.keys()
            for k, (lo, hi) in RANDOMIZATION.items():
                assert lo <= dyn[k] <= hi, k
                if hasattr(nominal, k):  # the drive got the draw, relative to the nominal drive
                    assert getattr(base.sim.drive, k) == getattr(nominal, k) * dyn[k], k
            truth = base.sim.gravity_torque_truth(np.array([0.3, 0.4, 0.5]))
            if seed in draws:
                assert dyn == draws[seed]
                assert np.array_equal(truth, truths[seed])
            draws[seed], truths[seed] = dyn, truth
        assert all(draws[0][k] != draws[1][k] for k in RANDOMIZATION)
        assert not np.array_equal(truths[0], truths[1])  # the masses changed too
    finally:
        env.close()


def test_randomize_some_ranges_only():
    ranges = {"bearing_coulomb_nm": [0.7, 0.8], "motor_coulomb_nm": (0.6, 0.65)}
    env = _make("DeltaHaptic-v0", randomize=ranges)
    nominal_env = _make("DeltaHaptic-v0")
    try:
        base = env.unwrapped
        nominal = base.nominal_drive
        q = np.array([0.3, 0.4, 0.5])
        nominal_env.reset(seed=0)
        seen = []
        for seed in (0, 1, 0):
            _, info = env.reset(seed=seed)
            dyn = info["dynamics"]
            assert list(dyn) == ["motor_coulomb_nm", "bearing_coulomb_nm"]  # RANDOMIZATION's order
            assert 0.6 <= dyn["motor_coulomb_nm"] <= 0.65 and 0.7 <= dyn["bearing_coulomb_nm"] <= 0.8
            drive = base.sim.drive
            assert drive.motor_coulomb_nm == nominal.motor_coulomb_nm * dyn["motor_coulomb_nm"]
            assert (
                drive.replace(motor_coulomb_nm=nominal.motor_coulomb_nm, bearing_coulomb_nm=nominal.bearing_coulomb_nm)
                == nominal
            )
            # the masses stay nominal: the gravity the device feels is the nominal device's
            assert np.array_equal(base.sim.gravity_torque_truth(q), nominal_env.unwrapped.sim.gravity_torque_truth(q))
            seen.append(dyn)
        assert seen[0] == seen[2] != seen[1]
    finally:
        env.close()
        nominal_env.close()


@pytest.mark.parametrize(
    "bad",
    [
        "yes",
        1,
        {"friction": (0.5, 1.0)},
        {"motor_coulomb_nm": (1.0, 0.7)},
        {"motor_coulomb_nm": (0.0, 1.0)},
        {"motor_coulomb_nm": 0.7},
        {},
        {"motor_coulomb_nm": "12"},
        {"motor_coulomb_nm": (True, True)},
        {"motor_coulomb_nm": ("0.7", "1")},
        {"motor_coulomb_nm": (0.7, 1.0, 1.2)},
        {"rotor_inertia_kgm2": (0.5, 1e9)},
    ],
)
def test_randomize_refuses_bad_ranges(bad):
    with pytest.raises(DeltaInputError, match="randomize"):
        DeltaHapticEnv(randomize=bad)


def test_nominal_env_has_no_dynamics_draws():
    env = _make("DeltaHaptic-v0")
    try:
        _, info = env.reset(seed=0)
        assert "dynamics" not in info
        assert env.unwrapped.sim.drive == env.unwrapped.nominal_drive
    finally:
        env.close()


# -- the mixed training world --------------------------------------------------------------------------
def test_mix_env_lets_go_and_changes_operators():
    """DeltaHapticMix-v0 draws operators and releases; after a release the hand applies no force and
    the step's cost is the handle's speed."""
    from delta_gym.operator.tasks import MixTask

    task = MixTask(weights={"free": 1.0}, let_go_probability=1.0, let_go_s=(0.3, 0.3))
    env = DeltaHapticEnv(task=task, episode_s=1.0)
    try:
        _, _ = env.reset(seed=3)
        drawn = env.hand.params
        released = []
        for _ in range(60):
            _, reward, term, _, info = env.step(np.zeros(3, dtype=np.float32))
            released.append(info["released"])
            if info["released"]:
                assert np.array_equal(info["felt_force_n"], np.zeros(3))
                speed = np.linalg.norm(info["handle_vel_mps"])
                assert reward <= 0.0 and (speed > 0 or reward == pytest.approx(-0.0))
            assert not term
        assert not released[0] and released[-1] and released.index(True) in (29, 30)
        env.reset(seed=4)
        assert env.hand.params != drawn  # another operator
    finally:
        env.close()


def test_release_speed_scale_sets_the_cost_of_a_moving_released_handle():
    """After a let-go the step's cost is (speed / release_speed_scale_mps)^2: a quarter of the scale
    costs 16 times as much, on the same episode (the cap lifted)."""
    from delta_gym.operator.tasks import MixTask

    costs = {}
    for scale in (0.02, 0.005):
        task = MixTask(weights={"free": 1.0}, let_go_probability=1.0, let_go_s=(0.2, 0.2))
        env = DeltaHapticEnv(
            task=task, episode_s=0.6, release_speed_scale_mps=scale, action_penalty=0.0, max_step_cost=1e9
        )
        try:
            env.reset(seed=3)
            out = []
            for _ in range(40):
                _, reward, _, _, info = env.step(np.zeros(3, dtype=np.float32))
                if info["released"]:
                    out.append(-reward)
            costs[scale] = np.array(out[2:])  # whole control steps after the release
        finally:
            env.close()
    assert (costs[0.02] > 1e-6).all()  # the released handle coasts on
    assert np.allclose(costs[0.005], 16.0 * costs[0.02], rtol=1e-9)


def test_release_speed_scale_must_be_positive():
    with pytest.raises(DeltaInputError, match="release_speed_scale_mps"):
        DeltaHapticEnv(release_speed_scale_mps=0.0)


def test_mix_env_is_registered_and_passes_check_env():
    env = _make("DeltaHapticMix-v0")
    try:
        check_env(env.unwrapped, skip_render_check=True)
        assert env.unwrapped.randomize and env.unwrapped.task.name == "mix"
    finally:
        env.close()

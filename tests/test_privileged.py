"""Privileged learning: the Dict observation, the asymmetric SAC policy, its training and its loader."""

import importlib.util
import json
import pickle

import numpy as np
import pytest
from gymnasium import spaces

from delta_gym.bench.compensation import run_episode
from delta_gym.control import ResidualPolicyController
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.envs.privileged import DEVICE_KEY, PRIVILEGED_FIELDS, PRIVILEGED_KEY, PrivilegedObservation

pytest.importorskip("stable_baselines3")

from delta_gym.training.asymmetric import AsymmetricSACPolicy  # noqa: E402
from delta_gym.training.train import load_hyperparams, train  # noqa: E402

QUICK = {"eval_freq": 10**9, "checkpoint_freq": 10**9, "progress": False, "n_envs": 1}
SMALL = {"buffer_size": 2000, "batch_size": 64, "learning_starts": 100}
ENV_KW = {"observer": True, "episode_s": 1.0}


@pytest.fixture()
def wrapped():
    env = PrivilegedObservation(DeltaHapticEnv(**ENV_KW))
    yield env
    env.close()


def test_spaces_and_fields(wrapped):
    space = wrapped.observation_space
    assert isinstance(space, spaces.Dict) and set(space.spaces) == {DEVICE_KEY, PRIVILEGED_KEY}
    base = wrapped.unwrapped
    assert space[DEVICE_KEY] == base.observation_space and space[DEVICE_KEY].shape == (27,)  # + observer
    assert space[PRIVILEGED_KEY].shape == (3 * len(PRIVILEGED_FIELDS),)
    obs, _ = wrapped.reset(seed=3)
    assert space.contains(obs)
    p = wrapped.decode(obs[PRIVILEGED_KEY])
    assert np.array_equal(p["hand_force_n"], np.zeros(3)) and p["operator"][0] == 1.0
    assert np.isclose(p["operator"][1], base.hand.params.mass_kg, rtol=1e-6)
    for _ in range(5):
        obs, _, _, _, info = wrapped.step(np.array([0.1, -0.1, 0.0], dtype=np.float32))
    assert space.contains(obs)
    p = wrapped.decode(obs[PRIVILEGED_KEY])
    # the true hand force is minus the felt force; the device part is the env's own observation
    assert np.allclose(p["hand_force_n"], -info["felt_force_n"], atol=1e-5)
    assert np.allclose(p["handle_vel_true_mps"], info["handle_vel_mps"], atol=1e-6)
    assert np.allclose(p["target_offset_m"], info["intended_pos_m"] - info["handle_pos_m"], atol=1e-6)
    assert np.allclose(p["world_force_n"], info["f_des_n"], atol=1e-5)
    dev = base.layout.decode(obs[DEVICE_KEY])
    assert np.allclose(dev["last_action"], [0.1, -0.1, 0.0], atol=1e-6)
    assert "hand_force_n" not in dev and "hand_force_est_n" in dev  # no force sensor, the observer's estimate


def test_released_handle_is_flagged():
    env = PrivilegedObservation(DeltaHapticEnv(task="hold", operator=False, episode_s=1.0, observer=True))
    try:
        obs, _ = env.reset(seed=0)
        obs, *_ = env.step(np.zeros(3, dtype=np.float32))
        p = env.decode(obs[PRIVILEGED_KEY])
        assert p["operator"][0] == 0.0 and np.array_equal(p["hand_force_n"], np.zeros(3))
    finally:
        env.close()


def _model(seed=0):
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: PrivilegedObservation(DeltaHapticEnv(**ENV_KW))])
    return SAC(AsymmetricSACPolicy, venv, seed=seed, device="cpu", buffer_size=500, batch_size=32)


def test_actor_reads_only_the_device_key():
    import torch

    model = _model()
    policy = model.policy
    assert not policy.share_features_extractor
    assert policy.actor.features_extractor is not policy.critic.features_extractor
    env = model.get_env()
    obs = env.reset()
    other = {DEVICE_KEY: obs[DEVICE_KEY], PRIVILEGED_KEY: obs[PRIVILEGED_KEY] + 50.0}
    a1, _ = model.predict(obs, deterministic=True)
    a2, _ = model.predict(other, deterministic=True)
    assert np.array_equal(a1, a2)  # the privileged part does not change the action
    changed = {DEVICE_KEY: obs[DEVICE_KEY] + 0.5, PRIVILEGED_KEY: obs[PRIVILEGED_KEY]}
    assert not np.array_equal(a1, model.predict(changed, deterministic=True)[0])
    # ... but it changes the critics' values
    with torch.no_grad():
        t1, _ = policy.obs_to_tensor(obs)
        t2, _ = policy.obs_to_tensor(other)
        act = torch.as_tensor(a1)
        q1, q2 = policy.critic(t1, act)[0], policy.critic(t2, act)[0]
    assert not torch.allclose(q1, q2)
    model.get_env().close()


def test_save_load_roundtrip(tmp_path):
    from stable_baselines3 import SAC

    model = _model(seed=1)
    model.save(tmp_path / "m.zip")
    back = SAC.load(tmp_path / "m.zip", device="cpu")
    assert isinstance(back.policy, AsymmetricSACPolicy) and not back.policy.share_features_extractor
    obs = model.get_env().reset()
    assert np.array_equal(model.predict(obs, deterministic=True)[0], back.predict(obs, deterministic=True)[0])
    model.get_env().close()


def test_recipe_trains_and_the_loader_feeds_the_flat_device_observation(tmp_path):
    hp = load_hyperparams("sac", "DeltaHapticMix-v0", _recipe())
    assert hp["env_wrapper"].endswith("PrivilegedObservation")
    assert hp["env_kwargs"]["observer"] and hp["env_kwargs"]["hand_gate"]
    out = train(
        "DeltaHaptic-v0",
        "sac",
        timesteps=300,
        seed=0,
        out=tmp_path,
        overrides={**SMALL, "env_kwargs": ENV_KW, "callback": [_zero_init()]},
        hyperparams=_recipe(),
        **QUICK,
    )
    meta = json.loads((out / "policy.json").read_text())
    assert meta["observation"] == "asymmetric" and meta["env_kwargs"]["observer"] is True
    ctrl = ResidualPolicyController.load(out)
    assert ctrl.observation == "asymmetric" and ctrl.obs_mean.shape == (27,)
    assert ctrl.name == "analytic+SAC residual (sensorless, asymmetric critic)"
    assert ctrl.env_kwargs == {"observer": True}
    assert ctrl.model.policy.actor.mu.weight.abs().max() > 0  # trained past the zero init
    with (out / "vecnormalize.pkl").open("rb") as fh:
        vn = pickle.load(fh)
    assert set(vn.obs_rms) == {DEVICE_KEY, PRIVILEGED_KEY}  # both keys normalised
    env = DeltaHapticEnv(**ENV_KW)
    wrapped = PrivilegedObservation(DeltaHapticEnv(**ENV_KW))
    try:
        flat, _ = env.reset(seed=7)
        full, _ = wrapped.reset(seed=7)
        assert np.array_equal(flat, full[DEVICE_KEY])
        # the controller on the flat observation acts as the model on the normalised Dict
        expected, _ = ctrl.model.predict(vn.normalize_obs(full), deterministic=True)
        assert np.allclose(ctrl.act(flat), expected, atol=1e-6)
        r = run_episode(env, ctrl, seed=11, steps=5)
        assert r["failed"] is None and np.isfinite(r["total_torque_nm"]).all()
        # it leaves the simulator: the exported actor (numpy, no torch) acts as the policy
        from delta_gym.control.export import export_controller
        from delta_gym.firmware import load_controller

        export_controller(ctrl, tmp_path / "exported")
        fw = load_controller(tmp_path / "exported")
        assert fw.kind == "network" and fw.observation_size == 27
        for _ in range(20):
            flat, *_ = env.step(ctrl.act(flat))
            assert np.allclose(fw.act(flat), ctrl.act(flat) * fw.residual_limit_nm, atol=1e-5)
    finally:
        env.close()
        wrapped.close()


def test_a_frame_stacked_asymmetric_policy_trains_and_leaves_the_simulator_with_its_history(tmp_path):
    from delta_gym.control.export import export_controller
    from delta_gym.firmware import load_controller

    out = train(
        "DeltaHaptic-v0",
        "sac",
        timesteps=300,
        seed=0,
        out=tmp_path / "run",
        overrides={**SMALL, "env_kwargs": ENV_KW, "callback": [_zero_init()], "frame_stack": 3},
        hyperparams=_recipe(),
        **QUICK,
    )
    ctrl = ResidualPolicyController.load(out)
    assert ctrl.frame_stack == 3 and ctrl.obs_mean.shape == (3 * 27,)
    assert ctrl.model.policy.actor.mu.weight.abs().max() > 0
    export_controller(ctrl, tmp_path / "exported")
    fw = load_controller(tmp_path / "exported")
    assert fw.frame_stack == 3 and fw.observation_size == 27
    runtimes = [fw]
    if importlib.util.find_spec("onnxruntime") is not None:
        runtimes.append(load_controller(tmp_path / "exported", "onnxruntime"))
    env = DeltaHapticEnv(**ENV_KW)
    try:
        flat, _ = env.reset(seed=7)
        for c in (ctrl, *runtimes):
            c.reset()
        actions = []
        for _ in range(20):
            action = ctrl.act(flat)
            for runtime in runtimes:
                assert np.allclose(runtime.act(flat), action * fw.residual_limit_nm, atol=1e-5), runtime.backend
            actions.append(action)
            flat, *_ = env.step(action)
        assert np.ptp(np.asarray(actions), axis=0).max() > 0  # the history moves the action
    finally:
        env.close()


def test_zero_init_zeroes_the_asymmetric_actor():
    from delta_gym.training.callbacks import zero_last_layer

    model = _model()
    zero_last_layer(model)
    obs = model.get_env().reset()
    assert np.all(model.predict(obs, deterministic=True)[0] == 0.0)
    model.get_env().close()


def _recipe():
    from delta_gym.training.hyperparams_file import hyperparams_path

    return hyperparams_path("sac", "asymmetric")


def _zero_init():
    return {"delta_gym.training.callbacks.ResidualZeroInit": {"log_std_init": -2.0}}


def test_recipe_on_the_command_line(capsys):
    from delta_gym.cli import main
    from delta_gym.errors import DeltaInputError
    from delta_gym.training.hyperparams_file import hyperparams_path

    assert main(["hyperparams", "--algo", "sac", "--recipe", "asymmetric", "--path"]) == 0
    assert capsys.readouterr().out.strip().endswith("sac_asymmetric.yml")
    with pytest.raises(DeltaInputError):
        hyperparams_path("td3", "asymmetric")


@pytest.mark.parametrize(
    "recipe",
    [
        "asymmetric",
        "asymmetric-law",
        "asymmetric-free",
        "sensorless",
        "sensorless-robust",
        "sensorless-feedback",
        "sensorless-feedback-robust",
        "sensorless-feedback-friction",
        "sensorless-feedback-devices",
        "sensorless-feedback-devices-aware",
        "sensorless-gain",
        "forcesensor-asymmetric",
        "forcesensor-feedback",
    ],
)
def test_every_asymmetric_recipe_builds_its_env(recipe):
    """Each recipe's entries name env options the env takes and a wrapper that wraps it."""
    import gymnasium as gym
    import yaml

    from delta_gym.training.hyperparams_file import hyperparams_path, import_object

    path = hyperparams_path("sac", recipe)
    for env_id in (k for k in yaml.safe_load(path.read_text()) if not k.startswith("delta_gym:")):
        hp = load_hyperparams("sac", env_id, path)
        env = import_object(hp["env_wrapper"])(gym.make(env_id, **hp["env_kwargs"]).unwrapped)
        try:
            obs, _ = env.reset(seed=0)
            assert set(obs) == {DEVICE_KEY, PRIVILEGED_KEY}
            env.step(np.zeros(3, dtype=np.float32))
        finally:
            env.close()


@pytest.mark.parametrize(
    "recipe,policy",
    [
        ("sensorless", "residual_sac_sensorless"),
        ("sensorless-robust", "residual_sac_sensorless_robust"),
        ("sensorless-feedback", "residual_sac_sensorless_feedback"),
        ("forcesensor-asymmetric", "residual_sac_forcesensor_asymmetric"),
        ("forcesensor-feedback", "residual_sac_forcesensor_feedback"),
    ],
)
def test_a_shipped_policy_was_trained_by_its_recipe(recipe, policy):
    """The recipe file says how the shipped policy was trained: its metadata matches it key by key."""
    from importlib import resources

    from delta_gym.training.hyperparams_file import hyperparams_path

    hp = load_hyperparams("sac", "DeltaHapticMix-v0", hyperparams_path("sac", recipe))
    meta = json.loads((resources.files("delta_gym") / "policies" / f"{policy}.json").read_text())
    assert meta["env_kwargs"] == hp["env_kwargs"]
    assert meta["frame_stack"] == hp.get("frame_stack", 1)
    assert meta["n_envs"] == hp["n_envs"]
    assert meta["timesteps"] <= hp["n_timesteps"]  # a run may stop earlier, at its --max-minutes
    for key, value in meta["hyperparams"].items():
        if key == "policy_kwargs":
            value = {k: v for k, v in value.items() if k != "use_sde"}  # SB3 adds it
        assert hp[key] == value, key

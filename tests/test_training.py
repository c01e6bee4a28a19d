"""training/train.py: a tiny run saves a policy that the benchmark's controller loads and runs."""

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from delta_gym.bench.compensation import run_episode
from delta_gym.control import ResidualPolicyController
from delta_gym.envs.haptic_env import DeltaHapticEnv
from tests.scripts import training_script

# Small and fast: no evaluation or checkpoint during the run, a small replay buffer.
QUICK = {"eval_freq": 10**9, "checkpoint_freq": 10**9, "progress": False, "n_envs": 1}
SMALL = {"buffer_size": 2000, "batch_size": 64}


@pytest.fixture(scope="module")
def train_mod():
    return training_script("train")


def _observations(n: int = 8) -> list[np.ndarray]:
    env = DeltaHapticEnv(task="wall", episode_s=1.0)
    try:
        obs = [env.reset(seed=s)[0] for s in range(n // 2)]
        for _ in range(n - len(obs)):
            obs.append(env.step(env.action_space.sample())[0])
    finally:
        env.close()
    return obs


@pytest.mark.parametrize("algo", ["sac", "td3", "tqc"])
def test_zero_last_layer_starts_at_the_baseline(train_mod, algo):
    """Built as train() builds it, the model's deterministic action is exactly zero everywhere."""
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.vec_env import DummyVecEnv

    classes = {"sac": SAC, "td3": TD3}
    if algo == "tqc":
        classes["tqc"] = pytest.importorskip("sb3_contrib").TQC

    hp = train_mod.load_hyperparams(algo, "DeltaHaptic-v0")
    venv = DummyVecEnv([train_mod.make_env_fn("DeltaHaptic-v0", hp["env_kwargs"] or {})])
    try:
        extra = {"top_quantiles_to_drop_per_net": hp["top_quantiles_to_drop_per_net"]} if algo == "tqc" else {}
        model = classes[algo](
            hp["policy"], venv, seed=0, device="cpu", policy_kwargs=hp["policy_kwargs"], **SMALL, **extra
        )
        obs = np.stack(_observations() + [np.full(24, 5.0, dtype=np.float32)])
        before, _ = model.predict(obs, deterministic=True)
        assert np.abs(before).max() > 0  # a random initialisation is not zero: the check means something
        train_mod.zero_last_layer(model)
        after, _ = model.predict(obs, deterministic=True)
        assert after.shape == (len(obs), 3)
        assert np.all(after == 0.0)
        if algo == "td3":  # the target actor starts at the same zero policy
            import torch

            with torch.no_grad():
                target = model.policy.actor_target(torch.as_tensor(obs))
            assert torch.all(target == 0)
    finally:
        venv.close()


def test_train_saves_a_loadable_policy(train_mod, tmp_path):
    out = train_mod.train(
        "DeltaHaptic-v0",
        "sac",
        timesteps=300,
        seed=0,
        out=tmp_path,
        overrides={"learning_starts": 100, "env_kwargs": {"episode_s": 1.0}, **SMALL},
        **QUICK,
    )
    assert Path(out) == tmp_path
    for name in ("policy.zip", "policy.json", "vecnormalize.pkl"):
        assert (tmp_path / name).is_file(), name
    meta = json.loads((tmp_path / "policy.json").read_text())
    assert meta["algo"] == "sac" and meta["env_id"] == "DeltaHaptic-v0" and meta["timesteps"] == 300
    assert meta["compensator"] == "analytic" and meta["normalize_obs"] is True and meta["n_envs"] == 1
    fails = meta["training_failures"]
    assert fails["episodes"] == 3 and 0 <= fails["failures"] <= 3  # 300 steps, episodes of 100

    ctrl = ResidualPolicyController.load(tmp_path / "policy.zip")
    assert ctrl.compensator == "analytic" and ctrl.name == "analytic+SAC residual"
    assert ctrl.obs_mean is not None and ctrl.obs_mean.shape == (24,)
    mu = ctrl.model.policy.actor.mu
    assert mu.weight.abs().max() > 0  # gradient steps after learning_starts moved the zeroed layer
    with (tmp_path / "vecnormalize.pkl").open("rb") as fh:
        vn = pickle.load(fh)
    assert vn.obs_rms.count > 300  # the statistics of the run's observations were saved
    for obs in _observations(4):
        action = ctrl.act(obs)
        assert action.shape == (3,) and action.dtype == np.float32
        assert np.all(np.abs(action) <= 1.0)
        # the controller normalises as VecNormalize does before predicting
        expected, _ = ctrl.model.predict(vn.normalize_obs(obs).astype(np.float32), deterministic=True)
        assert np.allclose(action, expected, atol=1e-6)

    env = DeltaHapticEnv(compensator=ctrl.compensator, episode_s=1.0)
    try:
        r = run_episode(env, ctrl, seed=123, steps=5)
    finally:
        env.close()
    assert r["failed"] is None
    assert r["felt_force_n"].shape == (5, 3) and np.isfinite(r["total_torque_nm"]).all()


def test_train_without_updates_keeps_the_zero_residual(train_mod, tmp_path):
    """TD3 with learning_starts beyond the run: the saved policy is still the zeroed one."""
    train_mod.train(
        "DeltaHaptic-v0",
        "td3",
        timesteps=120,
        seed=1,
        out=tmp_path,
        overrides={"learning_starts": 1000, **SMALL},
        **QUICK,
    )
    meta = json.loads((tmp_path / "policy.json").read_text())
    assert meta["algo"] == "td3"
    ctrl = ResidualPolicyController.load(tmp_path / "policy.zip")
    assert type(ctrl.model).__name__ == "TD3"
    for obs in _observations(4):
        assert np.all(ctrl.act(obs) == 0.0)
    env = DeltaHapticEnv(compensator=ctrl.compensator, episode_s=1.0)
    try:
        r = run_episode(env, ctrl, seed=5, steps=3)
        # zero residual: the commanded torque is the analytic compensator's
        assert np.array_equal(
            r["total_torque_nm"][-1], env.compensator.torque(env.sim.encoder_alpha_rad(), np.zeros(3))
        )
    finally:
        env.close()

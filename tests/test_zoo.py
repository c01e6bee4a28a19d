"""rl-baselines3-zoo on the shipped hyperparameter files, and the policy loader on the zoo's layout."""

from __future__ import annotations

import json
import os
import pickle
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from delta_gym.bench.compensation import default_controllers
from delta_gym.control import ResidualPolicyController
from delta_gym.control.policy_file import PolicyNormalizationWarning, load_policy
from delta_gym.envs.registration import ENV_IDS
from delta_gym.errors import DeltaInputError
from delta_gym.training import hyperparams_path, load_hyperparams
from delta_gym.training.hyperparams_file import ZOO_KEYS

pytest.importorskip("rl_zoo3")
#: Tiny runs: short episodes, a short warm-up, a small buffer.
TINY = ["--env-kwargs", "episode_s:0.5", "-params", "learning_starts:50", "buffer_size:2000", "batch_size:32"]


def _zoo(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    # rl-zoo3's trials log with SB3's default logger, which makes a folder per trial: keep them here
    env = {**os.environ, "OMP_NUM_THREADS": "1", "SB3_LOGDIR": str(cwd / "sb3_logs")}
    proc = subprocess.run([sys.executable, "-m", *args], cwd=cwd, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc


@pytest.fixture(scope="module")
def zoo_run(tmp_path_factory) -> Path:
    """``python -m rl_zoo3.train --algo sac --env delta_gym:DeltaHaptic-v0 ... -conf <shipped sac.yml>``."""
    root = tmp_path_factory.mktemp("zoo")
    conf = str(hyperparams_path("sac"))
    proc = _zoo(
        ["rl_zoo3.train", "--algo", "sac", "--env", "delta_gym:DeltaHaptic-v0", "--gym-packages", "delta_gym"]
        + ["-conf", conf, "-n", "300", "--eval-freq", "150", "--eval-episodes", "1", "-f", str(root / "logs")]
        + TINY,
        root,
    )
    assert "ResidualZeroInit: actor mean layer zeroed" in proc.stdout  # the zoo ran the shipped callback
    return root / "logs" / "sac" / "DeltaHaptic-v0_1"


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_shipped_files_use_zoo_keys_for_every_id(algo):
    table = yaml.safe_load(hyperparams_path(algo).read_text())
    for env_id in ENV_IDS:
        for key in (env_id, f"delta_gym:{env_id}"):
            hp = table[key]
            assert {"normalize", "n_envs", "policy_kwargs", "callback", "env_wrapper", "n_timesteps"} <= set(hp)
            assert not {"vec_env", "normalize_obs", "action_noise_std"} & set(hp)  # D3: not zoo keys
            names = [next(iter(c)) if isinstance(c, dict) else c for c in hp["callback"]]
            assert "delta_gym.training.callbacks.ResidualZeroInit" in names
    assert set(ZOO_KEYS) >= {"normalize", "n_envs", "policy_kwargs", "callback", "env_wrapper", "frame_stack"}
    assert load_hyperparams(algo, "delta_gym:DeltaHapticWall-v0") == load_hyperparams(algo, "DeltaHapticWall-v0")


def test_zoo_train_layout_and_the_loader(zoo_run):
    assert (zoo_run / "DeltaHaptic-v0.zip").is_file() and (zoo_run / "best_model.zip").is_file()
    pkl = zoo_run / "DeltaHaptic-v0" / "vecnormalize.pkl"
    policy = load_policy(zoo_run)  # the run folder means its final policy
    assert policy.layout == "rl_zoo3" and policy.algo == "sac" and policy.compensator == "analytic"
    assert policy.path == zoo_run / "DeltaHaptic-v0.zip" and policy.normalization_path == pkl
    with pkl.open("rb") as fh:
        vn = pickle.load(fh)
    assert np.array_equal(policy.obs_mean, vn.obs_rms.mean) and vn.obs_rms.count > 300
    # The zoo's ResidualZeroInit ran: the actor's mean layer was zero at the start, so after 250
    # gradient steps it is small; the log-std head started at -2.
    ctrl = ResidualPolicyController.load(zoo_run)
    assert ctrl.obs_mean is not None and ctrl.name == "analytic+SAC residual"
    # D4: best_model.zip with the zoo's end-of-run statistics loads only with a loud warning
    with pytest.warns(PolicyNormalizationWarning, match="end of the run"):
        load_policy(zoo_run / "best_model.zip")


def test_bench_scores_the_zoo_policy_with_its_normalisation(zoo_run, tmp_path):
    """``delta-gym bench --policy <zoo run folder>``: the policy is scored with its VecNormalize."""
    from delta_gym.cli import main

    policy = default_controllers(zoo_run)[-1]
    assert isinstance(policy, ResidualPolicyController) and policy.obs_mean is not None
    args = ["bench", "--quick", "--no-progress", "--policy", str(zoo_run), "--policy-only", "--out", str(tmp_path)]
    assert main(args) == 0
    results = json.loads((tmp_path / "benchmark.json").read_text())["results"]
    (row,) = results
    assert row["controller"] == "analytic+SAC residual"
    assert np.isfinite(row["free_slow_rms_n"]) and np.isfinite(row["static_force_mean_n"])


def test_zoo_enjoy_runs(zoo_run):
    logs = zoo_run.parents[1]
    proc = _zoo(
        ["rl_zoo3.enjoy", "--algo", "sac", "--env", "delta_gym:DeltaHaptic-v0", "--gym-packages", "delta_gym"]
        + ["-f", str(logs), "-n", "60", "--no-render", "--env-kwargs", "episode_s:0.5"],
        logs,
    )
    assert "Mean reward" in proc.stdout


def test_zoo_optimize_runs_and_the_callbacks_apply(tmp_path):
    conf = str(hyperparams_path("td3"))
    proc = _zoo(
        ["rl_zoo3.train", "--algo", "td3", "--env", "delta_gym:DeltaHapticHold-v0", "--gym-packages", "delta_gym"]
        + ["-conf", conf, "-n", "120", "-optimize", "--n-trials", "1", "--n-evaluations", "1"]
        + ["--eval-episodes", "1", "--sampler", "random", "--pruner", "none", "--no-optim-plots"]
        + ["-f", str(tmp_path / "logs")]
        + TINY,
        tmp_path,
    )
    assert "Best trial" in proc.stdout or "Best is trial 0" in proc.stdout + proc.stderr
    assert "ResidualZeroInit: actor mean layer zeroed" in proc.stdout  # also in every Optuna trial
    assert list((tmp_path / "logs" / "td3").glob("report_DeltaHapticHold-v0_1-trials-120-*"))


def test_missing_normalisation_is_refused_or_warned(zoo_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(zoo_run, run)
    (run / "DeltaHaptic-v0" / "vecnormalize.pkl").unlink()
    with pytest.raises(DeltaInputError, match="statistics are missing"):
        load_policy(run)  # config.yml says normalize: the policy is refused
    bare = tmp_path / "bare.zip"
    shutil.copy2(zoo_run / "DeltaHaptic-v0.zip", bare)
    with pytest.warns(PolicyNormalizationWarning, match="raw, un-normalised"):
        policy = load_policy(bare)
    assert policy.obs_mean is None and policy.algo == "sac"
    with pytest.raises(DeltaInputError):
        load_policy(bare, require_normalization=True)


def test_our_best_model_comes_with_its_own_statistics(tmp_path):
    from delta_gym.training.train import train

    out = train(
        "DeltaHaptic-v0",
        "sac",
        timesteps=200,
        out=tmp_path,
        n_envs=1,
        eval_freq=100,
        eval_episodes=1,
        checkpoint_freq=10**9,
        progress=False,
        overrides={"learning_starts": 50, "buffer_size": 2000, "batch_size": 32, "env_kwargs": {"episode_s": 0.5}},
    )
    assert (out / "best_model_vecnormalize.pkl").is_file()
    with warnings.catch_warnings():
        warnings.simplefilter("error", PolicyNormalizationWarning)
        best = load_policy(out / "best_model.zip")
    assert best.normalization_path == out / "best_model_vecnormalize.pkl"

"""Optuna sweeps: SQLite on one machine, and two worker processes sharing one PostgreSQL study.

``.ci/run`` starts a PostgreSQL server and exports its URL as DELTA_GYM_TEST_POSTGRES_URL (with
DELTA_GYM_REQUIRE_POSTGRES=1, so that the test cannot skip there). Without the variable the test
starts its own server through ``.ci/postgres`` when PostgreSQL's binaries are installed.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

optuna = pytest.importorskip("optuna")

from delta_gym.control import ResidualPolicyController  # noqa: E402
from delta_gym.training.sweep import SweepConfig, best_policy_path, run_sweep  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
#: A few hundred env steps per trial, 0.5 s episodes: seconds per trial.
TINY = ["--timesteps", "240", "--n-evaluations", "2", "--eval-episodes", "1", "--env-kwargs", "episode_s=0.5"]
TINY += ["--set", "learning_starts=60", "buffer_size=2000", "batch_size=32"]
TINY_CFG = dict(timesteps=160, n_evaluations=2, eval_episodes=1, env_kwargs={"episode_s": 0.5})
TINY_HP = {"learning_starts": 60, "buffer_size": 2000, "batch_size": 32}


@pytest.fixture(scope="module")
def postgres_url():
    url = os.environ.get("DELTA_GYM_TEST_POSTGRES_URL")
    if url:
        yield url
        return
    required = os.environ.get("DELTA_GYM_REQUIRE_POSTGRES") == "1"
    folder = tempfile.mkdtemp(prefix="delta_gym_pg.", dir="/tmp")
    proc = subprocess.run(
        ["bash", str(REPO / ".ci" / "postgres"), "start", folder], capture_output=True, text=True, timeout=120
    )
    if proc.returncode != 0:
        subprocess.run(["bash", str(REPO / ".ci" / "postgres"), "stop", folder], capture_output=True)
        if required:
            pytest.fail(f"could not start PostgreSQL: {proc.stderr}")
        pytest.skip(f"no PostgreSQL server could be started here: {proc.stderr.strip()[-300:]}")
    try:
        yield proc.stdout.strip().splitlines()[-1]
    finally:
        subprocess.run(["bash", str(REPO / ".ci" / "postgres"), "stop", folder], capture_output=True, timeout=120)


def test_two_workers_share_one_postgres_study(postgres_url, tmp_path):
    _two_workers(postgres_url, tmp_path)


def test_two_workers_share_one_sqlite_file(tmp_path):
    """One machine: two processes on a fresh SQLite file (the schema-creation race is retried)."""
    _two_workers(f"sqlite:///{tmp_path / 'sweep.db'}", tmp_path)


def _two_workers(storage: str, tmp_path: Path) -> None:
    study = f"two_workers_{uuid.uuid4().hex[:8]}"
    cmd = [sys.executable, "-m", "delta_gym.cli", "sweep", "--study", study, "--storage", storage]
    cmd += ["--n-trials", "2", "--pruner", "median", "--out", str(tmp_path / "runs"), *TINY]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    t0 = time.perf_counter()
    workers = [
        subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    outputs = [w.communicate(timeout=300) for w in workers]
    for w, (out, err) in zip(workers, outputs, strict=True):
        assert w.returncode == 0, out[-2000:] + err[-3000:]
        assert out.count("trial ") >= 2 and "best policy:" in out  # a line per trial, then the best
    print(f"two workers, 4 trials: {time.perf_counter() - t0:.1f} s")

    loaded = optuna.load_study(study_name=study, storage=storage)
    trials = loaded.get_trials(deepcopy=False)
    numbers = [t.number for t in trials]
    assert len(trials) == 4 and sorted(numbers) == [0, 1, 2, 3]  # no collision
    assert len({t._trial_id for t in trials}) == 4
    states = {optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED}
    assert all(t.state in states for t in trials), [t.state for t in trials]
    assert len({t.user_attrs["pid"] for t in trials}) == 2  # both workers ran trials
    assert len({t.user_attrs["seed"] for t in trials}) == 4
    for t in trials:  # every trial reported its intermediate evaluations
        assert len(t.intermediate_values) >= 1
    path = best_policy_path(loaded)
    assert path.is_file() and path.parent.name == f"trial_{loaded.best_trial.number}"
    ctrl = ResidualPolicyController.load(path)
    assert ctrl.obs_mean is not None
    action = ctrl.act(np.zeros(24, dtype=np.float32))
    assert action.shape == (3,) and np.all(np.abs(action) <= 1)


def test_sqlite_sweep_on_one_machine(tmp_path):
    storage = f"sqlite:///{tmp_path / 'db' / 'sweep.db'}"
    cfg = SweepConfig(out=tmp_path / "runs", overrides=TINY_HP, **TINY_CFG)
    study = run_sweep("one_machine", storage, n_trials=1, cfg=cfg, pruner="none")
    assert (tmp_path / "db" / "sweep.db").is_file()
    (trial,) = study.trials
    assert trial.state == optuna.trial.TrialState.COMPLETE
    assert sorted(trial.intermediate_values) == [1, 2]  # one report per evaluation
    assert best_policy_path(study).is_file()


def test_the_pruner_stops_a_bad_trial_early(tmp_path):
    cfg = SweepConfig(out=tmp_path / "runs", overrides=TINY_HP, **TINY_CFG)
    prune_all = optuna.pruners.ThresholdPruner(lower=1e9)  # every return is below: pruned at once
    study = run_sweep("pruned", f"sqlite:///{tmp_path / 's.db'}", n_trials=1, cfg=cfg, pruner=prune_all)
    (trial,) = study.trials
    assert trial.state == optuna.trial.TrialState.PRUNED
    assert list(trial.intermediate_values) == [1]  # stopped after the first evaluation
    assert "policy_path" not in trial.user_attrs

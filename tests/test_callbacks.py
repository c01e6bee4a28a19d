"""The zoo-acceptable callbacks: the residual zero-init and the haptic metrics in SB3's logger."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.logger import Logger  # noqa: E402

from delta_gym.training.callbacks import HapticMetrics, ResidualZeroInit  # noqa: E402
from delta_gym.training.hyperparams_file import hyperparams_path  # noqa: E402
from delta_gym.training.train import build, load_hyperparams  # noqa: E402

SMALL = {"learning_starts": 1000, "buffer_size": 2000, "batch_size": 32, "env_kwargs": {"episode_s": 0.5}}


class _Recorder(Logger):
    def __init__(self) -> None:
        super().__init__(folder=None, output_formats=[])
        self.records: dict[str, float] = {}

    def record(self, key, value, exclude=None) -> None:
        self.records[key] = value
        super().record(key, value, exclude)


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_callbacks_from_the_shipped_file(algo):
    hp = load_hyperparams(algo, "DeltaHaptic-v0")
    hp.update(SMALL)
    hp["callback"] = [
        "delta_gym.training.callbacks.ResidualZeroInit",
        {"delta_gym.training.callbacks.HapticMetrics": {"eval_freq": 40, "n_episodes": 1}},
    ]
    setup = build("DeltaHaptic-v0", algo, hp, seed=0, n_envs=1, timesteps=40, subproc=False)
    try:
        zero, metrics = setup.callbacks
        assert isinstance(zero, ResidualZeroInit) and isinstance(metrics, HapticMetrics)
        recorder = _Recorder()
        setup.model.set_logger(recorder)
        setup.model.learn(40, callback=setup.callbacks)
        assert zero.applied
        obs = np.zeros((1, 24), dtype=np.float32)
        assert np.all(setup.model.predict(obs, deterministic=True)[0] == 0)  # no update yet: still zero
        for key in ("felt_force_rms_n", "failures", "wall_rms_n", "drift_mmps"):
            assert f"haptic/{key}" in recorder.records, key
            assert np.isfinite(recorder.records[f"haptic/{key}"])
        assert recorder.records["haptic/felt_force_rms_n"] > 0
    finally:
        setup.venv.close()


def test_zero_init_leaves_a_trained_model_alone():
    hp = load_hyperparams("sac", "DeltaHaptic-v0")
    hp.update(SMALL, callback=None)
    setup = build("DeltaHaptic-v0", "sac", hp, seed=0, n_envs=1, timesteps=10, subproc=False)
    try:
        setup.model.num_timesteps = 5
        cb = ResidualZeroInit()
        cb.init_callback(setup.model)
        cb.on_training_start({}, {})
        assert not cb.applied
    finally:
        setup.venv.close()


def test_haptic_metrics_reach_tensorboard(tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    hp = load_hyperparams("sac", "DeltaHaptic-v0")
    hp.update(SMALL)
    hp["callback"] = [{"delta_gym.training.callbacks.HapticMetrics": {"eval_freq": 20, "n_episodes": 1, "wall": False}}]
    setup = build("DeltaHaptic-v0", "sac", hp, seed=0, n_envs=1, timesteps=40, tensorboard_log=str(tmp_path))
    try:
        setup.model.learn(40, callback=setup.callbacks, tb_log_name="sac")
    finally:
        setup.venv.close()
    (run,) = list(tmp_path.iterdir())
    events = EventAccumulator(str(run))
    events.Reload()
    assert {"haptic/felt_force_rms_n", "haptic/failures", "haptic/drift_mmps"} <= set(events.Tags()["scalars"])
    assert [e.step for e in events.Scalars("haptic/felt_force_rms_n")] == [20, 40]


def test_haptic_metrics_stack_the_observations_of_a_frame_stacked_policy():
    # The evaluation builds its own env; a policy trained on stacked (and normalised) observations must
    # be fed the same stack there, also with the asymmetric Dict observation.
    hp = load_hyperparams("sac", "DeltaHapticMix-v0", hyperparams_path("sac", recipe="sensorless"))
    hp.update(SMALL, frame_stack=3)
    hp["env_kwargs"] = {**hp["env_kwargs"], "episode_s": 0.5}
    hp["callback"] = [{"delta_gym.training.callbacks.HapticMetrics": {"eval_freq": 20, "n_episodes": 1, "wall": False}}]
    setup = build("DeltaHapticMix-v0", "sac", hp, seed=0, n_envs=1, timesteps=20, subproc=False)
    try:
        (metrics,) = setup.callbacks
        setup.model.learn(20, callback=setup.callbacks)
        assert np.isfinite(metrics.last["felt_force_rms_n"]) and metrics.last["felt_force_rms_n"] > 0
        assert metrics._controller(metrics._make("task")).frame_stack == 3
    finally:
        setup.venv.close()


def test_training_without_tensorboard_leaves_no_folder_in_the_temporary_directory(tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where SB3's default logger would make one
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    hp = load_hyperparams("sac", "DeltaHaptic-v0")
    hp.update(SMALL)
    setup = build("DeltaHaptic-v0", "sac", hp, seed=0, n_envs=1, timesteps=20, subproc=False)
    try:
        setup.model.learn(20)
    finally:
        setup.venv.close()
    assert not list(tmp_path.iterdir())

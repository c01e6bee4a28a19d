"""Exported controllers: every benchmark controller exports, the exported network matches the SB3
policy on recorded observations, it runs without torch, and the benchmark scores it as the original."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from delta_gym.errors import DeltaInputError
from delta_gym.firmware import load_controller
from delta_gym.firmware.controller_file import write_controller

pytest.importorskip("stable_baselines3")

from delta_gym.bench.compensation import default_controllers, evaluate_controller, run_episode  # noqa: E402
from delta_gym.control.base import controller_env_kwargs  # noqa: E402
from delta_gym.control.export import export_controller  # noqa: E402
from delta_gym.control.exported import ExportedController  # noqa: E402
from delta_gym.envs.haptic_env import DeltaHapticEnv  # noqa: E402

GOLDEN = Path(__file__).parent / "data" / "golden_bench_quick.json"
PARITY_STEPS = 4_000  # ten 4 s episodes or more per policy
PARITY_NM = 1e-5


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """Every benchmark controller and its exported folder."""
    out = {}
    for k, ctrl in enumerate(default_controllers()):
        folder = tmp_path_factory.mktemp(f"c{k}")
        export_controller(ctrl, folder)
        out[ctrl.name] = (ctrl, folder)
    return out


def test_every_benchmark_controller_exports_and_loads(exported):
    kinds = {}
    for name, (ctrl, folder) in exported.items():
        fw = load_controller(folder)
        kinds[name] = fw.kind
        assert fw.compensator == ctrl.compensator and fw.force_sensor == ctrl.force_sensor
        assert fw.act(np.zeros(fw.observation_size, dtype=np.float32)).shape == (3,)
    assert sorted(set(kinds.values())) == ["feedforward", "law", "network", "static"]
    assert sum(k == "network" for k in kinds.values()) == 10


def _recorded_observations(ctrl, steps: int) -> np.ndarray:
    env = DeltaHapticEnv(**controller_env_kwargs(ctrl))
    obs_all, seed = [], 70_000
    while len(obs_all) < steps:
        obs, _ = env.reset(seed=seed)
        ctrl.reset()
        for _ in range(int(env.episode_s * env.control_hz)):
            obs_all.append(obs)
            obs, _, term, trunc, _ = env.step(ctrl.act(obs))
            if term or trunc:
                break
        seed += 1
    env.close()
    return np.asarray(obs_all[:steps], dtype=np.float32)


@pytest.mark.parametrize(
    "name",
    [
        "analytic+SAC residual",
        "analytic+SAC residual (force sensor)",
        "calibrated+SAC residual (sensorless, asymmetric critic)",
        "calibrated+SAC residual (sensorless, history 4)",
        "calibrated+SAC residual (force sensor, asymmetric critic)",
        "calibrated+force feedback+SAC residual (force sensor, asymmetric critic)",
        "calibrated+observer feedback+SAC residual (sensorless, asymmetric critic)",
        "analytic+TD3 residual",
    ],
)
def test_exported_network_matches_the_policy_on_recorded_observations(exported, name):
    pytest.importorskip("onnxruntime")
    ctrl, folder = exported[name]
    obs = _recorded_observations(ctrl, PARITY_STEPS)
    limit = load_controller(folder).residual_limit_nm
    ctrl.reset()  # a stacked policy's history starts from zeros, as a freshly loaded folder's
    original = np.array([ctrl.act(o) for o in obs], dtype=np.float64) * limit
    for backend in ("numpy", "onnxruntime"):
        fw = load_controller(folder, backend)
        got = np.array([fw.act(o) for o in obs], dtype=np.float64)
        assert np.abs(got - original).max() <= PARITY_NM, (backend, np.abs(got - original).max())
    assert np.abs(original).max() > 0.01  # the policy does act on these observations


def test_loading_and_running_an_exported_controller_imports_no_torch(exported):
    _, folder = exported["analytic+SAC residual (force sensor, gated)"]
    code = (
        "import sys, numpy as np; from delta_gym.firmware import load_controller; "
        f"c = load_controller({str(folder)!r}); c.reset(); t = c.act(np.zeros(c.observation_size, np.float32)); "
        "assert t.shape == (3,); bad = [m for m in ('torch', 'stable_baselines3') if m in sys.modules]; "
        "print('imported:', bad); sys.exit(1 if bad else 0)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_folder_holds_no_pickle(exported):
    _, folder = exported["analytic+TD3 residual"]
    with np.load(folder / "network.npz", allow_pickle=False) as data:
        assert all(data[k].dtype.kind == "f" for k in data.files)
    spec = json.loads((folder / "controller.json").read_text())
    assert spec["network"]["layers"] == [[24, 128], [128, 128], [128, 3]]
    assert spec["action"]["residual_limit_nm"] == 0.5 and spec["rates"]["control_hz"] == 100.0


def _golden_config():
    from delta_gym.bench.compensation import BenchConfig

    return dataclasses.replace(BenchConfig.quick(), zwidth=None, extended=False)


@pytest.mark.parametrize(
    "name",
    ["analytic+SAC residual (force sensor, gated)", "analytic+fitted law (1 kHz, observer)", "calibrated+feedforward"],
)
def test_the_benchmark_scores_an_exported_controller_as_the_original(exported, name):
    """Within the golden file's measured tolerance for a neural row; exactly for a law."""
    golden = json.loads(GOLDEN.read_text())
    row = next(r for r in golden["results"] if r["controller"] == name)
    tolerance = golden["neural_tolerance"].get(name)
    got = evaluate_controller(ExportedController.load(exported[name][1]), _golden_config())
    for key, expected in row.items():
        if isinstance(expected, float) and key != "neural_network":
            tol = 1e-9 * max(1.0, abs(expected)) if tolerance is None else tolerance[key]
            assert abs(got[key] - expected) <= tol, (key, got[key], expected, tol)


def test_bench_policy_takes_an_exported_folder(exported):
    folder = exported["analytic+SAC residual (force sensor, gated)"][1]
    (ctrl,) = default_controllers(folder, policy_only=True)
    assert isinstance(ctrl, ExportedController) and ctrl.name.endswith("(exported, numpy)")
    env = DeltaHapticEnv(**controller_env_kwargs(ctrl))
    r = run_episode(env, ctrl, seed=1, steps=5)
    env.close()
    assert r["failed"] is None


def test_a_broken_folder_is_a_clear_error(tmp_path, exported):
    with pytest.raises(DeltaInputError, match="no controller.json"):
        load_controller(tmp_path)
    (tmp_path / "controller.json").write_text("{ not json")
    with pytest.raises(DeltaInputError, match="not a controller folder"):
        load_controller(tmp_path)
    spec = json.loads((exported["analytic+TD3 residual"][1] / "controller.json").read_text())
    (tmp_path / "controller.json").write_text(json.dumps(spec))
    with pytest.raises(DeltaInputError, match="network.npz"):
        load_controller(tmp_path)
    (tmp_path / "network.npz").write_bytes(b"not arrays")
    with pytest.raises(DeltaInputError, match="plain arrays"):
        load_controller(tmp_path)


def test_a_network_that_does_not_fit_its_observation_history_is_a_clear_error(tmp_path, exported):
    _, folder = exported["calibrated+SAC residual (sensorless, history 4)"]
    spec = json.loads((folder / "controller.json").read_text())
    assert spec["observation"]["frame_stack"] == 4
    network = load_controller(folder).network
    for frame_stack in (1, 0):
        bad = {**spec, "observation": {**spec["observation"], "frame_stack": frame_stack}}
        with pytest.raises(DeltaInputError, match="frame_stack|observation history"):
            write_controller(tmp_path / f"fs{frame_stack}", bad, network, onnx=False)
        assert not (tmp_path / f"fs{frame_stack}").exists()  # nothing written
    (tmp_path / "edited").mkdir()
    for name in ("controller.json", "network.npz"):
        (tmp_path / "edited" / name).write_bytes((folder / name).read_bytes())
    edited = {**spec, "observation": {**spec["observation"], "frame_stack": 2}}
    (tmp_path / "edited" / "controller.json").write_text(json.dumps(edited))
    with pytest.raises(DeltaInputError, match="observation history has 2 x 27"):
        load_controller(tmp_path / "edited")

"""D6: every config as a dataclass, a dict or a JSON/YAML file, errors naming the bad key, and the
``delta-gym urdf`` params file round-tripping into ``--params`` and ``gym.make(..., params=...)``."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from delta_gym.cli import main
from delta_gym.device.description import PARAMS_NAME, params_json
from delta_gym.device.drive import DriveParams
from delta_gym.envs.haptic_env import DeltaHapticEnv
from delta_gym.errors import DeltaInputError
from delta_gym.model.config import as_config
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.operator.hand import ArmParams

REPO = Path(__file__).resolve().parents[1]
LONGER = DEFAULT_PARAMS.replace(bar_length_m=0.27)


def test_committed_params_file_is_the_generators():
    assert (REPO / "urdf" / PARAMS_NAME).read_text() == params_json()
    assert as_config(REPO / "urdf" / PARAMS_NAME, DeltaParams, "params") == DEFAULT_PARAMS


@pytest.mark.parametrize("form", ["dataclass", "dict", "json", "yaml", "flat_json"])
def test_params_in_every_form(form, tmp_path):
    fields = {"bar_length_m": 0.27}
    value = {
        "dataclass": LONGER,
        "dict": fields,
        "json": tmp_path / "p.json",
        "yaml": tmp_path / "p.yml",
        "flat_json": tmp_path / "flat.json",
    }[form]
    (tmp_path / "p.json").write_text(json.dumps({"params": fields}))
    (tmp_path / "p.yml").write_text(yaml.safe_dump({"params": fields}))
    (tmp_path / "flat.json").write_text(json.dumps(fields))
    assert as_config(value, DeltaParams, "params") == LONGER
    env = gym.make("delta_gym:DeltaHaptic-v0", params=str(value) if isinstance(value, Path) else value)
    try:
        assert env.unwrapped.params == LONGER
        env.reset(seed=0)
        env.step(np.zeros(3, dtype=np.float32))
    finally:
        env.close()


def test_drive_arm_and_task_kwargs_as_dicts_and_files(tmp_path):
    (tmp_path / "arm.json").write_text(json.dumps({"mass_kg": 0.6}))
    env = DeltaHapticEnv(drive={"friction": False}, arm=str(tmp_path / "arm.json"), task_kwargs={"speed": "slow"})
    try:
        assert env.nominal_drive == DriveParams(friction=False)
        assert env.hand.params == ArmParams(mass_kg=0.6)
        assert env.task.speed == "slow"
    finally:
        env.close()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"params": {"bar_lenght_m": 0.3}}, r"params: unknown key 'bar_lenght_m' \(did you mean 'bar_length_m'\?\)"),
        ({"drive": {"fricton": False}}, r"drive: unknown key 'fricton'"),
        ({"arm": {"mass": 1.0}}, r"arm: unknown key 'mass'"),
        ({"task": "walll"}, r"unknown task 'walll' \(did you mean 'wall'\?\)"),
        ({"task_kwargs": {"sped": "slow"}}, r"task_kwargs: unknown key 'sped'"),
        ({"params": "/no/such/file.json"}, r"does not exist"),
        ({"params": {"bar_length_m": -1.0}}, r"bar_length_m"),
    ],
)
def test_bad_configs_raise_input_errors_naming_the_key(kwargs, match):
    with pytest.raises(DeltaInputError, match=match):
        gym.make("delta_gym:DeltaHaptic-v0", **kwargs)


def test_urdf_params_file_round_trips_into_every_command(tmp_path, capsys):
    src = tmp_path / "in.json"
    src.write_text(json.dumps({"params": {"platform_mass_kg": 0.7}}))
    out = tmp_path / "device"
    assert main(["urdf", "--params", str(src), "--bar-length-m", "0.27", "--out", str(out)]) == 0
    written = out / PARAMS_NAME
    expected = DEFAULT_PARAMS.replace(bar_length_m=0.27, platform_mass_kg=0.7)
    assert as_config(written, DeltaParams, "params") == expected
    # ... and back into the urdf command itself: the same description
    again = tmp_path / "again"
    assert main(["urdf", "--params", str(written), "--out", str(again)]) == 0
    for name in ("delta.urdf", "delta_closures.json", PARAMS_NAME):
        assert (again / name).read_text() == (out / name).read_text()
    p = str(written)
    assert main(["paper", "--params", p, "--out", str(tmp_path / "paper")]) == 0
    assert main(["bench-model", "--quick", "--params", p]) == 0
    assert main(["workspace", "--resolution", "8", "--no-progress", "--params", p, "--out", str(tmp_path / "ws")]) == 0
    ws = json.loads((tmp_path / "ws" / "workspace.json").read_text())
    default_ws = tmp_path / "ws0"
    assert main(["workspace", "--resolution", "8", "--no-progress", "--out", str(default_ws)]) == 0
    assert ws != json.loads((default_ws / "workspace.json").read_text())  # the geometry was used
    gif = tmp_path / "r.gif"
    assert main(["record", "--env", "DeltaHaptic-v0", "--steps", "6", "--params", p, "--out", str(gif)]) == 0
    assert gif.stat().st_size > 0
    env = gym.make("delta_gym:DeltaHapticHold-v0", params=p)
    try:
        assert env.unwrapped.sim.params == expected
    finally:
        env.close()
    for command in ("validate", "bench-sim", "calibrate", "bench", "bench-env", "train", "sweep", "record"):
        help_text = _help(command, capsys)
        assert "--params" in help_text, command


def _help(command: str, capsys) -> str:
    with pytest.raises(SystemExit):
        main([command, "--help"])
    return capsys.readouterr().out

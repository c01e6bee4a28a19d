"""Commands of issue 11: hyperparams, record (GIF, mp4, --policy), and no PyBullet banner (D9)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from delta_gym.cli import main

REPO = Path(__file__).resolve().parents[1]


def test_no_pybullet_banner_on_any_stream(tmp_path):
    code = "import delta_gym.device.sim, delta_gym.envs.rendering; print('ready')"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout == "ready\n"
    assert "pybullet build time" not in proc.stderr
    cmd = [sys.executable, "-m", "delta_gym.cli", "bench-sim", "--quick", "--no-progress", "--json", "-"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "pybullet build time" not in proc.stdout + proc.stderr
    assert proc.stdout.lstrip().startswith("{")


def test_hyperparams_command(capsys):
    assert main(["hyperparams", "--algo", "td3", "--path"]) == 0
    path = Path(capsys.readouterr().out.strip())
    assert path.name == "td3.yml" and path.is_file()
    assert main(["hyperparams", "--algo", "sac"]) == 0
    table = yaml.safe_load(capsys.readouterr().out)
    assert "delta_gym:DeltaHaptic-v0" in table and "normalize" in table["DeltaHaptic-v0"]


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_record_gif_and_mp4(tmp_path, capsys, suffix):
    if suffix == ".mp4":
        pytest.importorskip("moviepy")
    out = tmp_path / f"clip{suffix}"
    assert main(["record", "--env", "DeltaHapticHold-v0", "--steps", "8", "--every", "2", "--out", str(out)]) == 0
    assert out.is_file() and out.stat().st_size > 0
    assert "5 frames" in capsys.readouterr().out  # the reset frame and every 2nd of 8 steps


def test_record_a_shipped_policy(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    policy = REPO / "delta_gym" / "policies" / "residual_sac_forcesensor.zip"
    out = tmp_path / "sac.gif"
    assert main(["record", "--env", "DeltaHaptic-v0", "--policy", str(policy), "--steps", "4", "--out", str(out)]) == 0
    assert "analytic+SAC residual (force sensor)" in capsys.readouterr().out


def test_record_rejects_other_formats(tmp_path, capsys):
    assert main(["record", "--env", "DeltaHapticHold-v0", "--steps", "2", "--out", str(tmp_path / "x.avi")]) == 2
    assert ".gif or .mp4" in capsys.readouterr().err

"""Validation run, its files and figures, and the urdf / validate / bench-sim subcommands."""

import csv
import json

import numpy as np
import pytest

from delta_gym import cli
from delta_gym.device.description import closures_json, gravity_torque_truth, urdf_text
from delta_gym.device.validation import run_validation
from delta_gym.model.kinematics import jacobian
from delta_gym.model.params import DEFAULT_PARAMS
from delta_gym.report.validation import write_validation

FILES = (
    "figs7-9_analytic_vs_pybullet.csv",
    "fig7_F0N_analytic_vs_pybullet.png",
    "fig8_F3N_analytic_vs_pybullet.png",
    "fig9_F5N_analytic_vs_pybullet.png",
    "workspace_gap.png",
    "validation.json",
)


def test_run_validation_quick(tmp_path):
    result = write_validation(run_validation(quick=True), tmp_path)
    for name in FILES:
        assert (tmp_path / name).is_file() and (tmp_path / name).stat().st_size > 0, name
    assert json.loads((tmp_path / "validation.json").read_text()) == json.loads(json.dumps(result))
    assert result["closure"]["max_closure_error_m"] <= 1e-5
    assert result["closure"]["max_handle_speed_mps"] >= 0.3
    assert result["statics"]["max_error_nm"] <= 1e-3
    assert set(result["paper_max_diff_per_joint_nm"]) == {"0", "3", "5"}
    # Figs. 7-9: the simulated holding torque is the exact gravity torque (+ J^T F) to 1 mN m, so the
    # analytic-vs-simulated gap is the analytic model's own lumping gap.
    with open(tmp_path / FILES[0]) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 3 * 3
    for row in rows:
        alpha = np.deg2rad([float(row["alpha_deg"])] * 3)
        force = np.array([0.0, 0.0, float(row["force_n"])])
        truth = gravity_torque_truth(alpha) + jacobian(alpha).T @ force
        simulated = np.array([float(row[f"tau{j}_sim_nm"]) for j in (1, 2, 3)])
        assert np.abs(simulated - truth).max() < 1e-3
        assert simulated[1] == pytest.approx(simulated[2], abs=1e-3)  # joints 2 and 3 alike
    gap = result["workspace_gap_nm"]
    assert 0 < gap["model_median_abs"] <= gap["model_max_abs"] < 0.1


def test_cli_urdf(tmp_path, capsys):
    assert cli.main(["urdf", "--out", str(tmp_path / "d")]) == 0
    assert (tmp_path / "d" / "delta_reduced.urdf").read_text() == urdf_text()
    assert (tmp_path / "d" / "delta_reduced_closures.json").read_text() == closures_json()
    assert (tmp_path / "d" / "delta.urdf").read_text() == urdf_text(mechanism="full")
    assert (tmp_path / "d" / "delta_closures.json").read_text() == closures_json(mechanism="full")
    custom = DEFAULT_PARAMS.replace(bar_length_m=0.3, platform_mass_kg=0.5)
    assert cli.main(["urdf", "--out", str(tmp_path / "c"), "--bar-length-m", "0.3", "--platform-mass-kg", "0.5"]) == 0
    assert (tmp_path / "c" / "delta_reduced.urdf").read_text() == urdf_text(custom)
    assert (tmp_path / "c" / "delta_closures.json").read_text() == closures_json(custom, "full")
    assert "wrote" in capsys.readouterr().out
    assert cli.main(["urdf", "--out", str(tmp_path / "bad"), "--bar-length-m", "0.01"]) == 2
    assert not (tmp_path / "bad" / "delta.urdf").exists()


def test_cli_validate_quick(tmp_path, capsys):
    out, js = tmp_path / "v", tmp_path / "v.json"
    assert cli.main(["validate", "--quick", "--no-progress", "--out", str(out), "--json", str(js)]) == 0
    for name in FILES:
        assert (out / name).is_file(), name
    data = json.loads(js.read_text())
    assert data["statics"]["max_error_nm"] <= 1e-3 and data["closure"]["max_closure_error_m"] <= 1e-5
    text = capsys.readouterr().out
    assert "loop closure" in text and "Fig. 9" in text


def test_cli_bench_sim_quick(tmp_path, capfd):
    assert cli.main(["bench-sim", "--quick", "--no-progress", "--json", "-"]) == 0
    captured = capfd.readouterr()
    data = json.loads(captured.out)  # only JSON on stdout: tables (and PyBullet's prints) go to stderr
    assert "Solver trade-off" in captured.err
    speeds = data["speed_steps_per_s"]
    assert set(speeds) == {"bare", "step_fast", "step"} and min(speeds.values()) > 0
    assert sum(row["default"] for row in data["sweep"]) == 1
    assert data["breakdown_us"]["stepSimulation"] > 0
    js = tmp_path / "b.json"
    assert cli.main(["bench-sim", "--quick", "--no-progress", "--json", str(js)]) == 0
    assert json.loads(js.read_text())["config"]["steps"] == data["config"]["steps"]

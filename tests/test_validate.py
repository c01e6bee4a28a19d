"""Validation run, its files and figures, and the urdf / validate / bench-sim subcommands."""

import csv
import json

import numpy as np
import pytest

from delta_gym import cli
from delta_gym.checks.suite import run_validation
from delta_gym.device.description import closures_json, gravity_torque_truth, urdf_text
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
    assert data["statics"]["max_error_nm"] <= 1e-4 and data["closure"]["max_closure_error_m"] <= 1e-5
    assert data["mechanism"] == "reduced" and data["solver"]["residual_threshold"] == 0.0
    mech = data["mechanisms"]
    for name in ("reduced", "full"):
        r = mech[name]["response"]
        assert r["one_ms_max"] <= 0.082 and r["linearity_max_diff"] < 1e-6 and r["twenty_ms_max"] < 0.01
        assert mech[name]["open_loop_vs_converged_full_at_0p5s_m"] < 5e-5
    assert mech["reduced"]["response"]["one_ms_max"] <= mech["full"]["response"]["one_ms_max"]
    assert mech["open_loop_travel_m"] > 0.05
    text = capsys.readouterr().out
    assert "loop closure" in text and "Fig. 9" in text and "1 ms response-inertia error" in text


def test_cli_bench_sim_quick(tmp_path, capfd):
    assert cli.main(["bench-sim", "--quick", "--no-progress", "--json", "-"]) == 0
    captured = capfd.readouterr()
    data = json.loads(captured.out)  # only JSON on stdout: tables (and PyBullet's prints) go to stderr
    assert "Solver trade-off" in captured.err
    speeds = data["speed_steps_per_s"]
    loops = {"bare", "step_fast", "step", "servo"}
    assert set(speeds) == {f"{m}/{k}" for m in ("full", "reduced") for k in loops} and min(speeds.values()) > 0
    assert data["ratio_to_full_step_fast"]["full/step_fast"] == 1.0
    assert sum(row["default"] for row in data["sweep"]) == 2  # one per mechanism
    assert all(row["response_1ms_max"] is not None for row in data["sweep"])
    assert data["breakdown_us"]["stepSimulation"] > 0
    js = tmp_path / "b.json"
    assert cli.main(["bench-sim", "--quick", "--no-progress", "--json", str(js)]) == 0
    assert json.loads(js.read_text())["config"]["steps"] == data["config"]["steps"]


def test_cli_bench_sim_soak(capfd):
    assert cli.main(["bench-sim", "--soak", "3000", "--no-progress", "--json", "-"]) == 0
    captured = capfd.readouterr()
    data = json.loads(captured.out)
    assert data["physics_steps"] >= 3000 and data["mechanism"] == "reduced"
    assert data["closure_max_m"] <= 1e-5 and data["steps_above_threshold"] == 0
    assert "Closure soak" in captured.err


def test_cli_bench_env_reports_both_mechanisms(capsys):
    assert cli.main(["bench-env", "--steps", "5", "--repeats", "1"]) == 0
    text = capsys.readouterr().out
    assert "DeltaHaptic-v0" in text and "full" in text and "reduced" in text and "x full step_fast" in text

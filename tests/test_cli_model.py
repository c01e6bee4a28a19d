"""Paper torque table, the CLI subcommands and the model benchmark's quick mode."""

import json

import numpy as np
import pytest

from delta_gym import cli
from delta_gym.model.paper import PAPER_FORCES_N, TABLE_COLUMNS, table_at, torque_table
from delta_gym.model.statics import GravityCompensator
from delta_gym.report.paper import plot_paper_figures, read_table_csv, write_table_csv


@pytest.fixture(scope="module")
def table() -> np.ndarray:
    return torque_table()


def test_table_layout(table):
    assert table.dtype.names == TABLE_COLUMNS
    assert set(np.unique(table["force_n"])) == set(PAPER_FORCES_N)
    assert table["alpha_deg"].min() == 0.0 and table["alpha_deg"].max() == 10.0
    assert np.isfinite(np.column_stack([table[c] for c in TABLE_COLUMNS])).all()


def test_joints_2_and_3_equal(table):
    assert np.allclose(table["tau2_nm"], table["tau3_nm"], atol=1e-12)
    assert not np.allclose(table["tau1_nm"], table["tau2_nm"])


def test_matches_compensator(table):
    comp = GravityCompensator()
    assert np.allclose(table_at(table, 0.0, 0.0), comp.torque(np.zeros(3)), atol=1e-12)
    alpha = np.full(3, np.deg2rad(10.0))
    assert np.allclose(table_at(table, 5.0, 10.0), comp.torque(alpha, [0.0, 0.0, 5.0]), atol=1e-12)


def test_force_along_plus_z_adds_jt_f(table):
    """The force term is linear in F: tau(F) - tau(0) = J^T [0, 0, F]."""
    from delta_gym.model.kinematics import jacobian

    jz = jacobian(np.zeros(3))[2]  # dz/dalpha_i: row of J for z
    assert np.allclose(table_at(table, 3.0, 0.0) - table_at(table, 0.0, 0.0), 3.0 * jz, atol=1e-12)


def test_csv_roundtrip_and_overlay(table, tmp_path):
    path = write_table_csv(table, tmp_path / "t.csv")
    back = read_table_csv(path)
    for name in TABLE_COLUMNS:
        assert np.allclose(back[name], table[name], rtol=1e-8, atol=1e-12)
    sim = table[::10].copy()
    sim["tau1_nm"] += 0.01
    paths = plot_paper_figures(table, tmp_path / "figs", simulated_table=sim, simulated_label="PyBullet")
    assert len(paths) == 3 and all(p.stat().st_size > 5_000 for p in paths)


def test_cli_paper(tmp_path, capsys):
    assert cli.main(["paper", "--out", str(tmp_path)]) == 0
    for name in ("paper_torques.csv", "paper_fig_0N.png", "paper_fig_3N.png", "paper_fig_5N.png"):
        assert (tmp_path / name).exists()
    assert "-0.4370" in capsys.readouterr().out


def test_cli_workspace(tmp_path):
    assert cli.main(["workspace", "--out", str(tmp_path), "--resolution", "16", "--no-progress"]) == 0
    assert (tmp_path / "workspace.png").exists() and (tmp_path / "workspace_condition.png").exists()
    summary = json.loads((tmp_path / "workspace.json").read_text())
    assert summary["volume_cm3"] > 0 and summary["cube_edge_mm"] > 0


def test_cli_bench_model_quick(tmp_path):
    out = tmp_path / "bench.json"
    assert cli.main(["bench-model", "--quick", "--json", str(out)]) == 0
    record = json.loads(out.read_text())
    values = {r["name"]: r["value"] for r in record["results"]}
    assert all(np.isfinite(v) and v >= 0 for v in values.values())
    accuracy = {k: v for k, v in values.items() if "err" in k}
    assert len(accuracy) == 4 and max(accuracy.values()) < 1e-6


def test_cli_default_out_and_errors(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["paper"]) == 0
    assert (tmp_path / "out" / "paper" / "paper_torques.csv").exists()
    with pytest.raises(SystemExit):
        cli.main([])

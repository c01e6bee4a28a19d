"""Files and figures of the device validation (``delta-gym validate``): the Figs. 7-9 comparison as CSV
and PNGs, the workspace-gap figure and ``validation.json``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from rich.table import Table

from delta_gym.checks.suite import ValidationResult
from delta_gym.checks.validation import PaperComparison
from delta_gym.model.kinematics import forward_kinematics
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.report.style import JOINT_COLORS, use_agg


def write_validation(result: ValidationResult, out_dir: str | Path) -> dict:
    """Write every file of a validation into ``out_dir``; returns the summary with their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = write_paper_comparison(result.paper, out)
    files.append(plot_workspace_gap(result.gap, out / "workspace_gap.png"))
    summary = {**result.summary(), "files": [str(f) for f in files]}
    (out / "validation.json").write_text(json.dumps(summary, indent=2))
    return summary


def write_paper_comparison(result: PaperComparison, out_dir: Path) -> list[Path]:
    """CSV of both halves and one PNG per force, analytic solid, simulated dashed."""
    plt = use_agg()

    out_dir.mkdir(parents=True, exist_ok=True)
    rows = ["force_n,alpha_deg,tau1_analytic_nm,tau2_analytic_nm,tau3_analytic_nm,tau1_sim_nm,tau2_sim_nm,tau3_sim_nm"]
    files = []
    for fi, f in enumerate(result.forces_n):
        for ai, deg in enumerate(result.alpha_deg):
            vals = result.analytic_nm[fi][ai] + result.simulated_nm[fi][ai]
            rows.append(f"{f:g},{deg:g}," + ",".join(f"{v:.6f}" for v in vals))
        fig, ax = plt.subplots(figsize=(6, 4))
        colors = JOINT_COLORS
        for j in range(3):
            ax.plot(
                result.alpha_deg,
                [r[j] for r in result.analytic_nm[fi]],
                "-",
                color=colors[j],
                label=f"joint {j + 1} analytic (eq. 19)",
            )
            ax.plot(
                result.alpha_deg,
                [r[j] for r in result.simulated_nm[fi]],
                "--o",
                ms=3,
                color=colors[j],
                label=f"joint {j + 1} PyBullet holding",
            )
        ax.set_xlabel("alpha_1 = alpha_2 = alpha_3 (deg)")
        ax.set_ylabel("joint torque (N m)")
        ax.set_title(f"Fig. {7 + fi} reproduced: F = {f:g} N along Z")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = out_dir / f"fig{7 + fi}_F{f:g}N_analytic_vs_pybullet.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)
    csv = out_dir / "figs7-9_analytic_vs_pybullet.csv"
    csv.write_text("\n".join(rows) + "\n")
    return [csv, *files]


def plot_workspace_gap(gap: dict[str, np.ndarray], path: Path, params: DeltaParams = DEFAULT_PARAMS) -> Path:
    """Histogram of the per-joint gap and a map of its largest entry over the handle positions."""
    plt = use_agg()

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for j in range(3):
        axes[0].hist(1e3 * gap["model_gap_nm"][:, j], bins=60, alpha=0.5, label=f"joint {j + 1} (model)")
    if "sim_gap_nm" in gap:
        axes[0].hist(
            1e3 * gap["sim_gap_nm"].ravel(),
            bins=30,
            histtype="step",
            color="k",
            lw=1.5,
            label="all joints (PyBullet holding)",
        )
    axes[0].set_xlabel("analytic compensator - exact gravity torque (mN m)")
    axes[0].set_ylabel("poses")
    axes[0].legend(fontsize=7)
    pos = forward_kinematics(gap["model_poses"], params)
    worst = 1e3 * np.abs(gap["model_gap_nm"]).max(axis=1)
    sc = axes[1].scatter(1e3 * pos[:, 1], 1e3 * pos[:, 2], c=worst, s=3, cmap="viridis")
    axes[1].set_xlabel("y (mm)")
    axes[1].set_ylabel("z (mm)")
    axes[1].set_aspect("equal")
    axes[1].set_title("largest joint gap over the workspace (front view)")
    fig.colorbar(sc, ax=axes[1], label="mN m")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def validation_table(result: dict) -> Table:
    """A rich Table of the figures of ``delta_gym.validate.run_validation``."""
    c, s, w = result["closure"], result["statics"], result["workspace_gap_nm"]
    solver = result.get("solver") or {}
    title = "PyBullet device against the analytic model (friction-free drive)"
    if solver:
        title += f": {result.get('mechanism')} tree, {solver['iterations']} x {solver['inner_iterations']} sweeps"
    table = Table(title=title)
    table.add_column("check")
    table.add_column("value", justify="right")
    table.add_row(
        f"loop closure in fast motion ({c['duration_s']:g} s)",
        f"max {1e3 * c['max_closure_error_m']:.4f} mm, median {1e3 * c['median_closure_error_m']:.4f} mm",
    )
    table.add_row("  max handle speed", f"{c['max_handle_speed_mps']:.2f} m/s")
    table.add_row(
        f"static holding vs gravity_torque_truth ({s['n_poses']} poses)",
        f"max {1e3 * s['max_error_nm']:.4f} mN m, median {1e3 * s['median_error_nm']:.4f} mN m",
    )
    table.add_row("  paper compensator vs truth at those poses", f"max {1e3 * s['max_truth_vs_analytic_nm']:.2f} mN m")
    for force, per_joint in result["paper_max_diff_per_joint_nm"].items():
        fig = {"0": 7, "3": 8, "5": 9}.get(force)
        label = f"Fig. {fig}" if fig else "analytic vs simulated"
        table.add_row(
            f"{label}, F = {force} N: largest |analytic - simulated|",
            " / ".join(f"{1e3 * v:.2f}" for v in per_joint) + " mN m (joints 1/2/3)",
        )
    table.add_row(
        "workspace gap: compensator - truth (model)",
        f"max {1e3 * w['model_max_abs']:.2f} mN m, median {1e3 * w['model_median_abs']:.2f} mN m",
    )
    table.add_row("workspace gap: compensator - simulated holding", f"max {1e3 * w['sim_max_abs']:.2f} mN m")
    mech = result.get("mechanisms")
    if mech:
        for name in ("reduced", "full"):
            m, r = mech[name], mech[name]["response"]
            sv = m["solver"]
            label = f"{name} tree ({sv['iterations']} x {sv['inner_iterations']}"
            label += ", early exit off)" if sv["residual_threshold"] == 0 else ")"
            table.add_row(
                f"{label}: 1 ms response-inertia error vs M(alpha), {r['n_poses']} poses",
                f"max {100 * r['one_ms_max']:.2f} %, median {100 * r['one_ms_median']:.2f} % "
                f"(x20 step: max {100 * r['one_ms_large_step_max']:.2f} %)",
            )
            table.add_row("  20 ms response-inertia error", f"max {100 * r['twenty_ms_max']:.4f} %")
            table.add_row(
                "  open loop 0.5 s, spring hand: vs converged full tree",
                f"{1e3 * m['open_loop_vs_converged_full_at_0p5s_m']:.4f} mm at 0.5 s "
                f"(max {1e3 * m['open_loop_vs_converged_full_max_m']:.4f} mm)",
            )
            table.add_row(
                "  statics / closure (2 s reaches)",
                f"{1e3 * m['statics_max_error_nm']:.4f} mN m / {1e3 * m['closure_max_m']:.4f} mm",
            )
        table.add_row(
            "reduced vs full tree, same open-loop torques",
            f"max {1e3 * mech['reduced_vs_full_open_loop_max_m']:.4f} mm over "
            f"{1e3 * mech['open_loop_travel_m']:.0f} mm of travel",
        )
        mj = mech.get("mujoco")
        if mj is None:
            table.add_row("MuJoCo model", "not installed (pip install delta-gym[mujoco])")
        else:
            for name in ("reduced", "full"):
                r = mj[name]
                table.add_row(
                    f"MuJoCo model of the {name} tree: M(alpha) vs analytic, {mj['n_poses']} poses",
                    f"max {100 * r['inertia_vs_analytic_max']:.5f} %",
                )
                table.add_row(
                    f"  open loop {mj['duration_s']:g} s: vs the PyBullet default device",
                    f"{1e3 * r['open_loop_vs_pybullet_default_at_end_m']:.4f} mm at the end "
                    f"(max {1e3 * r['open_loop_vs_pybullet_default_max_m']:.4f} mm)",
                )
    return table

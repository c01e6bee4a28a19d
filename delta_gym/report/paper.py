"""Files and figures of the paper's Figs. 7-9 (``delta-gym paper``): the torque table as CSV and one
PNG per force; a second table of the same layout (e.g. holding torques measured in the PyBullet
simulation) can be drawn dashed in the same axes, like the paper's MATLAB/ADAMS pairs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rich.table import Table

from delta_gym.model.paper import (
    PAPER_ALPHA_RANGE_DEG,
    PAPER_FORCES_N,
    TABLE_COLUMNS,
    TABLE_DTYPE,
    table_at,
    torque_table,
)
from delta_gym.model.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.report.style import JOINT_COLORS, use_agg


def write_table_csv(table: np.ndarray, path: str | Path) -> Path:
    """Write a torque table as CSV with a header row."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = np.column_stack([table[name] for name in TABLE_COLUMNS])
    np.savetxt(path, cols, delimiter=",", header=",".join(TABLE_COLUMNS), comments="", fmt="%.9g")
    return path


def read_table_csv(path: str | Path) -> np.ndarray:
    """Read a table written by ``write_table_csv`` (or any CSV with the same columns)."""
    raw = np.genfromtxt(path, delimiter=",", names=True)
    table = np.empty(raw.shape, dtype=TABLE_DTYPE)
    for name in TABLE_COLUMNS:
        table[name] = raw[name]
    return table


def plot_paper_figures(
    analytic_table: np.ndarray,
    out_dir: str | Path,
    simulated_table: np.ndarray | None = None,
    simulated_label: str = "simulated",
) -> list[Path]:
    """One PNG per force, ``paper_fig_<F>N.png``: joints 1-3 against alpha (paper Figs. 7-9).

    Analytic curves are solid (joint 3 dotted on top of joint 2, which it overlaps); rows of
    ``simulated_table`` with the same force are drawn as dashed lines with markers.
    """
    plt = use_agg()

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    paper_fig = {0.0: 7, 3.0: 8, 5.0: 9}
    for force in np.unique(analytic_table["force_n"]):
        rows = analytic_table[analytic_table["force_n"] == force]
        fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=90)
        for j, (color, style) in enumerate(zip(JOINT_COLORS, ("-", "-", ":"), strict=True)):
            ax.plot(
                rows["alpha_deg"], rows[f"tau{j + 1}_nm"], style, color=color, lw=2, label=f"joint {j + 1} analytic"
            )
        if simulated_table is not None:
            sim = simulated_table[np.isclose(simulated_table["force_n"], force)]
            for j, color in enumerate(JOINT_COLORS):
                ax.plot(
                    sim["alpha_deg"],
                    sim[f"tau{j + 1}_nm"],
                    "--o",
                    color=color,
                    ms=3,
                    lw=1,
                    label=f"joint {j + 1} {simulated_label}",
                )
        fig_no = paper_fig.get(float(force))
        title = f"Gravity compensation, F = [0, 0, {force:g}] N" + (f" (paper Fig. {fig_no})" if fig_no else "")
        ax.set(xlabel="alpha_1 = alpha_2 = alpha_3 (deg)", ylabel="joint torque (N m)", title=title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=2 if simulated_table is not None else 1)
        fig.tight_layout()
        path = out / f"paper_fig_{force:g}N.png"
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)
    return paths


def write_paper(out_dir: str | Path, params: DeltaParams = DEFAULT_PARAMS) -> tuple[np.ndarray, dict[str, Path]]:
    """Compute the analytic table and write ``paper_torques.csv`` and the per-force PNGs into ``out_dir``."""
    table = torque_table(params)
    out = Path(out_dir)
    files = {"csv": write_table_csv(table, out / "paper_torques.csv")}
    for path in plot_paper_figures(table, out):
        files[path.stem] = path
    return table, files


def paper_table(torques: np.ndarray) -> Table:
    """The torques at 0 and 10 deg for each of the paper's forces."""
    table = Table(title="Gravity-compensation torques, alpha_1 = alpha_2 = alpha_3, F = [0, 0, F] on the hand")
    for col in ("F (N)", "alpha (deg)", "tau1 (N m)", "tau2 (N m)", "tau3 (N m)"):
        table.add_column(col, justify="right")
    for force in PAPER_FORCES_N:
        for alpha in PAPER_ALPHA_RANGE_DEG:
            tau = table_at(torques, force, alpha)
            table.add_row(f"{force:g}", f"{alpha:g}", *(f"{t:+.4f}" for t in tau))
    return table

"""The analytic half of the paper's Figs. 7-9: gravity-compensation torques along a symmetric path.

The paper's Table 1: alpha_1 = alpha_2 = alpha_3 swept from 0 to 10 deg, with a desired force
F = 0, 3 and 5 N "in the Z direction". Here F is the force the handle applies to the operator's hand
(the convention of ``GravityCompensator.torque``) and "along Z" means the +Z force vector [0, 0, F]
in the base frame (Z up): the handle pushes the hand upwards. The torques are eq. (19) of the paper,
T = dU/dalpha + J^T F, in N m.

The table is a structured numpy array with columns ``force_n, alpha_deg, tau1_nm, tau2_nm, tau3_nm``.
``plot_paper_figures`` draws one figure per force; a second table of the same layout (e.g. holding
torques measured in the PyBullet simulation) can be passed as ``simulated_table`` and is drawn dashed
in the same axes, like the paper's MATLAB/ADAMS pairs.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from delta_gym.params import DEFAULT_PARAMS, DeltaParams
from delta_gym.statics import GravityCompensator, LumpedMasses

#: The paper's forces (Table 1), N, applied along +Z.
PAPER_FORCES_N = (0.0, 3.0, 5.0)
#: The paper's symmetric joint path, deg.
PAPER_ALPHA_RANGE_DEG = (0.0, 10.0)
#: Column names of a torque table.
TABLE_COLUMNS = ("force_n", "alpha_deg", "tau1_nm", "tau2_nm", "tau3_nm")
TABLE_DTYPE = np.dtype([(name, float) for name in TABLE_COLUMNS])
JOINT_COLORS = ("tab:red", "tab:green", "tab:blue")  # the paper's JOINT 1R, 2G, 3B


def torque_table(
    params: DeltaParams = DEFAULT_PARAMS,
    masses: LumpedMasses | None = None,
    forces_n: Sequence[float] = PAPER_FORCES_N,
    alpha_range_deg: tuple[float, float] = PAPER_ALPHA_RANGE_DEG,
    n_alpha: int = 101,
) -> np.ndarray:
    """Compensator torques on alpha_1 = alpha_2 = alpha_3 for each force [0, 0, F]: one vectorised call.

    Returns a structured array (``TABLE_DTYPE``), rows ordered by force then alpha.
    """
    comp = GravityCompensator(params, masses)
    alpha_deg = np.linspace(*alpha_range_deg, n_alpha)
    force_col, alpha_col = (g.ravel() for g in np.meshgrid(np.asarray(forces_n, float), alpha_deg, indexing="ij"))
    alpha = np.repeat(np.deg2rad(alpha_col)[:, None], 3, axis=1)
    force = np.zeros((len(force_col), 3))
    force[:, 2] = force_col
    tau = comp.torque(alpha, force)
    table = np.empty(len(force_col), dtype=TABLE_DTYPE)
    table["force_n"], table["alpha_deg"] = force_col, alpha_col
    table["tau1_nm"], table["tau2_nm"], table["tau3_nm"] = tau[:, 0], tau[:, 1], tau[:, 2]
    return table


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


def table_at(table: np.ndarray, force_n: float, alpha_deg: float) -> np.ndarray:
    """The three torques (N m) of the row nearest (force_n, alpha_deg)."""
    rows = table[np.isclose(table["force_n"], force_n)]
    if len(rows) == 0:
        raise KeyError(f"no rows with force_n = {force_n}")
    row = rows[np.argmin(np.abs(rows["alpha_deg"] - alpha_deg))]
    return np.array([row["tau1_nm"], row["tau2_nm"], row["tau3_nm"]])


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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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


def run_paper(out_dir: str | Path, params: DeltaParams = DEFAULT_PARAMS) -> tuple[np.ndarray, dict[str, Path]]:
    """Compute the analytic table, write ``paper_torques.csv`` and the per-force PNGs into ``out_dir``."""
    table = torque_table(params)
    out = Path(out_dir)
    files = {"csv": write_table_csv(table, out / "paper_torques.csv")}
    for path in plot_paper_figures(table, out):
        files[path.stem] = path
    return table, files

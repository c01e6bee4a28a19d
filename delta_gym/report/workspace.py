"""Figures of the workspace analysis (``delta-gym workspace``): the paper's Fig. 4 and the cond(J) map."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from rich.table import Table

from delta_gym.model.workspace import WorkspaceResult
from delta_gym.report.style import save_png, use_agg


def _subsample(points: np.ndarray, max_points: int, seed: int = 0) -> np.ndarray:
    if len(points) <= max_points:
        return points
    idx = np.random.default_rng(seed).choice(len(points), size=max_points, replace=False)
    return points[idx]


def plot_workspace(result: WorkspaceResult, path: str | Path, max_points: int = 12_000) -> Path:
    """The paper's Fig. 4: 3D view, front (Y-Z), top (X-Y) and side (X-Z) views of the point cloud, mm.

    The points are coloured by x (distance from the base) so that the 3D shape reads on paper.
    """
    plt = use_agg()

    pts = 1e3 * _subsample(result.points_m, max_points)
    home = 1e3 * result.home_m
    kw = {"s": 1.0, "c": pts[:, 0], "cmap": "viridis", "linewidths": 0, "rasterized": True}
    fig = plt.figure(figsize=(10, 8.5), dpi=80)
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    ax3.scatter(pts[:, 0], pts[:, 1], pts[:, 2], **kw)
    ax3.set(xlabel="X (mm)", ylabel="Y (mm)", zlabel="Z (mm)", title="(a) 3D workspace")
    views = [
        (2, (1, 2), "(b) front view (Y-Z)"),
        (3, (0, 1), "(c) top view (X-Y)"),
        (4, (0, 2), "(d) side view (X-Z)"),
    ]
    for slot, (i, j), title in views:
        ax = fig.add_subplot(2, 2, slot)
        ax.scatter(pts[:, i], pts[:, j], **kw)
        ax.plot(home[i], home[j], "r+", ms=10, mew=2, label="home (alpha = 0)")
        ax.set(xlabel=f"{'XYZ'[i]} (mm)", ylabel=f"{'XYZ'[j]} (mm)", title=title, aspect="equal")
        ax.grid(alpha=0.3)
    fig.axes[1].legend(loc="upper right", fontsize=8)
    fig.suptitle(
        f"Usable workspace (joint sweep {result.joint_resolution}^3 over "
        f"[{math.degrees(result.params.alpha_min_rad):.0f}, {math.degrees(result.params.alpha_max_rad):.0f}] deg): "
        f"{result.volume_cm3:.0f} cm^3"
    )
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)
    return Path(path)


def plot_condition_map(result: WorkspaceResult, path: str | Path) -> Path:
    """cond(J) on three Cartesian slices through the home pose (x = x_home, z = 0, y = 0), mm.

    White is outside the usable workspace; the contours mark the well-conditioned thresholds, and the
    dashed outline is the inscribed cube (a square in each slice) and sphere (a circle).
    """
    plt = use_agg()
    from matplotlib.patches import Circle, Rectangle

    ax_m = result.grid_axes_m
    idx = [int(np.argmin(np.abs(a - h))) for a, h in zip(ax_m, result.home_m, strict=True)]
    cond = result.grid_condition
    slices = [
        (cond[idx[0], :, :], (1, 2), f"front slice x = {1e3 * ax_m[0][idx[0]]:.0f} mm (Y-Z)"),
        (cond[:, :, idx[2]], (0, 1), f"top slice z = {1e3 * ax_m[2][idx[2]]:.0f} mm (X-Y)"),
        (cond[:, idx[1], :], (0, 2), f"side slice y = {1e3 * ax_m[1][idx[1]]:.0f} mm (X-Z)"),
    ]
    vmax = float(np.nanmax(cond))
    thresholds = sorted(result.well_conditioned_fraction)
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.6), dpi=90, layout="constrained")
    image = None
    for ax, (data, (i, j), title) in zip(axes, slices, strict=True):
        xi, xj = 1e3 * ax_m[i], 1e3 * ax_m[j]
        image = ax.pcolormesh(xi, xj, data.T, cmap="viridis_r", vmin=1.0, vmax=vmax, shading="nearest")
        if np.isfinite(data).any():
            cs = ax.contour(xi, xj, data.T, levels=thresholds, colors="w", linewidths=1.0)
            ax.clabel(cs, fmt="%g", fontsize=8)
        hi, hj = 1e3 * result.home_m[i], 1e3 * result.home_m[j]
        half = 0.5e3 * result.cube_edge_m
        rad = 1e3 * result.sphere_radius_m
        ax.add_patch(Rectangle((hi - half, hj - half), 2 * half, 2 * half, fill=False, ec="r", ls="--"))
        ax.add_patch(Circle((hi, hj), rad, fill=False, ec="orange", ls="--"))
        ax.plot(hi, hj, "r+", ms=10, mew=2)
        ax.set(xlabel=f"{'XYZ'[i]} (mm)", ylabel=f"{'XYZ'[j]} (mm)", title=title, aspect="equal")
        ax.set(xlim=(xi[0], xi[-1]), ylim=(xj[0], xj[-1]))
    fig.colorbar(image, ax=axes, shrink=0.85, label="cond(J)")
    fracs = ", ".join(f"cond < {t:g}: {100 * f:.0f}%" for t, f in result.well_conditioned_fraction.items())
    fig.suptitle(
        f"Jacobian condition number on slices through the home pose (home: cond = {result.home_condition:.2f})\n"
        f"usable volume fractions {fracs}; dashed: inscribed cube {1e3 * result.cube_edge_m:.0f} mm (red), "
        f"sphere r = {1e3 * result.sphere_radius_m:.0f} mm (orange)"
    )
    save_png(fig, path)
    plt.close(fig)
    return Path(path)


def save_workspace_figures(result: WorkspaceResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``workspace.png`` (Fig. 4) and ``workspace_condition.png`` into ``out_dir``."""
    out = Path(out_dir)
    return {
        "workspace": plot_workspace(result, out / "workspace.png"),
        "condition": plot_condition_map(result, out / "workspace_condition.png"),
    }


def workspace_table(result: WorkspaceResult, joint_resolution: int) -> Table:
    """The workspace figures: volume, inscribed shapes, bounding box, conditioning."""
    summary = result.summary()
    res = joint_resolution
    table = Table(title=f"Usable workspace (joints {res}^3, cell {summary['cell_size_mm']:.2f} mm)")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    rows = [
        ("volume", f"{result.volume_cm3:,.0f} cm^3"),
        ("home position (alpha = 0)", f"x = {summary['home_x_mm']:.1f} mm, cond(J) = {result.home_condition:.3f}"),
        ("cube centred on home, edge", f"{summary['cube_edge_mm']:.1f} mm"),
        ("sphere centred on home, radius", f"{summary['sphere_radius_mm']:.1f} mm"),
        (
            "best cube on the X axis, edge",
            f"{summary['axis_cube_edge_mm']:.1f} mm at x = {summary['axis_cube_center_x_mm']:.0f} mm",
        ),
        (
            "best sphere on the X axis, radius",
            f"{summary['axis_sphere_radius_mm']:.1f} mm at x = {summary['axis_sphere_center_x_mm']:.0f} mm",
        ),
        ("bounding box x", f"{summary['bbox_x_min_mm']:.0f} .. {summary['bbox_x_max_mm']:.0f} mm"),
        ("bounding box y", f"{summary['bbox_y_min_mm']:.0f} .. {summary['bbox_y_max_mm']:.0f} mm"),
        ("bounding box z", f"{summary['bbox_z_min_mm']:.0f} .. {summary['bbox_z_max_mm']:.0f} mm"),
        (
            "cond(J) min / median / max",
            f"{result.condition_min:.2f} / {result.condition_median:.2f} / {result.condition_max:.2f}",
        ),
    ]
    fractions = result.well_conditioned_fraction.items()
    rows += [(f"volume fraction cond(J) < {t:g}", f"{100 * f:.1f} %") for t, f in fractions]
    rows.append(("joint-sweep poses usable", f"{100 * result.sweep_fraction_usable:.1f} %"))
    for name, value in rows:
        table.add_row(name, value)
    return table

"""The let-go guard by the device's friction (``delta-gym letgo-friction``): a table and a plot of each
controller's released-handle speed against the scale of the device's Coulomb friction."""

from __future__ import annotations

from pathlib import Path

from rich.table import Table

from delta_gym.report.style import save_png, use_agg

#: Bottom and top of the plot's log axis (mm/s); a point with a failed episode is drawn at the top.
PLOT_FLOOR_MMPS, PLOT_TOP_MMPS = 0.01, 1000.0


def _fmt(point: dict, guard_mmps: float) -> str:
    if point["failed"]:
        return "[red]failed[/red]"
    text = f"{point['letgo_mmps']:.3g}"
    return f"[red]{text}[/red]" if point["letgo_mmps"] > guard_mmps else text


def _models(identified: bool) -> str:
    if identified:
        return "the virtual force sensor holds the friction identified on each device"
    return "the controllers' models are the nominal device's"


def letgo_friction_table(results: dict[str, dict[float, dict]], guard_mmps: float, identified: bool = False) -> Table:
    """One row per controller, one column per friction scale; over the guard in red, "failed" where an
    episode failed. ``identified``: the sweep identified each device's friction first."""
    scales = sorted({s for per in results.values() for s in per})
    table = Table(
        title=f"Released handle's speed (mm/s) by the device's Coulomb friction (guard {guard_mmps:g} mm/s; "
        f"{_models(identified)})"
    )
    table.add_column("controller")
    for s in scales:
        table.add_column(f"x{s:g}", justify="right")
    for name, per in results.items():
        table.add_row(name, *(_fmt(per[s], guard_mmps) if s in per else "" for s in scales))
    return table


def _clip(v: float | None) -> float:
    return PLOT_TOP_MMPS if v is None else min(max(v, PLOT_FLOOR_MMPS), PLOT_TOP_MMPS)


def letgo_friction_png(
    results: dict[str, dict[float, dict]], path: str | Path, guard_mmps: float, identified: bool = False
) -> Path:
    """Let-go speed (log scale) against the friction scale, one line per controller with its 95 %
    interval as a band (a point with a failed episode at the top, as a cross); the guard a dashed line,
    the nominal device a dotted one."""
    plt = use_agg()
    legend_in = 0.15 * (len(results) + 1) + 0.05
    height = 4.0 + legend_in
    fig, ax = plt.subplots(figsize=(7.0, height))
    for name, per in results.items():
        scales = sorted(per)
        mean = [_clip(per[s]["letgo_mmps"]) for s in scales]
        lo = [_clip(per[s]["ci95"][0] if per[s]["ci95"] else None) for s in scales]
        hi = [_clip(per[s]["ci95"][1] if per[s]["ci95"] else None) for s in scales]
        (line,) = ax.plot(scales, mean, "o-", ms=4, label=name)
        ax.fill_between(scales, lo, hi, color=line.get_color(), alpha=0.08, lw=0)
        failed = [s for s in scales if per[s]["failed"]]
        ax.plot(failed, [PLOT_TOP_MMPS] * len(failed), "x", ms=8, color=line.get_color())
    ax.axhline(guard_mmps, ls="--", lw=1, color="black", label=f"let-go guard ({guard_mmps:g} mm/s)")
    ax.axvline(1.0, ls=":", lw=1, color="black")
    ax.set_yscale("log")
    ax.set_ylim(PLOT_FLOOR_MMPS, PLOT_TOP_MMPS * 1.5)
    models = "the sensor's friction identified on each" if identified else "the models keep the nominal"
    ax.set_xlabel(f"device's Coulomb friction / nominal ({models})")
    ax.set_ylabel("released handle's speed (mm/s)")
    fig.legend(*ax.get_legend_handles_labels(), loc="lower center", ncol=1, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, legend_in / height, 1, 1))
    out = save_png(fig, path, dpi=110)
    plt.close(fig)
    return out

"""The let-go guard by the device's friction (``delta-gym letgo-friction``): a table and a plot of each
controller's released-handle speed against the scale of the device's Coulomb friction."""

from __future__ import annotations

import math
from pathlib import Path

from rich.table import Table

from delta_gym.report.style import save_png, use_agg

#: {controller: {friction scale: {"letgo_mmps": mm/s, "ci95": [lo, hi]}}}
LetGoByFriction = dict[str, dict[float, dict]]
#: Top of the plot (mm/s): a failed episode's infinite speed is drawn there.
PLOT_TOP_MMPS = 1000.0


def _fmt(mmps: float, guard_mmps: float) -> str:
    text = "failed" if math.isinf(mmps) else f"{mmps:.3g}"
    return f"[red]{text}[/red]" if mmps > guard_mmps else text


def letgo_friction_table(results: LetGoByFriction, guard_mmps: float) -> Table:
    """One row per controller, one column per friction scale; over the guard in red."""
    scales = sorted({s for per in results.values() for s in per})
    table = Table(
        title=f"Released handle's speed (mm/s) by the device's Coulomb friction (guard {guard_mmps:g} mm/s; "
        "the controllers' models are the nominal device's)"
    )
    table.add_column("controller")
    for s in scales:
        table.add_column(f"x{s:g}", justify="right")
    for name, per in results.items():
        table.add_row(name, *(_fmt(per[s]["letgo_mmps"], guard_mmps) if s in per else "" for s in scales))
    return table


def letgo_friction_png(results: LetGoByFriction, path: str | Path, guard_mmps: float) -> Path:
    """Let-go speed (log scale) against the friction scale, one line per controller with its 95 %
    interval as a band (a failed episode at the top); the guard a dashed line, the nominal device a
    dotted one."""
    plt = use_agg()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for name, per in results.items():
        scales = sorted(per)
        mean, lo, hi = (
            [min(v, PLOT_TOP_MMPS) for v in values]
            for values in (
                [per[s]["letgo_mmps"] for s in scales],
                [per[s]["ci95"][0] for s in scales],
                [per[s]["ci95"][1] for s in scales],
            )
        )
        (line,) = ax.plot(scales, mean, "o-", ms=4, label=name)
        ax.fill_between(scales, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
    ax.axhline(guard_mmps, ls="--", lw=1, color="black", label=f"let-go guard ({guard_mmps:g} mm/s)")
    ax.axvline(1.0, ls=":", lw=1, color="black")
    ax.set_yscale("log")
    ax.set_xlabel("device's Coulomb friction / nominal (the models keep the nominal)")
    ax.set_ylabel("released handle's speed (mm/s)")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    out = save_png(fig, path, dpi=110)
    plt.close(fig)
    return out

"""The buzz scan behind the Z-width (``delta-gym zwidth-scan``): a table and a plot of the buzz against
the wall stiffness, per controller and wall damping, with the stability limit."""

from __future__ import annotations

import math
from pathlib import Path

from rich.table import Table

from delta_gym.report.style import save_png, use_agg

#: {controller name: {damping (N s/m): [buzz (N) per stiffness]}}
Scans = dict[str, dict[float, list[float]]]


def _fmt(buzz: float, limit: float) -> str:
    if math.isinf(buzz):
        return "[red]off wall[/red]"
    text = f"{buzz:.3f}"
    return f"[red]{text}[/red]" if buzz > limit else text


def buzz_scan_table(scans: Scans, stiffnesses_npm: list[float], limit_n: float) -> Table:
    """One row per controller and damping, one column per stiffness; buzz over the limit in red."""
    table = Table(title=f"Buzz of the tapped wall (N, RMS above 20 Hz; stable at or below {limit_n:g} N)")
    table.add_column("controller")
    table.add_column("b (N s/m)", justify="right")
    for k in stiffnesses_npm:
        table.add_column(f"{k:,.0f} N/m", justify="right")
    for name, per_damping in scans.items():
        for b, buzz in per_damping.items():
            table.add_row(name, f"{b:g}", *(_fmt(v, limit_n) for v in buzz))
    return table


def buzz_scan_png(scans: Scans, stiffnesses_npm: list[float], limit_n: float, path: str | Path) -> Path:
    """Buzz against stiffness, one panel per damping, one line per controller; off-wall taps at the top."""
    plt = use_agg()
    dampings = sorted({b for per in scans.values() for b in per})
    fig, axes = plt.subplots(1, len(dampings), figsize=(5.2 * len(dampings), 3.6), squeeze=False)
    finite = [v for per in scans.values() for buzz in per.values() for v in buzz if math.isfinite(v)]
    top = max([2.0 * limit_n, *finite]) * 1.1
    for ax, b in zip(axes[0], dampings, strict=True):
        for name, per in scans.items():
            if b in per:
                ax.plot(stiffnesses_npm, [min(v, top) for v in per[b]], "o-", ms=4, label=name)
        ax.axhline(limit_n, ls="--", color="black", lw=1, label="stability limit")
        ax.set_xlabel("wall stiffness (N/m)")
        ax.set_ylabel("buzz of the settled holds (N)")
        ax.set_ylim(0.0, top)
        ax.set_title(f"wall damping {b:g} N s/m", fontsize=9)
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    out = save_png(fig, path, dpi=110)
    plt.close(fig)
    return out


def _npm(k: float) -> str:
    return "inf" if math.isinf(k) else f"{k:,.0f}"


def z_width_depth_table(spread: dict[str, dict[float, dict]]) -> Table:
    """One row per controller and damping: the Z-width (N/m) with the taps at each depth, and pooled
    over every depth in one episode."""
    first = next(iter(spread.values()))
    depths = list(next(iter(first.values()))["depths"])
    table = Table(title="Z-width by tap depth (N/m; the stiffest wall that held, bisection as in the benchmark)")
    table.add_column("controller")
    table.add_column("b (N s/m)", justify="right")
    for d in depths:
        table.add_column(f"{1e3 * d:g} mm", justify="right")
    table.add_column("min-max", justify="right")
    table.add_column("pooled", justify="right")
    for name, per_damping in spread.items():
        for b, got in per_damping.items():
            los = [lo for lo, _ in got["depths"].values()]
            table.add_row(
                name,
                f"{b:g}",
                *(_npm(lo) for lo in los),
                f"{_npm(min(los))}-{_npm(max(los))}",
                f"[bold]{_npm(got['pooled'][0])}[/bold]",
            )
    return table


def z_width_depth_png(spread: dict[str, dict[float, dict]], path: str | Path) -> Path:
    """Z-width per tap depth (dots) and pooled over the depths (a bar), one panel per damping, one
    column of dots per controller, on a log axis."""
    plt = use_agg()
    names = list(spread)
    dampings = sorted({b for per in spread.values() for b in per})
    fig, axes = plt.subplots(1, len(dampings), figsize=(5.2 * len(dampings), 3.8), squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, b in zip(axes[0], dampings, strict=True):
        for i, name in enumerate(names):
            got = spread[name].get(b)
            if got is None:
                continue
            c = colors[i % len(colors)]
            ax.bar(i, got["pooled"][0], width=0.6, color=c, alpha=0.35, label=f"{i + 1}: {name}")
            los = [lo for lo, _ in got["depths"].values()]
            ax.plot([i] * len(los), los, "o", ms=5, color=c, mec="black", mew=0.5)
        ax.set_yscale("log")
        ax.set_xticks(range(len(names)), [str(i + 1) for i in range(len(names))])
        ax.set_xlabel("controller (legend)")
        ax.set_ylabel("Z-width (N/m)")
        ax.set_title(f"wall damping {b:g} N s/m: dots one tap depth each, bar all depths pooled", fontsize=8)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=1, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.06 * len(names), 1, 1))
    out = save_png(fig, path, dpi=110)
    plt.close(fig)
    return out

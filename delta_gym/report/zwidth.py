"""What lies behind a Z-width: the buzz scan (``delta-gym zwidth-scan``), a table and a plot of the
buzz against the wall stiffness, per controller and wall damping, with the stability limit; and the
Z-width by tap depth (``delta-gym zwidth-depths``), a table and a plot of its spread over the taps'
contact equilibria."""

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


def z_width_depth_table(spread: dict[str, dict[float, dict]], wall: str = "floor") -> Table:
    """One row per controller and damping: the Z-width (N/m) with the taps at each depth, their range,
    their median with its bootstrap interval, and pooled over every depth in one episode."""
    first = next(iter(spread.values()))
    depths = list(next(iter(first.values()))["depths"])
    table = Table(
        title=f"Z-width by tap depth into a {wall} (N/m; the stiffest wall that held, bisection as in the benchmark)"
    )
    table.add_column("controller")
    table.add_column("b (N s/m)", justify="right")
    for d in depths:
        table.add_column(f"{1e3 * d:g} mm", justify="right")
    table.add_column("min-max", justify="right")
    table.add_column("median (95 % interval)", justify="right")
    table.add_column("pooled", justify="right")
    for name, per_damping in spread.items():
        for b, got in per_damping.items():
            los = [lo for lo, _ in got["depths"].values()]
            table.add_row(
                name,
                f"{b:g}",
                *(_npm(lo) for lo in los),
                f"{_npm(min(los))}-{_npm(max(los))}",
                f"{_npm(got['median'])} ({_npm(got['median_ci95'][0])}-{_npm(got['median_ci95'][1])})",
                f"[bold]{_npm(got['pooled'][0])}[/bold]",
            )
    return table


def z_width_depth_png(
    spread: dict[str, dict[float, dict]], path: str | Path, benchmark_depth_m: float | None = 0.010, wall: str = "floor"
) -> Path:
    """Z-width against the tap depth, one line per controller (dashed at the same colour: pooled over
    every depth; equal lines show as one inside another), one panel per damping; the benchmark's own
    depth a dotted vertical line."""
    plt = use_agg()
    names = list(spread)
    dampings = sorted({b for per in spread.values() for b in per})
    legend_in = 0.17 * (len(names) + 2) + 0.2
    height = 3.4 + legend_in
    fig, axes = plt.subplots(1, len(dampings), figsize=(5.2 * len(dampings), height), squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, b in zip(axes[0], dampings, strict=True):
        for i, name in enumerate(names):
            got = spread[name].get(b)
            if got is None:
                continue
            c = colors[i % len(colors)]
            depths_mm = [1e3 * d for d in got["depths"]]
            # Earlier lines wider and under the later ones, so that equal lines show as a halo.
            wide = (len(names) - 1 - i) / max(len(names) - 1, 1)
            ax.plot(
                depths_mm,
                [lo for lo, _ in got["depths"].values()],
                "o-",
                ms=4 + 4 * wide,
                lw=1.0 + 3.0 * wide,
                color=c,
                zorder=2 + i,
                label=name,
            )
            ax.axhline(got["pooled"][0], ls="--", lw=1, color=c)
        if benchmark_depth_m is not None:
            ax.axvline(1e3 * benchmark_depth_m, ls=":", lw=1, color="black")
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel(f"tap depth into the {wall} (mm)")
        ax.set_ylabel("Z-width (N/m)")
        ax.set_title(f"wall damping {b:g} N s/m", fontsize=9)
    handles, labels = axes[0][0].get_legend_handles_labels()
    extra = [(plt.Line2D([], [], ls="--", lw=1, color="0.4"), "pooled over every depth (one episode)")]
    if benchmark_depth_m is not None:
        extra.append(
            (plt.Line2D([], [], ls=":", lw=1, color="black"), f"the benchmark's depth ({1e3 * benchmark_depth_m:g} mm)")
        )
    for h, lab in extra:
        handles.append(h)
        labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=1, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, legend_in / height, 1, 1))
    out = save_png(fig, path, dpi=110)
    plt.close(fig)
    return out

"""Table, files and figures of the compensation benchmark (``delta-gym bench``).

The figures give every controller one colour (``controller_colors``), the same in the bar panels
and in the time series; the exact statics (an oracle) are drawn as a dashed line, the bound the
others are measured against, not as a bar. Each bar panel names its quantity and unit on the y
axis and says in its title whether its scale is logarithmic or linear; the ``none`` bar, an order
of magnitude above the others, is cut at the top of the panel and labelled with its value. A black
line on a bar spans its 95 % interval over the episodes.
"""

from __future__ import annotations

import csv
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
from rich.table import Table

from delta_gym.bench.compensation import BenchConfig
from delta_gym.report.style import use_agg

#: (result key, short column label, axis label with unit, logarithmic panel)
BENCHMARK_METRICS = [
    ("static_force_mean_n", "static F mean", "static force, mean (N)", True),
    ("static_force_max_n", "static F max", "static force, max (N)", True),
    ("torque_error_mean_mnm", "torque err mean", "torque error vs exact gravity, mean (mN m)", True),
    ("free_slow_rms_n", "slow RMS", "felt force RMS, slow reaches (N)", False),
    ("free_slow_peak_n", "slow peak", "felt force peak, slow reaches (N)", False),
    ("free_fast_rms_n", "fast RMS", "felt force RMS, fast reaches (N)", False),
    ("free_fast_peak_n", "fast peak", "felt force peak, fast reaches (N)", False),
    ("free_fast_apparent_mass_kg", "app. mass", "apparent mass, fast reaches (kg)", False),
    ("drift_mmps", "drift", "released-handle drift (mm/s)", True),
    ("wall_rms_n", "wall RMS", "wall force error RMS (N)", False),
]
#: (result key, column label) of the table, as before (labels with units).
BENCHMARK_COLUMNS = [
    (k, f"{short} {axis.rsplit('(', 1)[1].rstrip(')').replace(' ', '')}") for k, short, axis, _ in BENCHMARK_METRICS
]
#: The two tables the terminal shows (each fits 100 columns with full controller names).
TABLE_GROUPS = (
    (
        "statics, drift and wall",
        ["static_force_mean_n", "static_force_max_n", "torque_error_mean_mnm", "drift_mmps", "wall_rms_n"],
    ),
    (
        "free space",
        ["free_slow_rms_n", "free_slow_peak_n", "free_fast_rms_n", "free_fast_peak_n", "free_fast_apparent_mass_kg"],
    ),
)
#: Fixed colours of the standard controllers; others (residuals) take the next free ones.
KNOWN_COLORS = {
    "none": "tab:gray",
    "analytic": "tab:blue",
    "calibrated": "tab:orange",
    "exact-statics": "black",
    "calibrated+feedforward": "tab:green",
}
EXTRA_COLORS = (
    "tab:red",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:olive",
    "tab:cyan",
    "navy",
    "gold",
    "teal",
    "magenta",
    "lime",
    "maroon",
    "darkgreen",
    "slateblue",
    "chocolate",
    "crimson",
)
BOUND = "exact-statics"


def controller_colors(names: list[str]) -> dict[str, str]:
    """One colour per controller name, the same in every figure of a run."""
    colors, extra = {}, iter(EXTRA_COLORS * 4)
    for name in names:
        colors[name] = KNOWN_COLORS.get(name) or next(extra)
    return colors


def _fmt(key: str, value: float) -> str:
    if value == np.inf:  # a mean over episodes one of which failed
        return "failed"
    if not np.isfinite(value):
        return "n/a"
    return f"{value:.1f}" if key in ("torque_error_mean_mnm", "drift_mmps") and value >= 10 else f"{value:.3f}"


def benchmark_tables(results: list[dict], cfg: BenchConfig) -> list[Table]:
    """The results as two tables (statics/drift/wall, free space), controller names never cut."""
    extra, zcols = extended_columns(results), zwidth_columns(results)
    labels = dict(BENCHMARK_COLUMNS + extra + zcols)
    width = max([len("controller"), *(len(r["controller"]) for r in results)])
    groups = list(TABLE_GROUPS)
    for k in range(0, len(extra), 5):  # the extended world, five columns a table
        groups.append(("extended world", [key for key, _ in extra[k : k + 5]]))
    for k in range(0, len(zcols), 5):
        groups.append(("Z-width, largest passive wall stiffness", [key for key, _ in zcols[k : k + 5]]))
    ztypes = {key for key, _ in zcols}
    tables = []
    for title, keys in groups:
        table = Table(
            title=f"Compensation quality: {title} (held-out seeds from {cfg.seed_base}; {cfg.episodes} per speed)",
            caption=INTERVALS_CAPTION,
        )
        table.add_column("controller", no_wrap=True, min_width=width)
        for key in keys:
            table.add_column(labels[key], justify="right", max_width=11)
        for r in results:
            table.add_row(r["controller"], *[f"{r[k]:,.0f}" if k in ztypes else _fmt(k, r[k]) for k in keys])
        tables.append(table)
    return tables


#: Where the intervals are, under every terminal table.
INTERVALS_CAPTION = "95 % intervals over episodes: benchmark.md, benchmark.json (ci95), benchmark.csv (*_ci95_lo/hi)"


#: Columns of the extended world (``BenchConfig.extended``), shown when the results carry them.
EXTENDED_COLUMNS = [
    ("free_flick_rms_n", "flick RMS N"),
    ("free_long_rms_n", "long RMS N"),
    ("wall_front_rms_n", "front wall N"),
    ("wall_tilted_rms_n", "tilted wall N"),
    ("wall_stiff_rms_n", "stiff wall N"),
    ("letgo_drift_mmps", "let-go mm/s"),
]


def zwidth_columns(results: list[dict]) -> list[tuple[str, str]]:
    """The Z-width columns the results carry (one per wall damping), as (key, label)."""
    keys = [k for k in results[0] if k.startswith("zwidth_b")] if results else []
    return [(k, f"Z-width b={k[len('zwidth_b') : -len('_npm')]} N/m") for k in keys]


def extended_columns(results: list[dict]) -> list[tuple[str, str]]:
    return [(k, label) for k, label in EXTENDED_COLUMNS if results and k in results[0]]


def benchmark_table(results: list[dict], cfg: BenchConfig) -> Table:
    """Every column in one table (wide: for files and wide terminals; ``benchmark_tables`` splits it
    into tables of 100 columns): BENCHMARK_COLUMNS, the extended world's and the Z-width ones."""
    table = Table(
        title=f"Compensation quality (held-out seeds from {cfg.seed_base}; {cfg.episodes} episodes per speed)"
    )
    table.add_column("controller", no_wrap=True)
    cols, zcols = BENCHMARK_COLUMNS + extended_columns(results), zwidth_columns(results)
    for _, label in cols + zcols:
        table.add_column(label, justify="right")
    for r in results:
        cells = [_fmt(k, r[k]) for k, _ in cols]
        table.add_row(r["controller"], *cells, *(f"{r[k]:,.0f}" for k, _ in zcols))
    return table


def _cell(key: str, value: float, ci: list[float] | None, zwidth: bool) -> str:
    fmt = (lambda v: f"{v:,.0f}" if np.isfinite(v) else "inf") if zwidth else (lambda v: _fmt(key, v))
    if ci is None or ci[0] == ci[1] == value:
        return fmt(value)
    return f"{fmt(value)} ({fmt(ci[0])}-{fmt(ci[1])})"


def benchmark_markdown(results: list[dict], cfg: BenchConfig) -> str:
    """Every column as Markdown tables, each value with its 95 % interval ("value
    (lo-hi)"; Z-width: the bisection's bracket), in the groups of the terminal tables."""
    extra, zcols = extended_columns(results), zwidth_columns(results)
    labels = dict(BENCHMARK_COLUMNS + extra + zcols)
    groups = [*TABLE_GROUPS, ("extended world", [k for k, _ in extra]), ("Z-width", [k for k, _ in zcols])]
    lines = [
        f"Held-out seeds from {cfg.seed_base:,}; {cfg.episodes} episodes per speed class, {cfg.wall_episodes} per "
        f"wall, {cfg.letgo_count} let-go episodes. In parentheses: 95 % bootstrap intervals over the episodes "
        "(static rows: over the grid points); Z-width: the bisection's bracket.",
    ]
    for title, keys in groups:
        if not keys:
            continue
        lines += ["", f"**{title}**", "", "| controller | " + " | ".join(labels[k] for k in keys) + " |"]
        lines.append("|---|" + "---:|" * len(keys))
        for r in results:
            ci = r.get("ci95", {})
            cells = [_cell(k, r[k], ci.get(k), k.startswith("zwidth_b")) for k in keys]
            lines.append(f"| {r['controller']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_benchmark(results: list[dict], cfg: BenchConfig, out_dir: str | Path) -> list[Path]:
    """``benchmark.json`` (config and results), ``benchmark.csv``, ``benchmark.md`` (the tables
    with their intervals) and the two figures."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "benchmark.json").write_text(json.dumps({"config": asdict(cfg), "results": results}, indent=2))
    with (out / "benchmark.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        keys = [k for k in results[0] if k not in ("series", "ci95")]
        ci_keys = list(results[0].get("ci95", {}))
        w.writerow(keys + [f"{k}_ci95_{end}" for k in ci_keys for end in ("lo", "hi")])
        for r in results:
            w.writerow([r[k] for k in keys] + [v for k in ci_keys for v in r["ci95"][k]])
    (out / "benchmark.md").write_text(benchmark_markdown(results, cfg))
    plot_benchmark(results, out)
    names = ("benchmark.json", "benchmark.csv", "benchmark.md", "benchmark_bars.png", "benchmark_timeseries.png")
    return [out / name for name in names]


def _bar_panel(ax, results: list[dict], key: str, axis_label: str, log: bool, colors: dict[str, str]) -> None:
    bars = [r for r in results if r["controller"] != BOUND]
    bound = next((r[key] for r in results if r["controller"] == BOUND), None)
    names = [r["controller"] for r in bars]
    vals = np.array([r[key] for r in bars], dtype=float)
    others = [v for r, v in zip(bars, vals, strict=True) if r["controller"] != "none" and np.isfinite(v)]
    x = np.arange(len(bars))
    top = max(others + ([bound] if bound is not None and np.isfinite(bound) else []), default=1.0)
    ceiling = top * (3.0 if log else 1.35)
    shown = np.minimum(np.nan_to_num(vals, nan=0.0), ceiling)
    ax.bar(x, shown, color=[colors[n] for n in names], width=0.7)
    for xi, r, v in zip(x, bars, vals, strict=True):  # the 95 % interval, where there is one to draw
        ci = r.get("ci95", {}).get(key)
        if ci is not None and np.isfinite(v) and v <= ceiling and ci[0] < ci[1] and np.isfinite(ci).all():
            ax.plot([xi, xi], [max(ci[0], 1e-12) if log else ci[0], min(ci[1], ceiling)], color="black", lw=1.0)
    for xi, v, s in zip(x, vals, shown, strict=True):
        if np.isfinite(v) and v > s:  # the none bar: cut at the top, its value written on it
            y = s / 1.15 if log else 0.97 * s
            ax.text(
                xi, y, f"{v:.3g} \u2191", ha="center", va="top", rotation=90, fontsize=7, color="white", weight="bold"
            )
    if bound is not None and np.isfinite(bound) and bound > 0:
        ax.axhline(bound, color=colors.get(BOUND, "black"), ls="--", lw=1.2, label="exact statics (oracle)")
    ax.set_xticks(x, [str(k + 1) for k in range(len(names))], fontsize=6)  # the legend's numbers
    ax.set_ylabel(axis_label, fontsize=8)
    if log:
        positive = [v for v in [*others, bound or 0.0] if v and v > 0]
        ax.set_yscale("log")
        ax.set_ylim(min(positive, default=1e-3) / 3.0, ceiling)
        ax.set_title("log scale", fontsize=8, loc="right", color="dimgray")
    else:
        ax.set_ylim(0.0, ceiling)
        ax.set_title("linear scale", fontsize=8, loc="right", color="dimgray")
    ax.tick_params(axis="y", labelsize=7)


def plot_benchmark(results: list[dict], out: Path) -> None:
    """``benchmark_bars.png`` (one panel per metric) and ``benchmark_timeseries.png``."""
    plt = use_agg()

    colors = controller_colors([r["controller"] for r in results])
    bars = [r["controller"] for r in results if r["controller"] != BOUND]
    ncol = 3
    legend_in = 0.25 * -(-(len(bars) + 1) // ncol)  # the legend's height: a quarter inch a row
    height_in = 6.0 + legend_in
    fig, axes = plt.subplots(2, 5, figsize=(18, height_in))
    for ax, (key, _, axis_label, log) in zip(axes.ravel(), BENCHMARK_METRICS, strict=True):
        _bar_panel(ax, results, key, axis_label, log, colors)
    # Bars are numbered on the x axes; the legend says which controller each number is.
    handles = [plt.Rectangle((0, 0), 1, 1, color=colors[name]) for name in bars]
    labels = [f"{k + 1}  {name}" for k, name in enumerate(bars)]
    handles.append(plt.Line2D([0], [0], color=colors.get(BOUND, "black"), ls="--"))
    labels.append("exact statics (oracle): dashed line")
    fig.legend(handles, labels, loc="upper center", ncol=ncol, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.98 - legend_in / height_in))
    fig.savefig(out / "benchmark_bars.png", dpi=100)
    plt.close(fig)

    shown = [r for r in results if r["series"] and r["controller"] != "none"]
    legend_rows = -(-len(shown) // 2)
    fig, ax = plt.subplots(figsize=(10, 3.8 + 0.19 * legend_rows))
    for r in results:
        s = r["series"]
        if s and r["controller"] != "none":
            f = np.linalg.norm(np.asarray(s["felt_force_n"]), axis=1)
            bound = r["controller"] == BOUND
            ax.plot(
                s["time_s"],
                f,
                label=r["controller"] + (" (oracle)" if bound else ""),
                color=colors[r["controller"]],
                lw=1.2 if bound else 1.0,
                ls="--" if bound else "-",
            )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("|felt force| (N)")
    ax.set_title("Felt force during one held-out fast reaching motion (none, off scale, not shown)")
    ax.legend(fontsize=8, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.2), frameon=False)  # off the curves
    fig.tight_layout()
    fig.savefig(out / "benchmark_timeseries.png", dpi=100)
    plt.close(fig)


#: (controller, metric, value in A, value in B, relative difference, A inside B's 95 % interval)
Difference = tuple[str, str, float, float, float, bool]


def compare_benchmarks(a: list[dict], b: list[dict]) -> tuple[list[Difference], int]:
    """Every metric of two benchmark runs of the same controllers (two machines, two numerics):
    ``(controller, metric, a, b, relative difference, inside b's 95 % interval)`` for those that
    differ, and the number that are identical."""
    rows, same = [], 0
    for ra, rb in zip(a, b, strict=True):
        if ra["controller"] != rb["controller"]:
            raise ValueError(f"different controllers: {ra['controller']!r} and {rb['controller']!r}")
        for key, ci in rb.get("ci95", {}).items():
            va, vb = float(ra[key]), float(rb[key])
            if va == vb or (np.isnan(va) and np.isnan(vb)):
                same += 1
                continue
            rel = abs(va - vb) / max(abs(va), abs(vb)) if np.isfinite(va) and np.isfinite(vb) else float("inf")
            rows.append((ra["controller"], key, va, vb, rel, bool(ci[0] <= va <= ci[1])))
    return rows, same


def comparison_table(rows: list[Difference], same: int, labels: tuple[str, str]) -> Table:
    """``compare_benchmarks``' differences as a table, the largest relative difference first."""
    table = Table(title=f"{len(rows)} metrics differ, {same} are identical ({labels[0]} against {labels[1]})")
    for name, justify in (("controller", "left"), ("metric", "left"), (labels[0], "right"), (labels[1], "right")):
        table.add_column(name, justify=justify, no_wrap=True)
    table.add_column("rel. diff.", justify="right")
    table.add_column(f"in {labels[1]}'s 95 % CI", justify="center")
    for ctrl, key, va, vb, rel, inside in sorted(rows, key=lambda r: -r[4]):
        table.add_row(ctrl, key, f"{va:.4g}", f"{vb:.4g}", f"{rel:.1e}", "yes" if inside else "no")
    return table

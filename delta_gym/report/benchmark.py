"""Table, files and figures of the compensation benchmark (``delta-gym bench``)."""

from __future__ import annotations

import csv
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
from rich.table import Table

from delta_gym.bench.compensation import BenchConfig
from delta_gym.report.style import use_agg

BENCHMARK_COLUMNS = [
    ("static_force_mean_n", "static F mean N"),
    ("static_force_max_n", "static F max N"),
    ("torque_error_mean_mnm", "torque err mean mNm"),
    ("free_slow_rms_n", "slow RMS N"),
    ("free_slow_peak_n", "slow peak N"),
    ("free_fast_rms_n", "fast RMS N"),
    ("free_fast_peak_n", "fast peak N"),
    ("free_fast_apparent_mass_kg", "app. mass kg"),
    ("drift_mmps", "drift mm/s"),
    ("wall_rms_n", "wall RMS N"),
]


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
    """One row per controller, the columns of BENCHMARK_COLUMNS and the Z-width ones."""
    table = Table(
        title=f"Compensation quality (held-out seeds from {cfg.seed_base}; {cfg.episodes} episodes per speed)"
    )
    table.add_column("controller")
    cols, zcols = BENCHMARK_COLUMNS + extended_columns(results), zwidth_columns(results)
    for _, label in cols + zcols:
        table.add_column(label, justify="right")
    for r in results:
        cells = [f"{r[k]:.3f}" if k != "torque_error_mean_mnm" else f"{r[k]:.1f}" for k, _ in cols]
        table.add_row(r["controller"], *cells, *(f"{r[k]:,.0f}" for k, _ in zcols))
    return table


def write_benchmark(results: list[dict], cfg: BenchConfig, out_dir: str | Path) -> list[Path]:
    """``benchmark.json`` (config and results), ``benchmark.csv`` and the two figures."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "benchmark.json").write_text(json.dumps({"config": asdict(cfg), "results": results}, indent=2))
    with (out / "benchmark.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        keys = [k for k in results[0] if k != "series"]
        w.writerow(keys)
        for r in results:
            w.writerow([r[k] for k in keys])
    plot_benchmark(results, out)
    return [
        out / name for name in ("benchmark.json", "benchmark.csv", "benchmark_bars.png", "benchmark_timeseries.png")
    ]


def plot_benchmark(results: list[dict], out: Path) -> None:
    plt = use_agg()

    names = [r["controller"] for r in results]
    fig, axes = plt.subplots(2, 5, figsize=(16, 6))
    for ax, (key, label) in zip(axes.ravel(), BENCHMARK_COLUMNS, strict=True):
        vals = [r[key] for r in results]
        ax.bar(range(len(vals)), vals, color=[f"C{i}" for i in range(len(vals))])
        ax.set_xticks(range(len(vals)), names, rotation=45, ha="right", fontsize=7)
        ax.set_title(label, fontsize=9)
        if (key.startswith("free") or key.startswith("static") or key.startswith("wall")) and "mass" not in key:
            ax.set_yscale("log")
    fig.tight_layout()
    fig.savefig(out / "benchmark_bars.png", dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(9, 3.5))
    for r in results:
        s = r["series"]
        if s and r["controller"] != "none":
            f = np.linalg.norm(np.asarray(s["felt_force_n"]), axis=1)
            ax.plot(s["time_s"], f, label=r["controller"], lw=1)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("|felt force| (N)")
    ax.set_title("Felt force during one held-out fast reaching motion")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "benchmark_timeseries.png", dpi=100)
    plt.close(fig)

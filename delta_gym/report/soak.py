"""Table, JSON and figure of the soak test (``delta-gym soak``)."""

from __future__ import annotations

import json
from pathlib import Path

from rich.table import Table

from delta_gym.bench.soak import SoakResult
from delta_gym.report.style import save_png, use_agg


def soak_table(result: SoakResult) -> Table:
    """The soak's figures: steps, wall time, memory, closure error, how episodes ended, exceptions."""
    table = Table(title=f"Soak of {result.env_id}: random residual actions, seed {result.seed}")
    table.add_column("measurement")
    table.add_column("value", justify="right")
    rate = result.physics_steps / result.wall_s if result.wall_s > 0 else float("nan")
    ended = ", ".join(f"{k} {v}" for k, v in sorted(result.terminations.items())) or "none"
    errors = ", ".join(f"{k} {v}" for k, v in sorted(result.exceptions.items())) or "none"
    rows = [
        ("physics steps", f"{result.physics_steps:,}"),
        ("control steps / episodes", f"{result.control_steps:,} / {result.episodes:,}"),
        ("wall time", f"{result.wall_s:.0f} s ({rate:,.0f} physics steps/s)"),
        ("RSS start / end", f"{result.rss_start_mb:.1f} / {result.rss_end_mb:.1f} MB"),
        ("RSS growth (fit after 10 %)", f"{result.rss_growth_mb_per_100k:+.3f} MB per 100k steps"),
        (
            "max loop-closure error",
            f"{result.max_closure_error_m * 1e3:.4f} mm (bound {result.closure_tol_m * 1e3:g} mm)",
        ),
        ("terminations", ended),
        ("truncations (time limit)", f"{result.truncations:,}"),
        ("exceptions", errors),
    ]
    for name, value in rows:
        table.add_row(name, value)
    return table


def plot_rss(result: SoakResult, path: str | Path) -> Path:
    """RSS (MB) against physics steps."""
    plt = use_agg()
    steps = [s for s, _ in result.rss_samples]
    mb = [m for _, m in result.rss_samples]
    fig, ax = plt.subplots(figsize=(6.4, 3.2))
    ax.plot(steps, mb, color="tab:blue", lw=1.2)
    ax.set_xlabel("physics steps")
    ax.set_ylabel("RSS (MB)")
    ax.set_title(f"{result.env_id}: {result.rss_growth_mb_per_100k:+.3f} MB per 100k steps")
    lo, hi = min(mb), max(mb)
    ax.set_ylim(lo - max(5.0, 0.1 * lo), hi + max(5.0, 0.1 * hi))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = save_png(fig, path, dpi=110)
    plt.close(fig)
    return out


def write_soak(result: SoakResult, out_dir: str | Path, plot: bool = True) -> list[Path]:
    """soak.json and, with ``plot``, soak_rss.png in ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "soak.json"]
    files[0].write_text(json.dumps(result.as_json(), indent=2) + "\n")
    if plot:
        files.append(plot_rss(result, out / "soak_rss.png"))
    return files

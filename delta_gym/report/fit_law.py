"""The table and the search curve of a structured-law fit (``delta-gym fit-law``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.table import Table

from delta_gym.report.style import save_png, use_agg

#: ``training.fit_law.FitResult`` (the reports sit beside training, so they take it by its fields).
FitResult = Any


def fitted_law_table(result: FitResult) -> Table:
    """The fitted parameters, and the mean return of the fit's episodes before and after."""
    table = Table(
        title=f"Fitted law: mean return {result.best_return:.1f} over {result.episodes} Mix episodes "
        f"(hand-chosen law {result.first_return:.1f}; {result.trials} trials, {result.wall_time_s:.0f} s)"
    )
    table.add_column("parameter")
    table.add_column("value", justify="right")
    for name, value in result.law.items():
        text = ", ".join(f"{v:.4g}" for v in value) if isinstance(value, tuple | list) else f"{value:.4g}"
        table.add_row(name, text)
    return table


def fit_history_png(result: FitResult, path: str | Path) -> Path:
    """Each trial's mean return and the best so far, against the trial number."""
    plt = use_agg()
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    n = [t for t, _ in result.history]
    v = [r for _, r in result.history]
    best = [max(v[: k + 1]) for k in range(len(v))]
    ax.plot(n, v, ".", color="tab:gray", label="trial")
    ax.plot(n, best, "-", color="tab:blue", label="best so far")
    ax.axhline(result.first_return, ls="--", color="tab:orange", label="hand-chosen law (trial 0)")
    ax.set_xlabel("trial")
    ax.set_ylabel("mean episode return (higher is better)")
    lo = min(result.first_return, min(best)) - 0.5 * abs(result.first_return - max(best)) - 1
    ax.set_ylim(lo, max(best) + 0.1 * abs(max(best) - lo))
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"delta-gym fit-law: {result.episodes} Mix training episodes per trial", fontsize=9)
    fig.tight_layout()
    out = save_png(fig, path, dpi=110)
    plt.close(fig)
    return out

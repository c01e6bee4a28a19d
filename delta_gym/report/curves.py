"""Learning curves of training runs: each run's ``curve.csv`` (timesteps, wall seconds, mean return
of the held-out training-evaluation episodes), against the zero residual's return on the same
episodes."""

from __future__ import annotations

import csv
from pathlib import Path

from delta_gym.errors import DeltaInputError
from delta_gym.report.style import save_png, use_agg

COLUMNS = ("timesteps", "wall_s", "eval_mean_return")


def read_curve(path: str | Path) -> tuple[list[int], list[float], list[float]]:
    """(timesteps, wall seconds, mean return) of a run's ``curve.csv`` (or of its folder); a file
    that is not such a table raises DeltaInputError naming the file, the line and what is wrong."""
    path = Path(path)
    if path.is_dir():
        path = path / "curve.csv"
    steps, wall, ret = [], [], []
    try:
        with path.open(newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise DeltaInputError(
                    f"{path} is not a curve.csv of delta-gym train: no column {', '.join(map(repr, missing))}"
                )
            for row in reader:
                try:
                    steps.append(int(row["timesteps"]))
                    wall.append(float(row["wall_s"]))
                    ret.append(float(row["eval_mean_return"]))
                except (TypeError, ValueError):
                    raise DeltaInputError(f"{path}: line {reader.line_num} is not 3 numbers") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise DeltaInputError(f"cannot read {path}: {getattr(exc, 'strerror', None) or exc}") from None
    return steps, wall, ret


def learning_curves_png(runs: dict[str, str | Path], baselines: dict[str, float], path: str | Path) -> Path:
    """One line per run (label -> run folder or curve.csv) and a dashed line per zero-residual return."""
    plt = use_agg()
    fig, ax = plt.subplots(figsize=(7.2, 4.0))
    for label, run in runs.items():
        steps, _, ret = read_curve(run)
        ax.plot([s / 1000 for s in steps], ret, marker=".", label=label)
    for k, (label, value) in enumerate(baselines.items()):
        ax.axhline(value, ls="--", lw=1, color=f"C{k + len(runs)}", label=label)
    ax.set_xlabel("training steps (thousands)")
    ax.set_ylabel("evaluation return, 4 episodes")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    out = save_png(fig, path, dpi=110)
    plt.close(fig)
    return out

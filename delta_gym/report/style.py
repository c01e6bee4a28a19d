"""Shared plotting set-up: the non-interactive backend, colours and the compact PNG writer."""

from __future__ import annotations

import io
from pathlib import Path

#: The paper's joint colours (JOINT 1 red, 2 green, 3 blue).
JOINT_COLORS = ("tab:red", "tab:green", "tab:blue")


def use_agg():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_png(fig, path: str | Path, **kwargs) -> Path:
    """Save a figure as a palette PNG (256 colours): a third of the size, no visible loss."""
    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", **kwargs)
    buf.seek(0)
    with Image.open(buf) as img:
        img.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
    return path

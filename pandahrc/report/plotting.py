"""Headless matplotlib: figures are ``matplotlib.figure.Figure`` objects saved with the Agg canvas.

No ``pyplot`` (no global state, no GUI backend), so reports work without a display and in threads.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg", force=False)

from matplotlib.figure import Figure  # noqa: E402 - after choosing the backend

DPI = 110


def new_figure(width: float = 10.0, height: float = 6.0) -> Figure:
    return Figure(figsize=(width, height), dpi=DPI, layout="constrained")


def save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path

"""Matplotlib figures laid out like the paper's: the style, seed bands, saving.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from robotsim.files import atomic_path
from scenarios.analysis.stats import moving_average, t95

DARK, LIGHT = "#08306b", "#6baed6"


# -- figures --------------------------------------------------------------------------------------
def pyplot() -> Any:
    """matplotlib's pyplot on the Agg backend, with the figures' house style."""
    import matplotlib  # only when a figure is drawn (it takes about a second to import)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # (see above)

    plt.rcParams.update({"font.size": 8, "axes.titlesize": 9, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def seed_band(ax: Any, curves: np.ndarray, x0: int, colour: str, label: str) -> None:
    """Mean over seeds with a 95% CI band."""
    m = curves.mean(axis=0)
    x = np.arange(len(m)) + x0
    ax.plot(x, m, color=colour, lw=1.2, label=label)
    if len(curves) > 1:
        half = t95(len(curves)) * curves.std(axis=0, ddof=1) / math.sqrt(len(curves))
        ax.fill_between(x, m - half, m + half, color=colour, alpha=0.2, lw=0)


def save_figure(fig: Any, path: Path | None) -> str:
    """Save ``fig`` at ``path`` (atomically) and close it; its file name, or ``""`` when
    ``path`` is ``None`` (nothing is written)."""
    if path is None:
        pyplot().close(fig)
        return ""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    pyplot().close(fig)
    return path.name


def moving_curves(fear: np.ndarray, w: int) -> np.ndarray:
    """Each seed's fear curve as a moving average of width ``w``: ``(seeds, episodes - w + 1)``."""
    return np.stack([moving_average(f, w) for f in fear])

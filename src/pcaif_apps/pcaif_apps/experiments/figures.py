"""The experiments' figures: a grid of axes, and saving it (matplotlib, imported only when a figure
is drawn)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["figure", "save_figure"]


def figure(ncols: int, nrows: int = 1, size: float = 2.8, aspect: float = 1.0) -> tuple[Any, Any]:
    import matplotlib  # lazy: matplotlib only when a figure is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: matplotlib only when a figure is drawn

    fig, axes = plt.subplots(nrows, ncols, figsize=(size * ncols, size * aspect * nrows), squeeze=False)
    return fig, axes


def save_figure(fig: Any, path: Path, dpi: int = 90) -> str:
    import matplotlib.pyplot as plt  # lazy: matplotlib only when a figure is drawn

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path.name

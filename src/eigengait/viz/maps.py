"""Heat maps of a metric over a two-dimensional study result (an xarray dataset with dims
``(y, x)``): the stability maps of the orbits layer and the study reports draw with it."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_metric_map(
    dataset,
    metric: str,
    path: str | Path,
    *,
    x_scale: float = 1.0,
    y_scale: float = 1.0,
    x_label: str | None = None,
    y_label: str | None = None,
    mark: str | None = None,
    vmax: float = 2.0,
) -> Path:
    """Heat map of ``metric`` over a two-dimensional dataset (dims ``(y, x)``), clipped at
    ``vmax``; points where the metric ``mark`` is 1 are outlined (e.g. ``stable``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ydim, xdim = dataset[metric].dims
    x = dataset[xdim].values * x_scale
    y = dataset[ydim].values * y_scale
    fig, ax = plt.subplots(figsize=(6.0, 4.6))
    vals = np.clip(dataset[metric].values, 0.0, vmax)
    mesh = ax.pcolormesh(x, y, vals, shading="nearest", cmap="viridis")
    fig.colorbar(
        mesh,
        ax=ax,
        label=f"{metric} (clipped at {vmax:g}; blank: no fixed point found from the guess)",
    )
    if mark is not None:
        yy, xx = np.nonzero(dataset[mark].values == 1)
        ax.scatter(x[xx], y[yy], s=14, facecolors="none", edgecolors="w", label=mark)
        ax.legend(loc="upper left", fontsize=8)
    ax.set_xlabel(x_label or xdim)
    ax.set_ylabel(y_label or ydim)
    ax.set_title(str(dataset.attrs.get("study", "")))
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path

"""Figures of periodic gaits: gait families, stability maps, basins and multipliers.

All functions build a matplotlib Figure on the headless Agg canvas
(:func:`eigengait.viz.plots.new_figure`), save it when ``path`` is given (format from the
extension) and return it.

* :func:`plot_gait_family`: a fixed-point coordinate, the moduli of the non-trivial
  multipliers and the period along a family (stable parts solid, unstable dashed,
  detected folds and flips marked);
* :func:`plot_stability_map`: spectral radius over a two-parameter grid, the stable
  region outlined, grid points without a fixed point grey, disagreements between the
  Floquet verdict and the forward simulation marked;
* :func:`plot_basin`: converged / fell starts with the strides to converge, the fixed
  point and the Lyapunov sublevel-set estimate;
* :func:`plot_multipliers`: multipliers in the complex plane with the unit circle.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm
from matplotlib.figure import Figure

from eigengait.errors import ModelError, unknown_name
from eigengait.viz.plots import DPI, new_figure

_MARKERS = {
    "fold": ("o", "#d62728"),
    "flip": ("s", "#9467bd"),
    "branch": ("^", "#ff7f0e"),
    "neimark_sacker": ("D", "#2ca02c"),
}


def _save(fig: Figure, path) -> Figure:
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI)
    return fig


def _segments(values, y, stable):
    """Runs of equal stability as (x, y, stable) pieces that join at the boundaries."""
    out, start = [], 0
    for i in range(1, len(values) + 1):
        if i == len(values) or stable[i] != stable[start]:
            stop = min(i + 1, len(values))
            out.append((values[start:stop], y[start:stop], bool(stable[start])))
            start = i
    return out


def plot_gait_family(
    family,
    path=None,
    *,
    coordinate: str | None = None,
    scale: float = 1.0,
    label: str | None = None,
    families: Sequence = (),
    names: Sequence[str] | None = None,
    spectral_radius_only: bool = False,
) -> Figure:
    """Three panels over ``family.values`` (times ``scale``, e.g. ``180/pi`` for degrees):
    ``coordinate`` of the fixed point (default the first reduced coordinate), the moduli
    of the non-trivial multipliers (or only their largest, ``spectral_radius_only``), the
    period. ``families``: further :class:`~eigengait.orbits.GaitFamily` objects drawn in
    the same axes, named by ``names`` (one per family, ``family`` first), e.g. one per
    controller gain."""
    if names is not None and len(names) != 1 + len(families):
        raise ModelError(f"names: expected {1 + len(families)} names, got {len(names)}")
    fams = [family, *families]
    coordinate = coordinate or family.coordinates[0]
    if coordinate not in family.coordinates:
        raise unknown_name("reduced coordinate", coordinate, family.coordinates)
    k = family.coordinates.index(coordinate)
    fig = new_figure(6.4, 7.0)
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    colors = ("k", "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")
    for n, fam in enumerate(fams):
        col = colors[n % len(colors)]
        x = fam.values * scale
        name = names[n] if names is not None else (f"family {n + 1}" if len(fams) > 1 else None)
        for xs, ys, st in _segments(x, fam.Z[:, k], fam.stable):
            ax1.plot(xs, ys, color=col, ls="-" if st else "--", lw=1.6 if st else 1.0)
        rho = np.abs(fam.multipliers)
        if spectral_radius_only:
            rho = fam.spectral_radius[:, None]
        for j in range(rho.shape[1]):
            ax2.plot(
                x, rho[:, j], color=col, lw=1.0, marker=".", ms=3, label=name if j == 0 else None
            )
        ax3.plot(x, fam.periods, color=col, lw=1.0)
        for b in fam.bifurcations:
            mk, mc = _MARKERS.get(b.kind, ("x", "k"))
            i = min(b.index, len(fam.Z) - 1)
            ax1.plot(b.parameter * scale, fam.Z[i, k], mk, color=mc, ms=7, mfc="none", label=b.kind)
    ax2.axhline(1.0, color="0.5", lw=0.8, ls=":")
    ax1.set_ylabel(f"{coordinate} at the section")
    ax2.set_ylabel("spectral radius" if spectral_radius_only else "|multiplier| (non-trivial)")
    ax3.set_ylabel("period [s]")
    ax3.set_xlabel(label or family.parameter)
    handles, labels = ax1.get_legend_handles_labels()
    if labels:
        unique = dict(zip(labels, handles, strict=True))
        ax1.legend(unique.values(), unique.keys(), fontsize=7, loc="best")
    if any(lab for lab in ax2.get_legend_handles_labels()[1]):
        ax2.legend(fontsize=7, loc="best")
    for ax in (ax1, ax2, ax3):
        ax.grid(True, lw=0.3, alpha=0.6)
    ax2.set_yscale("log")
    fig.suptitle(f"gait family in {family.parameter}: solid stable, dashed unstable", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_stability_map(
    smap,
    path=None,
    *,
    x_scale: float = 1.0,
    y_scale: float = 1.0,
    x_label: str | None = None,
    y_label: str | None = None,
) -> Figure:
    """Spectral radius of the non-trivial multipliers over the grid (log colour scale,
    capped at 10), the stable region (radius < 1) outlined, grey where Newton from the
    guess did not converge (a gait may still exist there), and crosses where the forward
    simulation disagrees with the Floquet verdict."""
    X = smap.x_values * x_scale
    Y = smap.y_values * y_scale
    fig = new_figure(6.4, 5.0)
    ax = fig.subplots()
    rho = np.where(smap.found, np.clip(smap.spectral_radius, 1e-3, 10.0), np.nan)
    ax.pcolormesh(
        X, Y, np.where(smap.found, np.nan, 1.0), cmap=ListedColormap(["0.85"]), shading="nearest"
    )
    finite = rho[np.isfinite(rho)]
    lo = max(1e-3, float(finite.min())) if finite.size else 1e-3
    mesh = ax.pcolormesh(
        X, Y, rho, cmap="RdYlBu_r", norm=LogNorm(min(lo, 0.5), 10.0), shading="nearest"
    )
    fig.colorbar(mesh, ax=ax, label="spectral radius (non-trivial multipliers)")
    if smap.found.any() and np.nanmin(rho) < 1 < np.nanmax(rho):
        ax.contour(
            X,
            Y,
            np.where(smap.found, smap.spectral_radius, 10.0),
            levels=[1.0],
            colors="k",
            linewidths=1.2,
        )
    if smap.forward_steps:
        bad = smap.found & (smap.stable != smap.attracts)
        yy, xx = np.nonzero(bad)
        ax.plot(X[xx], Y[yy], "kx", ms=4, label="forward simulation disagrees")
        ax.set_title(
            f"stable region (black line); grey: Newton from the guess failed; forward check "
            f"{smap.forward_steps} strides, agreement {smap.agreement():.3f}",
            fontsize=8,
        )
    else:
        ax.set_title("stable region (black line); grey: Newton from the guess failed", fontsize=9)
    ax.set_xlabel(x_label or smap.x_name)
    ax.set_ylabel(y_label or smap.y_name)
    fig.tight_layout()
    return _save(fig, path)


def plot_basin(basin, path=None, *, title: str | None = None) -> Figure:
    """Grid basins as an image (fell: dark grey, not converged: light grey, converged:
    coloured by strides to converge); random samples as points. The fixed point is a
    star and the Lyapunov estimate a red curve (segment for a one-dimensional
    non-trivial subspace)."""
    xn, yn = basin.axes
    ix, iy = basin.coordinates.index(xn), basin.coordinates.index(yn)
    fig = new_figure(6.4, 5.0)
    ax = fig.subplots()
    n_max = max(1, int(basin.steps.max(initial=1)))
    code = np.where(basin.fell, -2, np.where(basin.converged, basin.steps, -1)).astype(float)
    cmap = ListedColormap(["0.3", "0.85", *[tuple(c) for c in _viridis(max(n_max + 1, 2))]])
    bounds = np.arange(-2.5, n_max + 1.5)
    norm = BoundaryNorm(bounds, cmap.N)
    if basin.shape is not None:
        mesh = ax.pcolormesh(
            basin.values[0],
            basin.values[1],
            basin.grid(code),
            cmap=cmap,
            norm=norm,
            shading="nearest",
        )
    else:
        mesh = ax.scatter(basin.Z0[:, ix], basin.Z0[:, iy], c=code, cmap=cmap, norm=norm, s=6)
    cb = fig.colorbar(mesh, ax=ax, ticks=[-2, -1, 0, n_max])
    cb.ax.set_yticklabels(["fell", "not conv.", "0", f"{n_max} strides"])
    ax.plot(
        basin.fixed_point[ix],
        basin.fixed_point[iy],
        "*",
        color="#d62728",
        ms=12,
        mec="k",
        label="fixed point",
    )
    ly = basin.lyapunov
    if ly is not None:
        pts = ly.boundary(200)
        style = "-" if ly.basis.shape[1] > 1 else "-o"
        ax.plot(
            pts[:, ix],
            pts[:, iy],
            style,
            color="#d62728",
            lw=2,
            label=f"Lyapunov estimate v <= {ly.level:.3g}",
        )
    ax.set_xlabel(xn)
    ax.set_ylabel(yn)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(
        title or f"basin ({basin.target}): {basin.fraction():.1%} of starts converge", fontsize=9
    )
    fig.tight_layout()
    return _save(fig, path)


def plot_multipliers(floquet, path=None, *, title: str | None = None) -> Figure:
    """Multipliers in the complex plane: non-trivial filled, trivial open, unit circle."""
    fig = new_figure(4.6, 4.4)
    ax = fig.subplots()
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.cos(t), np.sin(t), color="0.5", lw=0.8)
    mu = np.asarray(floquet.nontrivial)
    ax.plot(mu.real, mu.imag, "o", color="#1f77b4", label="non-trivial")
    triv = np.array([complex(m.value) for m in (*floquet.trivial, *floquet.dropped)])
    if triv.size:
        ax.plot(triv.real, triv.imag, "o", mfc="none", color="0.3", label="trivial")
    r = max(1.2, float(np.abs(mu).max(initial=0.0)) * 1.1)
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.legend(fontsize=7)
    ax.set_title(
        title or f"{floquet.classification}, spectral radius {floquet.spectral_radius:.4g}",
        fontsize=9,
    )
    fig.tight_layout()
    return _save(fig, path)


def _viridis(n: int):
    from matplotlib import colormaps

    return colormaps["viridis"](np.linspace(0.1, 0.95, n))


def check_plot_path(path) -> None:
    """Raise :class:`ModelError` unless ``path`` ends in .png, .svg or .pdf."""
    if Path(path).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise ModelError(f"plot file must end in .png, .svg or .pdf, got {str(path)!r}")

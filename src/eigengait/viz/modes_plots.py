"""Figures of the modal analysis (matplotlib on a headless Agg canvas, no pyplot state).

* :func:`plot_mode_field`: eigenvector directions and eigenfrequency maps over a grid of
  two configuration variables (:class:`~eigengait.modes.results.ModeField`);
* :func:`plot_matching_history`: residual, angle and path of a modal matching run;
* :func:`plot_design_history`: eq. 8, parameters and final errors of a modal dynamics
  matching run;
* :func:`plot_modal_invariance`: Fig. 4 of the eigenmodes paper (joint path ``(q1, q2)``
  and modal phase portraits ``z_i`` vs ``zd_i`` of one or more runs);
* :func:`plot_deflection`: Fig. 4a of the modal matching paper (the path of the task
  point, e.g. the hip, with the desired mode as a dashed line).

Every function returns the Figure and writes it to ``path`` when one is given (PNG, SVG or
PDF by the suffix).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from eigengait.viz.plots import new_figure

_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")
_SUFFIXES = (".png", ".svg", ".pdf")


def _save(fig: Figure, path: str | Path | None) -> Figure:
    if path is not None:
        path = Path(path)
        if path.suffix.lower() not in _SUFFIXES:
            raise ValueError(f"figure file must end in .png, .svg or .pdf, got {str(path)!r}")
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path)
    return fig


def plot_mode_field(field, path: str | Path | None = None, *, title: str | None = None) -> Figure:
    """One panel per mode: the eigenfrequency [Hz] as a colour map over the grid and the
    first two eigenvector components as line segments (a direction field; for task or
    stance coordinates the components are those of the task space)."""
    a, b = field.grid
    n = field.eigenvalues.shape[-1]
    fig = new_figure(4.2 * n, 3.8)
    A, B = np.meshgrid(a, b, indexing="ij")
    step = max(1, int(np.ceil(max(a.size, b.size) / 15)))
    for i in range(n):
        ax = fig.add_subplot(1, n, i + 1)
        with np.errstate(invalid="ignore"):
            freq = np.sqrt(field.eigenvalues[..., i]) / (2 * np.pi)
        im = ax.pcolormesh(A, B, freq, shading="auto", cmap="viridis")
        fig.colorbar(im, ax=ax, label="frequency [Hz]")
        W = field.eigenvectors[::step, ::step, :, i]
        u, v = W[..., 0], W[..., 1] if W.shape[-1] > 1 else np.zeros_like(W[..., 0])
        norm = np.maximum(np.hypot(u, v), 1e-300)
        ax.quiver(
            A[::step, ::step],
            B[::step, ::step],
            u / norm,
            v / norm,
            pivot="mid",
            headwidth=1,
            headlength=0,
            headaxislength=0,
            color="white",
            width=0.004,
        )
        ax.set_xlabel(field.axes[0])
        ax.set_ylabel(field.axes[1])
        comps = ", ".join(field.component_names[:2])
        ax.set_title(f"mode {i + 1}: direction ({comps})", fontsize=9)
    fig.suptitle(title or f"{field.model}: linear modes ({field.coordinates})", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_matching_history(
    result, path: str | Path | None = None, *, title: str | None = None
) -> Figure:
    """Residual ``|w - w_des|`` and angle per iteration, and the path of the first two
    (joint) variables with the mode at each iterate."""
    fig = new_figure(12.0, 3.6)
    it = np.arange(len(result.residuals))
    ax = fig.add_subplot(1, 3, 1)
    ax.semilogy(it, np.maximum(result.residuals, 1e-17), "o-", color=_COLORS[0])
    ax.set_xlabel("iteration")
    ax.set_ylabel("|w - w_des|")
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(1, 3, 2)
    ax.semilogy(it, np.maximum(np.degrees(result.angles), 1e-15), "s-", color=_COLORS[1])
    ax.set_xlabel("iteration")
    ax.set_ylabel("angle to w_des [deg]")
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(1, 3, 3)
    cols = list(range(len(result.variables)))[-2:]
    P = result.path[:, cols]
    ax.plot(P[:, 0], P[:, 1], "o-", color=_COLORS[2], label="iterates")
    ax.plot(P[0, 0], P[0, 1], "k^", label="start")
    ax.plot(P[-1, 0], P[-1, 1], "r*", ms=12, label="end")
    ax.set_xlabel(result.variables[cols[0]])
    ax.set_ylabel(result.variables[cols[1]])
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(
        title
        or f"{result.model}: modal matching ({result.form}, "
        f"{result.coordinates}): {result.status}, residual {result.residual:.2g}",
        fontsize=10,
    )
    fig.tight_layout()
    return _save(fig, path)


def plot_design_history(
    result, path: str | Path | None = None, *, title: str | None = None
) -> Figure:
    """Eq. 8 per iteration, the free parameters (relative to their final values) and the
    final error at every configuration."""
    fig = new_figure(12.0, 3.6)
    ax = fig.add_subplot(1, 3, 1)
    ax.semilogy(np.maximum(result.objective, 1e-32), "o-", color=_COLORS[0])
    ax.set_xlabel("iteration")
    ax.set_ylabel("objective")
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(1, 3, 2)
    for k, name in enumerate(result.free):
        final = result.history[-1, k]
        scaled = abs(final) > 1e-300
        ax.plot(
            result.history[:, k] / (final if scaled else 1.0),
            "o-",
            color=_COLORS[k % len(_COLORS)],
            label=f"{name} / final" if scaled else name,
        )
    ax.set_xlabel("iteration")
    ax.set_ylabel("parameter (relative to the final value)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(1, 3, 3)
    err = np.maximum(result.errors, 1e-17)
    for i in range(err.shape[1]):
        ax.semilogy(err[:, i], "o", color=_COLORS[i % len(_COLORS)], label=f"mode {i + 1}")
    ax.set_xlabel("configuration / grid point")
    ax.set_ylabel("final error")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(
        title
        or f"{result.model}: design matching ({result.coordinates}): "
        f"{result.status}, max error {result.max_error:.2g}",
        fontsize=10,
    )
    fig.tight_layout()
    return _save(fig, path)


def plot_modal_invariance(
    distances: Sequence,
    path: str | Path | None = None,
    *,
    labels: Sequence[str] | None = None,
    title: str | None = None,
) -> Figure:
    """Fig. 4 of the eigenmodes paper, one column per run: the joint path ``(q1, q2)``
    (top), the modal phase portraits ``z_i`` vs ``zd_i`` [deg, deg/s] (middle, needs the
    runs' ``W``) and the distance from the set W of Definition 2 over time (bottom)."""
    distances = list(distances)
    labels = (
        list(labels) if labels else [d.label or f"run {k + 1}" for k, d in enumerate(distances)]
    )
    fig = new_figure(4.4 * len(distances), 10.0)
    cols = len(distances)
    for c, (d, lab) in enumerate(zip(distances, labels, strict=True)):
        ax = fig.add_subplot(3, cols, c + 1)
        q = np.degrees(d.q)
        ax.plot(q[:, 0], q[:, 1], color=_COLORS[0], lw=0.8)
        ax.plot(q[0, 0], q[0, 1], "k^")
        ax.set_xlabel("q1 [deg]")
        ax.set_ylabel("q2 [deg]")
        ax.set_title(f"{lab}: straightness {d.straightness:.1e}", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax = fig.add_subplot(3, cols, cols + c + 1)
        if d.z is not None:
            for i in range(d.z.shape[1]):
                ax.plot(
                    np.degrees(d.z[:, i]),
                    np.degrees(d.zd[:, i]),
                    lw=0.8,
                    color=_COLORS[(i + 1) % len(_COLORS)],
                    label=f"z{i + 1}",
                )
            ax.legend(fontsize=8)
        ax.set_xlabel("z [deg]")
        ax.set_ylabel("zd [deg/s]")
        ax.grid(alpha=0.3)
        ax = fig.add_subplot(3, cols, 2 * cols + c + 1)
        ax.semilogy(
            d.t, np.maximum(d.distance_q, 1e-18), color=_COLORS[0], label="|Wbar^T (q - q0)|"
        )
        ax.semilogy(d.t, np.maximum(d.distance_qd, 1e-18), color=_COLORS[1], label="|Wbar^T qd|")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("distance from W")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(
        title or f"{distances[0].model}: invariance of the mode (Definition 2)", fontsize=10
    )
    fig.tight_layout()
    return _save(fig, path)


def plot_deflection(
    distances: Sequence,
    path: str | Path | None = None,
    *,
    labels: Sequence[str] | None = None,
    unit: str = "mm",
    scale: float = 1e3,
    title: str | None = None,
) -> Figure:
    """Fig. 4a of the modal matching paper: the path of the task coordinates (e.g. the
    hip) relative to its start, one curve per run, with each run's desired direction
    as a dashed line ("for perfect matching the hip moves along the dashed line")."""
    distances = list(distances)
    labels = (
        list(labels) if labels else [d.label or f"run {k + 1}" for k, d in enumerate(distances)]
    )
    fig = new_figure(5.6, 5.0)
    ax = fig.add_subplot(1, 1, 1)
    for k, (d, lab) in enumerate(zip(distances, labels, strict=True)):
        x = (d.q - d.q0) * scale
        color = _COLORS[k % len(_COLORS)]
        dev = d.distance_q.max() / max(abs(d.amplitude).max(), 1e-300)
        ax.plot(x[:, 0], x[:, 1], color=color, lw=1.4, label=f"{lab} (deviation {dev:.1%})")
        reach = np.abs(d.amplitude).max() * scale * 1.2
        ax.plot(
            [-reach * d.w[0], reach * d.w[0]],
            [-reach * d.w[1], reach * d.w[1]],
            "--",
            color=color,
            lw=0.8,
        )
    ax.plot(0, 0, "ko")
    ax.set_xlabel(f"horizontal [{unit}]")
    ax.set_ylabel(f"vertical [{unit}]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title(title or f"{distances[0].model}: deflection along the mode", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)

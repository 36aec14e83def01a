"""Figure of the modal hopping quadruped (the modal matching jumping figures, Figs. 5-9 of
the matching paper, are in :mod:`eigengait.viz.modal_jumping_plots` and
:mod:`eigengait.viz.modal_jumping_map_plots`).

The function builds a headless matplotlib Figure (:func:`eigengait.viz.plots.new_figure`),
saves it when ``path`` is given and returns it.

* :func:`plot_hopping_efficiency` (eigenmodes paper, Fig. 6): ``eta`` per hop of the modal
  quadruped beside the trunk height and forward speed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from eigengait.sim import Trajectory
from eigengait.viz.plots import DPI, new_figure


def _save(fig: Figure, path) -> Figure:
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI)
    return fig


def plot_hopping_efficiency(
    traj: Trajectory, eta: Sequence[float], path=None, *, reference: float | None = 1.69
) -> Figure:
    """Eigenmodes paper Fig. 6 style: ``eta`` per hop (eq. 25) with the experiment's
    maximum ``reference``, and the trunk height and forward speed over time."""
    fig = new_figure(8.0, 3.0)
    ax = fig.add_subplot(1, 2, 1)
    ax.plot(np.arange(1, len(eta) + 1), eta, "-o", ms=3, label="eta (simulation)")
    ax.axhline(1.0, color="k", lw=0.6)
    if reference is not None:
        ax.axhline(reference, ls="--", color="C3", label=f"experiment max {reference:g}")
    ax.set_xlabel("hop")
    ax.set_ylabel("eta = W_joint+ / W_motor+")
    ax.legend(fontsize=7)
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(traj.t, traj.state("z"), label="trunk height z [m]")
    ax2.plot(traj.t, traj.state("xd") / 10, label="forward speed / 10 [m/s]")
    ax2.set_xlabel("t [s]")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)

"""Figures 8-9 of the modal matching paper (Lakatos and Albu-Schaeffer, RA-L 2016, section
VI): graphical representations of the closed-loop Poincare return map at takeoff.

* :func:`plot_initial_condition_convergence` (Fig. 8): ``delta chi_k = chi_k - chi*`` of
  the joint configuration ``q_j`` (hip ``q1``, knee ``q2 - q1``) over the returns after a
  perturbation of the initial conditions, beside the simulated states over time
  approaching the fixed point's takeoff values.
* :func:`plot_return_map` (Fig. 9): the same for the controller's model parameters off by
  +-10 % (each run against its own, slightly moved fixed point), the successive takeoff
  states projected on the joint plane with the nominal and perturbed fixed points, a
  cobweb of the dominant coordinate (the left eigenvector of the largest multiplier, so
  ``s_{k+1} ~ mu_1 s_k``), and all multipliers in the unit circle.

The data are :class:`~eigengait.control.modal_jumping_study.ReturnMapRun` objects (fixed
point, Floquet multipliers, the run and its deviations, all from the toolkit).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from eigengait.control.modal_jumping_study import ReturnMapRun
from eigengait.errors import ModelError
from eigengait.viz.modal_jumping_plots import event_index, save, shade_phases
from eigengait.viz.plots import new_figure


def joint_deviations(run: ReturnMapRun) -> tuple[np.ndarray, np.ndarray]:
    """``(delta hip, delta knee)`` per return: ``delta q1`` and ``delta (q2 - q1)``."""
    c = run.coordinates
    if not {"q1", "q2"} <= set(c):
        raise ModelError(f"the return map has no joint coordinates q1, q2 ({list(c)})")
    d1, d2 = run.deviations[:, c.index("q1")], run.deviations[:, c.index("q2")]
    return d1, d2 - d1


def dominant_coordinate(run: ReturnMapRun) -> tuple[np.ndarray, complex]:
    """``(s_k, mu_1)``: the deviations projected on the left eigenvector of the largest
    multiplier ``mu_1`` of the return map's Jacobian (normalised so that the right
    eigenvector has ``s = 1``); near the fixed point ``s_{k+1} = mu_1 s_k``."""
    J = run.floquet.jacobian
    mu, right = np.linalg.eig(J)
    k = int(np.argmax(np.abs(mu)))
    mu_t, left = np.linalg.eig(J.T)
    u = left[:, int(np.argmin(np.abs(mu_t - mu[k])))]
    u = u / (u @ right[:, k])
    return np.real(run.deviations @ u), complex(mu[k])


def plot_initial_condition_convergence(run: ReturnMapRun, path=None) -> Figure:
    """Fig. 8: ``delta chi_k`` of the joint configuration after a perturbation of the
    initial conditions (left), and the run over time (right: hip and knee angle, trunk
    height, takeoff samples marked, the fixed point's takeoff values dashed)."""
    d_hip, d_knee = joint_deviations(run)
    k = np.arange(len(d_hip))
    fig = new_figure(11.0, 3.4)
    ax = fig.add_subplot(1, 3, 1)
    ax.plot(k, d_hip, "-o", ms=3, label="delta q_hip")
    ax.plot(k, d_knee, "-s", ms=3, label="delta q_knee")
    ax.axhline(0.0, color="k", lw=0.6)
    radius = float(np.abs(run.floquet.multipliers).max())
    ax.set_title(f"Fig. 8: return map, max |mu| = {radius:.3f}", fontsize=9)
    ax.set_xlabel("return k (takeoff)")
    ax.set_ylabel("chi_k - chi* [rad]")
    ax.legend(fontsize=7)
    traj, fp = run.trajectory, run.fixed_point.state_dict()
    st = traj.system.state_names
    q1, q2, z = (traj.x[:, st.index(n)] for n in ("q1", "q2", "x_b2"))
    to = [event_index(traj, t) for t in traj.event_times("liftoff")]
    t0, t1 = float(traj.t[0]), float(traj.t[-1])
    ax2 = fig.add_subplot(1, 3, 2)
    shade_phases(ax2, traj, t0, t1, labels=False, events=False)
    for series, star, color, label in (
        (q1, fp["q1"], "C0", "hip q1"),
        (q2 - q1, fp["q2"] - fp["q1"], "C1", "knee q2 - q1"),
    ):
        ax2.plot(traj.t, series, color=color, lw=0.8, label=label)
        ax2.plot(traj.t[to], series[to], "o", color=color, ms=3)
        ax2.axhline(star, color=color, ls="--", lw=0.7)
    ax2.set_xlim(t0, t1)
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("angle [rad]")
    ax2.legend(fontsize=6, loc="upper right")
    ax3 = fig.add_subplot(1, 3, 3)
    shade_phases(ax3, traj, t0, t1, labels=False, events=False)
    ax3.plot(traj.t, z, color="C2", lw=0.8)
    ax3.plot(traj.t[to], z[to], "o", color="C2", ms=3, label="takeoff")
    ax3.axhline(fp["x_b2"], color="C2", ls="--", lw=0.7, label="fixed point")
    ax3.set_xlim(t0, t1)
    ax3.set_xlabel("t [s]")
    ax3.set_ylabel("trunk height [m]")
    ax3.legend(fontsize=6)
    fig.tight_layout()
    return save(fig, path)


def plot_return_map(runs: Mapping[str, ReturnMapRun], path=None) -> Figure:
    """Fig. 9 for the cases ``runs`` (label -> run; the first is the nominal controller
    model): deviations of the joint configuration per return, the takeoff states
    ``chi_k`` in the joint plane with the fixed points, the cobweb of the dominant
    coordinate and the multipliers with the unit circle."""
    if not runs:
        raise ModelError("plot_return_map needs at least one run")
    fig = new_figure(9.0, 7.2)
    ax_d, ax_p, ax_c, ax_m = (fig.add_subplot(2, 2, i) for i in (1, 2, 3, 4))
    for i, (label, run) in enumerate(runs.items()):
        color = f"C{i}"
        d_hip, d_knee = joint_deviations(run)
        k = np.arange(len(d_hip))
        ax_d.plot(k, d_hip, "-o", ms=3, color=color, label=f"{label}: delta q_hip")
        ax_d.plot(k, d_knee, "--s", ms=3, color=color, label=f"{label}: delta q_knee")
        c, z = run.coordinates, run.fixed_point.z
        hip = z[c.index("q1")] + d_hip
        knee = z[c.index("q2")] - z[c.index("q1")] + d_knee
        ax_p.plot(hip, knee, "-", color=color, lw=0.6)
        ax_p.plot(hip, knee, "o", color=color, ms=3, alpha=0.6)
        ax_p.plot(
            hip[-1] - d_hip[-1],
            knee[-1] - d_knee[-1],
            "*",
            color=color,
            ms=11,
            mec="k",
            mew=0.5,
            label=f"chi* {label}",
        )
        s, mu = dominant_coordinate(run)
        # cobweb: (s_0, s_0) -> (s_0, s_1) -> (s_1, s_1) -> (s_1, s_2) -> ...
        ax_c.plot(np.repeat(s, 2)[:-1], np.repeat(s, 2)[1:], color=color, lw=0.7)
        ax_c.plot(s[:-1], s[1:], "o", color=color, ms=3, label=f"{label}: mu_1 = {mu.real:.3f}")
        grid = np.linspace(-np.abs(s).max(), np.abs(s).max(), 2)
        ax_c.plot(grid, mu.real * grid, ":", color=color, lw=0.8)
        m = run.floquet.nontrivial
        ax_m.plot(
            m.real,
            m.imag,
            "x" if i else "o",
            color=color,
            ms=6,
            mfc="none",
            label=f"{label}: max |mu| = {np.abs(m).max():.3f}",
        )
    ax_d.axhline(0.0, color="k", lw=0.6)
    ax_d.set_xlabel("return k (takeoff)")
    ax_d.set_ylabel("chi_k - chi* [rad]")
    ax_d.set_title("Fig. 9: deviations from each run's own fixed point", fontsize=9)
    ax_d.legend(fontsize=5)
    ax_p.set_xlabel("hip angle at takeoff [rad]")
    ax_p.set_ylabel("knee angle at takeoff [rad]")
    ax_p.set_title("successive takeoff states and fixed points", fontsize=9)
    ax_p.legend(fontsize=6)
    lim = np.array(ax_c.get_xlim())
    ax_c.plot(lim, lim, color="k", lw=0.6)
    ax_c.set_xlabel("s_k (dominant coordinate)")
    ax_c.set_ylabel("s_k+1")
    ax_c.set_title("cobweb along the left eigenvector of mu_1", fontsize=9)
    ax_c.legend(fontsize=6)
    phi = np.linspace(0, 2 * np.pi, 200)
    ax_m.plot(np.cos(phi), np.sin(phi), color="k", lw=0.6)
    ax_m.axhline(0, color="0.7", lw=0.4)
    ax_m.axvline(0, color="0.7", lw=0.4)
    ax_m.set_aspect("equal")
    ax_m.set_xlim(-1.1, 1.1)
    ax_m.set_ylim(-1.1, 1.1)
    ax_m.set_xlabel("Re mu")
    ax_m.set_ylabel("Im mu")
    ax_m.set_title("multipliers of the return map at takeoff", fontsize=9)
    ax_m.legend(fontsize=6, loc="lower left")
    fig.tight_layout()
    return save(fig, path)

"""Figures 5-7 of the modal matching paper (Lakatos and Albu-Schaeffer, RA-L 2016, section
VI) drawn from a simulated closed loop of :func:`~eigengait.control.modal_jumping.
modal_jumping` (for Figs. 8-9 see :mod:`eigengait.viz.modal_jumping_map_plots`).

* :func:`plot_jumping_cycle` (Fig. 5): one cycle between two touchdowns: hip (red), knee
  (green) and foot (blue) points with the hip positions at TD and TO as dotted lines,
  the matched mode at touchdown and the touchdown velocity (Fig. 4(b)); the compression
  of the springs along the modal direction with the push-off threshold; the foot
  placement to the matched touchdown configuration in flight. Phases shaded from the
  closed loop's modes, events from its event log.
* :func:`plot_limit_cycle` (Fig. 6): hip angle vs knee angle vs vertical trunk position,
  the last cycles overlaid, takeoff and touchdown marked.
* :func:`plot_takeoff_angle` (Fig. 7): takeoff angle per jump and its desired value.

Angles as in :mod:`eigengait.papers.modal_matching_fixed_point`: the hip angle is the thigh
angle ``q1``, the knee angle ``q2 - q1``. Every function builds a headless Figure
(:func:`eigengait.viz.plots.new_figure`), saves it when ``path`` is given, returns it.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from eigengait.errors import ModelError
from eigengait.sim import Trajectory
from eigengait.viz.plots import DPI, mode_runs, new_figure

#: Shading and legend label of each closed-loop mode (the phases of the paper's Fig. 3).
PHASES = {
    "flight_placement": ("#dbe9f6", "flight: foot placement"),
    "stance_shaping": ("#fde7cf", "stance: potential shaping"),
    "stance_pushoff": ("#dcefdc", "push-off"),
}
EVENT_LABELS = {"touchdown": "TD", "pushoff": "PO", "liftoff": "TO"}


def save(fig: Figure, path) -> Figure:
    """Save ``fig`` to ``path`` (parents created) unless ``path`` is None; return it."""
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI)
    return fig


def event_index(traj: Trajectory, time: float) -> int:
    """Index of the sample just after the event at ``time`` (the post-reset sample)."""
    idx = np.flatnonzero(np.abs(traj.t - time) <= 1e-12 * max(1.0, abs(time)))
    return int(idx[-1]) if len(idx) else int(np.searchsorted(traj.t, time))


def outputs_at(traj: Trajectory, name: str, idx: Sequence[int]) -> np.ndarray:
    """The output ``name`` at the samples ``idx`` (only those, in their own modes)."""
    sys = traj.system
    return np.array(
        [
            float(
                sys.output_function(name, traj.mode[i])(
                    traj.t[i], traj.x[i], traj.params, traj.inputs
                )
            )
            for i in idx
        ]
    )


def shade_phases(
    ax, traj: Trajectory, t0: float, t1: float, labels: bool = True, events: bool = True
) -> None:
    """Shade the closed-loop modes between ``t0`` and ``t1`` (legend ``labels``) and mark
    the events TD/PO/TO (``events``)."""
    seen = set()
    for mode, a, b in mode_runs(traj):
        lo, hi = max(a, t0), min(b, t1)
        if hi <= lo or mode not in PHASES:
            continue
        color, label = PHASES[mode]
        ax.axvspan(lo, hi, color=color, lw=0, label=label if labels and mode not in seen else None)
        seen.add(mode)
    for ev in traj.events if events else ():
        if t0 <= ev.time <= t1 and ev.name in EVENT_LABELS:
            ax.axvline(ev.time, color="0.5", lw=0.6, ls=":")
            ax.text(
                ev.time,
                1.0,
                EVENT_LABELS[ev.name],
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize=6,
            )


def last_cycle(traj: Trajectory) -> tuple[float, float]:
    """``(t_TD, t_TD')``: the last complete interval between two touchdowns."""
    td = traj.event_times("touchdown")
    if len(td) < 2:
        raise ModelError("the run needs at least two touchdowns (one complete jumping cycle)")
    return float(td[-2]), float(td[-1])


def plot_jumping_cycle(traj: Trajectory, path=None, *, every: int = 3) -> Figure:
    """Fig. 5: the last complete jumping cycle of ``traj`` (a closed loop of
    :func:`~eigengait.control.modal_jumping.modal_jumping`), every ``every``-th sample.

    Left: the points hip/knee/foot in the sagittal plane, TD/TO hip positions dotted, the
    matched radial mode at touchdown (dashed, direction ``y(q_j(TD))``) and the
    touchdown velocity (dash-dotted): the angle between them is the angle of attack.
    Middle: hip displacement from touchdown along and across the mode direction
    (the spring compression along the mode) and the nullspace force ``tau_n`` (eq. 20)
    with the push-off threshold ``eps_tau_n``. Right: hip and knee angle with the
    touchdown configuration the modal matching chose at takeoff (dashed, in flight).
    """
    if every < 1:
        raise ModelError(f"every must be at least 1, got {every}")
    t0, t1 = last_cycle(traj)
    sel = np.flatnonzero((traj.t >= t0) & (traj.t <= t1))
    i_td = event_index(traj, t0)
    st = traj.system.state_names
    x = {n: traj.x[:, st.index(n)] for n in ("q1", "q2", "x_b1d", "x_b2d", "q_td1", "q_td2")}
    pts = {}
    for n in ("hip", "knee", "foot"):  # evaluated on the cycle only
        pts[n] = np.full((len(traj.t), 2), np.nan)
        pts[n][sel] = np.column_stack([outputs_at(traj, f"{n}_{c}", sel) for c in "xz"])
    fig = new_figure(13.0, 4.8)
    ax = fig.add_subplot(1, 3, 1)
    for i in sel[::every]:
        ax.plot(*np.array([pts[n][i] for n in pts]).T, color="0.85", lw=0.5)
    for name, color in (("hip", "red"), ("knee", "green"), ("foot", "blue")):
        ax.plot(*pts[name][sel[::every]].T, ".", color=color, ms=3, label=name)
    for t in [t0, *traj.event_times("liftoff")]:
        if t0 <= t <= t1:
            xh = pts["hip"][event_index(traj, t), 0]
            ax.axvline(xh, ls=":", color="k", lw=0.8)
            label = "TD" if t == t0 else "TO"
            ax.text(
                xh,
                1.0,
                label,
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize=7,
            )
    y_td = outputs_at(traj, "mode_angle", [i_td])[0]
    mode_dir = np.array([np.sin(y_td), -np.cos(y_td)])
    v = np.array([x["x_b1d"][i_td - 1], x["x_b2d"][i_td - 1]])
    alpha_td = np.arctan2(v[0], -v[1])
    hip0, reach = pts["hip"][i_td], 0.06
    ax.plot(
        *np.array([hip0 - reach * mode_dir, hip0 + reach * mode_dir]).T,
        "--",
        color="C3",
        lw=1,
        label=f"mode at TD, y = {y_td:.3f} rad",
    )
    v_dir = v / np.linalg.norm(v)
    ax.plot(
        *np.array([hip0 - reach * v_dir, hip0 + reach * v_dir]).T,
        "-.",
        color="C0",
        lw=1,
        label=f"TD velocity, angle {alpha_td:.3f} rad",
    )
    beta = traj.x[i_td, st.index("beta")]
    ax.plot([], [], " ", label=f"y - angle = {y_td - alpha_td:.3f} (beta = {beta:.3f}) rad")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    ax.set_title("Fig. 5: one jumping cycle between two touchdowns", fontsize=9)

    stance = sel[
        np.isin(np.array(traj.mode)[sel], ("stance_shaping", "stance_pushoff")) & (traj.t[sel] < t1)
    ]
    rel = pts["hip"][stance] - hip0
    ax2 = fig.add_subplot(1, 3, 2)
    shade_phases(ax2, traj, t0, t1)
    ax2.plot(traj.t[stance], 1e3 * rel @ mode_dir, color="C3", label="along the mode")
    normal = np.array([-mode_dir[1], mode_dir[0]])
    ax2.plot(traj.t[stance], 1e3 * rel @ normal, color="C3", ls="--", label="across the mode")
    ax2.set_xlim(t0, t1)
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("hip displacement from TD [mm]")
    ax2.legend(fontsize=6, loc="lower left")
    tw = ax2.twinx()
    tw.plot(traj.t[stance], outputs_at(traj, "tau_n", stance), color="k", lw=0.9, label="tau_n")
    eps = traj.params[traj.system.parameter_names.index("eps_tau_n")]
    tw.axhline(eps, color="k", ls=":", lw=0.8, label="eps_tau_n")
    tw.set_ylabel("tau_n [Nm]")
    tw.legend(fontsize=6, loc="lower right")

    ax3 = fig.add_subplot(1, 3, 3)
    shade_phases(ax3, traj, t0, t1, labels=False)
    ts = traj.t[sel]
    ax3.plot(ts, x["q1"][sel], color="C1", label="hip q1")
    ax3.plot(ts, x["q2"][sel] - x["q1"][sel], color="C2", label="knee q2 - q1")
    flight = sel[np.array(traj.mode)[sel] == "flight_placement"]
    ax3.plot(traj.t[flight], x["q_td1"][flight], "--", color="C1", label="matched q_td (hip)")
    ax3.plot(
        traj.t[flight],
        (x["q_td2"] - x["q_td1"])[flight],
        "--",
        color="C2",
        label="matched q_td (knee)",
    )
    ax3.set_xlim(t0, t1)
    ax3.set_xlabel("t [s]")
    ax3.set_ylabel("angle [rad]")
    ax3.legend(fontsize=6)
    fig.tight_layout()
    return save(fig, path)


def plot_limit_cycle(
    traj: Trajectory, path=None, *, cycles: int = 4, transient: bool = True
) -> Figure:
    """Fig. 6: hip angle ``q1`` vs knee angle ``q2 - q1`` vs trunk height ``x_b2`` over the
    last ``cycles`` touchdown-to-touchdown cycles (older cycles lighter), takeoffs (^) and
    touchdowns (o) marked; with ``transient`` the earlier motion in grey (the approach
    to the limit cycle)."""
    if cycles < 1:
        raise ModelError(f"cycles must be at least 1, got {cycles}")
    td = traj.event_times("touchdown")
    if len(td) < 2:
        raise ModelError("the run needs at least two touchdowns (one complete jumping cycle)")
    st = traj.system.state_names
    hip, knee, z = (traj.x[:, st.index(n)] for n in ("q1", "q2", "x_b2"))
    knee = knee - hip
    fig = new_figure(5.4, 4.6)
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    bounds = td[-min(cycles, len(td) - 1) - 1 :]
    n = len(bounds) - 1
    if transient:
        early = traj.t <= bounds[0]
        ax.plot(hip[early], knee[early], z[early], color="0.75", lw=0.4, label="transient")
    for k, (a, b) in enumerate(pairwise(bounds)):
        sel = (traj.t >= a) & (traj.t <= b)
        shade = 0.35 + 0.65 * (k + 1) / n
        ax.plot(
            hip[sel],
            knee[sel],
            z[sel],
            color=(0.12, 0.47, 0.71, shade),
            lw=0.6 + 0.6 * (k == n - 1),
            label="last cycle" if k == n - 1 else None,
        )
    marks = (("touchdown", "o", "k", "TD"), ("liftoff", "^", "C3", "TO"))
    for name, marker, color, label in marks:
        idx = [event_index(traj, t) for t in traj.event_times(name) if bounds[0] <= t <= bounds[-1]]
        ax.scatter(hip[idx], knee[idx], z[idx], marker=marker, color=color, s=18, label=label)
    ax.tick_params(labelsize=6)
    ax.set_xlabel("hip angle q1 [rad]", fontsize=8)
    ax.set_ylabel("knee angle q2 - q1 [rad]", fontsize=8)
    ax.set_zlabel("trunk height [m]", fontsize=8)
    ax.set_title(f"Fig. 6: limit cycle (last {n} cycles)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save(fig, path)


def plot_takeoff_angle(angles: Sequence[float], target: float, path=None) -> Figure:
    """Fig. 7: the takeoff angle of every jump (solid) and the desired one (dashed)."""
    a = np.asarray(angles, dtype=float).ravel()
    if a.size == 0:
        raise ModelError("plot_takeoff_angle needs at least one takeoff angle")
    fig = new_figure(5.0, 3.0)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(np.arange(1, a.size + 1), a, "-", marker=".", label="takeoff angle alpha_TO")
    ax.axhline(target, ls="--", color="k", label="desired alpha_TO")
    ax.set_xlabel("jump l")
    ax.set_ylabel("takeoff angle [rad]")
    ax.set_title("Fig. 7: convergence of the takeoff angle", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save(fig, path)

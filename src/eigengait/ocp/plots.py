"""Figures of OCP solutions: states and controls over time (generic) and the jumping-leg
figures in the style of Stratmann et al. (2017), Figs. 1-2."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_solution(sol, path: str, *, states: Sequence[str] | None = None) -> str:
    """States (top) and piecewise-constant controls (bottom) at the nodes, phases shaded
    by mode; written to ``path``."""
    plt = _plt()
    ocp = sol.ocp
    names = list(states or ocp.system.state_names[: min(ocp.nx, 6)])
    rows = 1 + (ocp.nv > 0)
    fig, axes = plt.subplots(rows, 1, figsize=(8, 3 * rows), sharex=True, squeeze=False)
    ax = axes[0, 0]
    for n in names:
        ax.plot(*sol.state(n), ".-", ms=2, label=n)
    ax.legend(fontsize=7, ncol=3)
    ax.set_ylabel("states")
    if ocp.nv:
        for n in ocp.control_names:
            t, v = sol.control(n)
            axes[1, 0].step(t, v, where="post", label=n)
        axes[1, 0].legend(fontsize=7)
        axes[1, 0].set_ylabel("controls")
    for a in axes[:, 0]:
        for ph in sol.phases:
            if ph.mode in ("stance", "double"):
                a.axvspan(ph.t[0], ph.t[-1], color="0.9", lw=0)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"{ocp.name}: {sol.method}, {sol.status}, cost {sol.cost:.6g}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_jumping(sol, path: str, *, summary: dict | None = None) -> str:
    """Fig. 1 style: (B) joint coordinates; (C) trunk height with the peak heights and
    their exponential fit on a second axis; (D) the controller amplitude ``theta_hat``.
    The switches of ``theta_hat`` (dotted lines) and the lowest trunk positions of the
    launching compressions (triangles) are marked; stances are shaded."""
    from eigengait.ocp.jumping import jump_summary, standing_state

    plt = _plt()
    s = summary or jump_summary(sol)
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for q in ("q1", "q2"):
        axes[0].plot(*sol.state(q), lw=1, label=q)
    axes[0].set_ylabel("(B) joint angle [rad]")
    axes[0].legend(fontsize=8, loc="upper left")
    z0 = 100 * standing_state()[1]
    t, z = sol.state("x_b2")
    axes[1].plot(t, 100 * z - z0, lw=1, color="k")
    lows = np.array(s.get("lowest_times_s", []))
    if lows.size:
        axes[1].plot(
            lows,
            100 * sol.interpolate(lows)[:, 1] - z0,
            "v",
            ms=4,
            color="C3",
            label="lowest trunk position",
        )
    axes[1].set_ylabel("(C) trunk height over standing [cm]")
    tp, hp = np.array(s["peak_times_s"]), np.array(s["peak_heights_cm"])
    right = axes[1].twinx()
    right.plot(tp, hp, "o", ms=4, color="C0", label="peak heights")
    if "limit_height_cm" in s:
        tt = np.linspace(0, tp[-1], 200)
        fit = s["limit_height_cm"] - s["fit_amplitude_cm"] * np.exp(-tt / s["time_constant_s"])
        right.plot(
            tt,
            fit,
            "--",
            lw=0.8,
            color="C0",
            label=f"fit: {s['limit_height_cm']:.2f} cm, tau {s['time_constant_s']:.2f} s",
        )
    right.set_ylabel("peak height [cm]", color="C0")
    right.set_ylim(min(hp.min(), 0) - 0.2, hp.max() + 0.3)
    right.legend(fontsize=7, loc="center right", framealpha=0.9)
    if lows.size:
        axes[1].legend(fontsize=7, loc="upper left")
    t, v = sol.control("theta_hat")
    axes[2].step(t, v, where="post", color="k", lw=1)
    axes[2].set_ylabel("(D) theta_hat [rad]")
    axes[2].set_xlabel("t [s]")
    for a in axes:
        for ph in sol.phases:
            if ph.mode == "stance":
                a.axvspan(ph.t[0], ph.t[-1], color="0.92", lw=0)
    for ts in s.get("switch_times_s", []):
        for a in axes[1:]:
            a.axvline(ts, ls=":", lw=0.7, color="C3")
    title = f"{sol.ocp.name}: {sol.status}"
    if "alpha_over_pi" in s:
        title += f", alpha* = {s['alpha_over_pi']:.3f} pi"
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_alpha_sweep(
    alphas: np.ndarray, heights_cm: np.ndarray, path: str, *, alpha_star: float | None = None
) -> str:
    """Fig. 2(A) style: final jumping height against the fixed weight angle (units of pi);
    values IPOPT did not solve (NaN) are marked on the axis of the lowest height."""
    plt = _plt()
    a, h = np.asarray(alphas, float) / np.pi, np.asarray(heights_cm, float)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(a, h, "o-", label="solved")
    failed = ~np.isfinite(h)
    if failed.any():
        low = np.nanmin(h) if (~failed).any() else 0.0
        ax.plot(a[failed], np.full(failed.sum(), low), "x", color="C3", label="not solved")
    ax.set_xlim(a.min() - 0.03, a.max() + 0.03)
    if alpha_star is not None:
        ax.axvline(alpha_star / np.pi, ls="--", lw=0.8, label="optimal alpha*")
    ax.legend(fontsize=8)
    ax.set_xlabel("alpha [pi]")
    ax.set_ylabel("final jumping height [cm]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_alpha_t(sol, path: str) -> str:
    """Fig. 2(B, C) style for the ``alpha(t)`` solution: ``theta_hat`` and ``alpha`` over
    the last complete stance against the time since touchdown, and the trunk path
    ``(x_b1, x_b2)`` over the last jump (a loop in the paper)."""
    plt = _plt()
    stances = [k for k, ph in enumerate(sol.phases) if ph.mode == "stance"]
    k = stances[-2] if len(stances) > 1 else stances[-1]
    ph = sol.phases[k]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    tt = ph.t[:-1] - ph.t[0]
    axes[0].step(tt, ph.v[:, 0], where="post", label="theta_hat [rad]")
    ax2 = axes[0].twinx()
    ax2.step(tt, ph.v[:, 1] / np.pi, where="post", color="C1", label="alpha [pi]")
    ax2.axhline(1.75, ls="--", lw=0.8, color="C1")
    axes[0].set_xlabel("time since touchdown [s]")
    axes[0].set_ylabel("theta_hat [rad]")
    ax2.set_ylabel("alpha [pi]")
    last = [p for p in sol.phases[k:] if p.mode in ("stance", "flight")][:2]
    x = np.concatenate([p.x[:, 0] for p in last])
    z = np.concatenate([p.x[:, 1] for p in last])
    axes[1].plot(100 * (x - x[0]), 100 * z, ".-", ms=2)
    axes[1].set_xlabel("x_b1 [cm]")
    axes[1].set_ylabel("x_b2 [cm]")
    axes[1].set_title("trunk path over one jump", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

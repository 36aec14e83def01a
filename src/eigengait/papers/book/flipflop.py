"""Reproduction of the flip-flop benchmark (spec B5, M2-M3; issue 7 acceptance 5) for
``eigengait demo``: the periodic OCP of the flip-flop robot, the closure of its period
under the event-exact simulator, the spectrum of its monodromy matrix and the spectral
radius before and after stability optimisation, with the robustness check.

The spec prints the motion (T = 0.3 s, 0.15 s contact and flight, the initial values) but
no multipliers; the chapter reports an open-loop *stable* flip-flop after optimisation. So
the rows compare our period with the spec's, check that the period closes and that the
optimisation lowers the radius; whether ``rho < 1`` was reached is in the row's note.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eigengait.papers.ledger import Figures, Rows, row

B5 = "Mombaur, Fast Motions 2006 (spec B5)"


M3 = "Mombaur, Fast Motions 2006 (spec M3)"


def flipflop_stability(
    out: Path, *, intervals: int = 10, steps: int = 3, evaluations: int = 6
) -> tuple[Rows, Figures]:
    """Solve the periodic OCP on ``intervals`` per phase, re-find the exact periodic
    solution, then ``evaluations`` fixed-point searches of the stability optimisation
    (demo size; the documented run takes 150-200, minutes) and short perturbed runs."""
    from eigengait.ocp.flipflop import optimise_stability, solve_periodic_flipflop, stable_flipflop

    res = solve_periodic_flipflop(intervals=intervals, steps=steps)
    stab = optimise_stability(
        res, max_evaluations=evaluations, restarts=0, amplitude=2e-3, samples=4, max_steps=6
    )
    opt = stab.optimum
    before, after = opt.initial.spectral_radius, opt.optimum.spectral_radius
    _, stable_fp, stable = stable_flipflop()
    rows = [
        row(
            "flip-flop period (exact periodic solution)",
            res.fixed_point.period,
            0.3,
            tolerance=1e-3,
            unit="s",
            source=B5,
            note="contact and flight fixed at 0.15 s in the OCP; re-found by Newton",
        ),
        row(
            "flip-flop period closes (event-exact simulator, Newton residual)",
            res.fixed_point.residual,
            1e-6,
            compare="at_most",
            source="issue 7 acceptance 4-5",
            note=f"OCP replay (RK4 mesh {intervals} x {steps}) periodicity error "
            f"{res.replay.periodicity_error:.1e}",
        ),
        row(
            "flip-flop spectral radius after optimisation",
            after,
            before,
            compare="at_most",
            source=M3,
            note=f"before {before:.4f}; over {', '.join(opt.free)}; "
            f"{opt.evaluations} fixed-point searches (demo size). The book's optimum is "
            f"open-loop stable (rho < 1); so is ours after the 200 searches of "
            f"docs/ocp-flipflop.md, not at demo size",
        ),
        row(
            "flip-flop stored optimised design: spectral radius",
            stable.spectral_radius,
            1.0,
            compare="at_most",
            source=f"{M3}: an open-loop stable flip-flop",
            note=f"STABLE_DESIGN of eigengait.ocp.flipflop (the 200-evaluation run of "
            f"docs/ocp-flipflop.md), re-analysed: period {stable_fp.period:.4f} s",
        ),
        row(
            "flip-flop perturbed runs: falls within 6 periods (0.2 %)",
            f"{stab.before.fall_fraction:.2f} before, {stab.after.fall_fraction:.2f} after",
            "no more falls after the optimisation (robustness check)",
            compare="check",
            ok=stab.after.fall_fraction <= stab.before.fall_fraction,
            source=M3,
            note=f"mean periods survived {stab.before.steps.mean():.1f} / "
            f"{stab.after.steps.mean():.1f}",
        ),
    ]
    fig = plot_flipflop(res, stab, str(out / "flipflop.png"), stable=stable)
    return rows, [Path(fig).name]


def plot_flipflop(res, stab, path: str, stable=None) -> str:
    """Stick figures of the periodic solution, its feed-forward controls, and the
    multipliers before and after the optimisation (and of the stored stable design,
    ``stable``, a Floquet analysis) against the unit circle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from eigengait import robots
    from eigengait.sim import SimOptions, simulate

    system = robots.get("flipflop")
    x0 = res.fixed_point.state
    tr = simulate(
        system,
        x0,
        params=res.params,
        mode="flight",
        t_final=2 * res.fixed_point.period,
        options=SimOptions(dense_dt=0.01),
    )
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    ax = axes[0]
    for name, colour in (("leg_tip", "C0"), ("arm_tip", "C1")):
        xs, zs = tr.output(f"{name}_x"), tr.output(f"{name}_z")
        hx, hz = tr.output("hinge_x"), tr.output("hinge_z")
        for i in range(0, len(tr.t), 3):
            ax.plot([hx[i], xs[i]], [hz[i], zs[i]], color=colour, lw=0.8, alpha=0.7)
    ax.plot(tr.output("hinge_x"), tr.output("hinge_z"), "k-", lw=1.2, label="hinge")
    ax.axhline(0, color="0.4", lw=0.8)
    ax.set_aspect("equal")
    ax.set_title("two periods (blue: leg, orange: arm; they swap at touchdown)", fontsize=9)
    ax.legend(loc="upper right")
    ax = axes[1]
    t = tr.t
    for name in ("torque_l", "torque_a"):
        ax.plot(t, tr.output(name), label=name)
    ax.plot(t, 100 * tr.output("u_SEA_total"), label="u_SEA [cm]")
    ax.set_xlabel("t [s]")
    ax.set_title("feed-forward controls [Nm]")
    ax.legend()
    ax = axes[2]
    th = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.cos(th), np.sin(th), color="0.6", lw=0.8)
    for ev, mark, label in (
        (stab.optimum.initial, "x", "OCP optimum"),
        (stab.optimum.optimum, "o", "stability-optimised"),
    ):
        mu = np.asarray(ev.floquet.nontrivial)
        ax.plot(mu.real, mu.imag, mark, label=f"{label}: rho = {ev.spectral_radius:.3f}")
    if stable is not None:
        mu = np.asarray(stable.nontrivial)
        ax.plot(
            mu.real,
            mu.imag,
            "s",
            mfc="none",
            label=f"stored design: rho = {stable.spectral_radius:.3f}",
        )
    ax.set_aspect("equal")
    ax.set_title("monodromy multipliers")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path

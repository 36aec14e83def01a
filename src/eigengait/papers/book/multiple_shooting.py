"""Reproductions of the OCP layer (issue 7) for ``eigengait demo``.

* ``ocp_tutorial``: spec M1's tutorial problem, single vs multiple shooting iterations;
* ``ocp_periodic_slip``: the energy-optimal periodic gait of the actuated SLIP, replayed
  event-exactly, with its Floquet multipliers (a regression of docs/ocp.md);
* ``oja_jumping``: Stratmann et al. (2017) Fig. 1: the optimal constant-weight jumping
  reference on the rigid-ground ``jumping_leg`` (``jumps`` jumps; the paper's 8 at full
  size, 2 at demo size);
* ``oja_alpha``: Fig. 2: the fixed-``alpha`` sweep and the time-varying ``alpha(t)``.

Tolerances are ours (the paper's CAD inertias are unknown, the model assumptions of
:mod:`eigengait.ocp.jumping` apply); each row says so.

Demo reproductions of the real-time NMPC and the stability optimisation (issue 7, spec
M1 and M3; see :mod:`eigengait.papers.registry`).

* ``nmpc_rti``: the spec M1 tutorial system in closed loop under the real-time iteration
  against the IPOPT-converged NMPC, and the cart-pendulum stabilised with a model
  mismatch;
* ``compass_stability``: the spectral radius of the compass gait minimised over the
  retraction speed, with the robustness check by perturbed runs.

The book prints no closed-loop numbers for these: the rows state its qualitative claims
and check them against the tolerances documented in ``docs/ocp-realtime.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from eigengait.papers.ledger import Figures, Rows, row

M1 = "Diehl, Bock, Diedam, Wieber, Fast Motions 2006 (spec M1)"


def ocp_tutorial(out: Path) -> tuple[Rows, Figures]:
    from eigengait.ocp.plots import plot_solution
    from eigengait.ocp.tutorial import compare_shooting, solve_tutorial

    res = compare_shooting()
    ms, ss = res["multiple_shooting/gauss-newton"], res["single_shooting/gauss-newton/no bound"]
    rows = [
        row(
            "multiple shooting, Gauss-Newton SQP iterations",
            ms["iterations"],
            3,
            tolerance=1,
            source=f"{M1}: 1 + 2 iterations",
            note="full steps, tol 1e-5; tolerance ours",
        ),
        row(
            "single shooting (u = 0), Gauss-Newton SQP iterations",
            ss["iterations"],
            7,
            tolerance=2,
            source=M1,
            note="without the state bound: with it the first QP "
            "is infeasible (reported as failure)",
        ),
        row(
            "multiple shooting needs fewer iterations",
            ms["iterations"],
            "MS fewer than SS (Gauss-Newton and IPOPT)",
            compare="check",
            ok=ms["iterations"] < ss["iterations"]
            and res["multiple_shooting/ipopt"]["iterations"]
            < res["single_shooting/ipopt"]["iterations"],
            source=M1,
        ),
        row(
            "optimal cost",
            ms["cost"],
            0.0061893,
            tolerance=1e-6,
            source="docs/ocp.md (regression, N = 30, RK4)",
        ),
    ]
    fig = plot_solution(solve_tutorial("multiple_shooting"), str(out / "ocp_tutorial.png"))
    return rows, [Path(fig).name]


M1_SOURCE = "Diehl, Bock, Diedam, Wieber, Fast Motions 2006 (spec M1)"


def nmpc_rti(out: Path, samples: int = 40) -> tuple[Rows, Figures]:
    """Tutorial closed loop (plant growth 10 % faster than the model), RTI vs converged
    NMPC, and the cart-pendulum stabilised from 0.3 rad with a 20 % heavier pole."""
    from eigengait.ocp.nmpc import ConvergedNMPC, RealTimeIteration
    from eigengait.ocp.nmpc_loop import closed_loop
    from eigengait.ocp.nmpc_models import cart_pendulum_nmpc_problem, tutorial_nmpc_problem

    tut = tutorial_nmpc_problem()
    rti = closed_loop(RealTimeIteration(tut), [0.5], samples, plant_params={"c": 1.1})
    ref = closed_loop(ConvergedNMPC(tut), [0.5], samples, plant_params={"c": 1.1})
    cart = cart_pendulum_nmpc_problem()
    pend = closed_loop(
        RealTimeIteration(cart), {"theta": 0.3}, 80, plant_params={"m_p": 0.12}, guess="reference"
    )
    dx = float(np.abs(rti.x - ref.x).max())
    qp_per_sample = rti.counters["qp_solves"] / samples
    ipopt_iter = float(np.mean(ref.counters["ipopt_iterations"]))
    rows = [
        row(
            "nmpc.tutorial |x_RTI - x_converged| max",
            dx,
            2e-3,
            compare="at_most",
            source=M1_SOURCE,
            note="RTI close to the converged NMPC (tolerance of docs/ocp-realtime.md)",
        ),
        row(
            "nmpc.tutorial QP solves per sample",
            qp_per_sample,
            1.0,
            tolerance=0.0,
            source=M1_SOURCE,
            note=f"one SQP iteration per sample; IPOPT needed {ipopt_iter:.1f} on average",
        ),
        row(
            "nmpc.tutorial |x| after the run",
            float(abs(rti.x[-1, 0])),
            0.05,
            compare="at_most",
            source=M1_SOURCE,
            note=f"from x = 0.5, {samples} samples of 0.1 s, plant c = 1.1",
        ),
        row(
            "nmpc.cart_pendulum |theta| after 4 s",
            float(abs(pend.state("theta")[-1])),
            0.02,
            compare="at_most",
            source=M1_SOURCE,
            note="zoo cart_pendulum, pole 20 % heavier than the model, |F| <= 10 N",
        ),
    ]
    fig = Figure(figsize=(9, 6))
    ax = fig.subplots(2, 2)
    ax[0, 0].plot(rti.t, rti.x[:, 0], "o-", ms=3, label="RTI")
    ax[0, 0].plot(ref.t, ref.x[:, 0], "--", label="converged (IPOPT)")
    ax[0, 0].set(ylabel="x", title="tutorial ODE (spec M1)")
    ax[0, 0].legend()
    ax[1, 0].step(rti.t[:-1], rti.u[:, 0], where="post", label="RTI")
    ax[1, 0].step(ref.t[:-1], ref.u[:, 0], "--", where="post", label="converged")
    ax[1, 0].set(xlabel="t [s]", ylabel="u")
    ax[0, 1].plot(pend.t, pend.state("theta"), label="theta [rad]")
    ax[0, 1].plot(pend.t, pend.state("x"), label="x [m]")
    ax[0, 1].set(title="cart-pendulum, RTI")
    ax[0, 1].legend()
    ax[1, 1].step(pend.t[:-1], pend.u[:, 0], where="post")
    ax[1, 1].set(xlabel="t [s]", ylabel="F [N]")
    fig.tight_layout()
    name = "nmpc-rti.png"
    fig.savefig(out / name, dpi=100)
    return rows, [name]

"""Reproductions of the eigenmodes paper (Lakatos, Friedl, Albu-Schaeffer, RA-L 2017; see
:mod:`eigengait.papers.registry`):

* :func:`eigenmodes_fig4`: Fig. 4, the pantograph leg on its radial mode;
* :func:`modes_reference`: the modes layer's reference table
  (:mod:`eigengait.papers.modes_reference`) with the matched two-segment leg's mode field
  (eq. 12);
* :func:`modal_hopping_repro`: the planar quadruped with two modal legs hopping with
  radial energy injection and polar speed control, trunk pitch locked and free, and its
  efficiency ``eta`` (section V-B, eq. 25). The paper's ``eta`` (maximum 1.69, Fig. 6) is
  measured on the robot of Fig. 5, so those rows are ``other-system``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from eigengait.papers.ledger import Figures, Rows, row
from eigengait.papers.modes_reference import REFERENCE, ledger_row


def eigenmodes_fig4(out: Path, *, t_final: float = 3.3) -> tuple[Rows, Figures]:
    """Eigenmodes paper, section V-A and Fig. 4: the pantograph leg released 15 deg along
    its radial mode. Case 1 (matched, eq. 21) stays on the straight line ``z1 = zd1 = 0``;
    case 2 (``alpha`` 1.5 times eq. 21) couples into the other mode."""
    from eigengait.modes import eigenvector_residual, simulate_on_mode
    from eigengait.robots import pantograph_leg
    from eigengait.viz.modes_plots import plot_modal_invariance

    W = pantograph_leg.modal_matrix_eq22(1.0)
    q0 = W @ np.array(pantograph_leg.Z_EQ)  # the 30 deg equilibrium on the radial mode
    dists, residual = {}, {}
    for case in (1, 2):
        system = pantograph_leg.build(case=case)
        res = eigenvector_residual(
            system, W[:, 1], q0, z=np.linspace(-0.6, 0.6, 13), zd=np.linspace(-4.0, 4.0, 9)
        )
        residual[case] = float(res.max_residual)
        _, dists[case] = simulate_on_mode(
            system, W[:, 1], q0, math.radians(-15.0), t_final=t_final, W=W, label=f"case {case}"
        )
    fig = "eigenmodes-fig4.png"
    plot_modal_invariance(
        [dists[1], dists[2]],
        out / fig,
        labels=["case 1 (matched, eq. 21)", "case 2 (alpha = 1.5 x eq. 21)"],
        title="eigenmodes paper Fig. 4: pantograph leg released 15 deg along the radial mode",
    )
    d1, d2 = dists[1], dists[2]
    span = f"over {d1.t[-1]:.2f} s"
    rows = [
        ledger_row(REFERENCE["fig4.case1_max_abs_z1"], float(np.abs(d1.z[:, 0]).max()), note=span),
        ledger_row(REFERENCE["fig4.case1_max_abs_z1d"], float(np.abs(d1.zd[:, 0]).max())),
        ledger_row(REFERENCE["fig4.case1_straightness"], float(d1.straightness)),
        ledger_row(REFERENCE["fig4.case2_max_abs_z1"], float(np.abs(d2.z[:, 0]).max())),
        row(
            "fig4.case1_eq7_residual_force (nonlinear eigenvector, 13 x 9 grid of z, zd)",
            residual[1],
            "w = const. is an eigenvector of (1) (Definition 1, eq. 7): case #1 on its mode",
            kind="published-statement",
            claim="we may conclude that even in the presence of nonlinear elasticities, "
            "Coriolis/centrifugal and gravitational effects, the dynamics of the radial mode "
            "is invariant in a sense that once the system reaches the mode it will remain "
            "there for all future time.",
            place="Sect. V-A, Definition 1, eq. 7",
            target=0.0,
            tolerance=1e-8,
            tolerance_reason="numerical: eq. 7 holds identically; round-off of the residual",
            unit="N m",
            source="eigenmodes paper, Definition 1 and eq. 7",
        ),
        row(
            "fig4.case2_eq7_residual_force (not an eigenvector)",
            residual[2],
            "a fully coupled motion of the joints q_1 vs. q_2 results (case #2)",
            kind="published-statement",
            claim="For the case #2, where the elastic parameter alpha violates the condition "
            "(21) ..., a fully coupled motion of the joints q_1 vs. q_2 results (see, Fig. 4(b)).",
            place="Sect. V-A, Fig. 4b",
            target=1e-5,
            compare="at_least",
            unit="N m",
            source="eigenmodes paper, V-A case 2 (bound: ours, the mode is not invariant)",
        ),
    ]
    return rows, [fig]


def modes_reference(out: Path, *, grid_points: int = 15) -> tuple[Rows, Figures]:
    """Every entry of :func:`eigengait.papers.modes_reference.reproduce` except the Fig. 4 rows
    (those come from ``eigenmodes_fig4``), and the mode field of the matched two-segment
    leg (``m_l = 0``, ``k1 = k2``): eigenvectors along the columns of W of eq. 12."""
    from eigengait import robots
    from eigengait.modes import mode_field
    from eigengait.papers.modes_reference import reproduce

    names = [n for n in REFERENCE if not n.startswith("fig4.")]
    rows = [ledger_row(REFERENCE[r["name"]], r["ours"]) for r in reproduce(names)]
    leg = robots.get("two_segment_leg")
    field = mode_field(
        leg,
        {"q1": np.linspace(-0.9, -0.1, grid_points), "q2": np.linspace(0.2, 1.0, grid_points)},
        params={"m_l": 0.0},
    )
    fig = "modes-two-segment-eq12.png"
    field.plot(
        out / fig,
        title="eigenmodes paper eq. 12: matched two-segment leg (m_l = 0, k1 = k2)\n"
        "eigenvectors along (1, 1) and (1, -1) everywhere (the modes swap order where the "
        "frequencies cross)",
    )
    return rows, [fig]


EIGENMODES_SOURCE = "Lakatos, Friedl, Albu-Schaeffer, RA-L 2017, section V-B"
ETA_CLAIM = (
    "As can be seen in Fig. 6, the positive work performed by the joints surpasses the "
    "positive work of the motors by a maximum factor of 1.69. This clearly validates the "
    "energy efficiency of the modal leg design."
)


def modal_hopping_repro(
    out: Path, *, t_final: float = 6.0, t_pitch: float = 6.0
) -> tuple[Rows, Figures]:
    """The modal quadruped hopping from a drop, with the trunk pitch locked (``t_final``
    seconds) and free (``t_pitch`` seconds, with the pitch terms of the controller):
    ``eta`` of eq. 25 per hop (Fig. 6), the forward speed reached by the polar law and, with
    the pitching trunk, the largest pitch over the last period."""
    from eigengait.control.modal_hopping import GAINS
    from eigengait.control.modal_hopping_study import (
        efficiency,
        hop_quadruped,
        pitch_amplitude,
        takeoff_states,
    )
    from eigengait.sim import SimOptions
    from eigengait.viz.modal_hopping_plots import plot_hopping_efficiency
    from eigengait.viz.plots import DPI

    v_des = GAINS["v_des"][0]
    source = (
        f"{EIGENMODES_SOURCE}, eq. 25 and Fig. 6: measured on the quadruped robot of Fig. 5 "
        "(other system); a simulation need only show eta > 1 (spec A)"
    )
    rows, figs = [], []
    dense = SimOptions(rtol=1e-9, atol=1e-9, max_events=5000, dense_dt=1e-3)  # for max |phi|
    for pitch, t_end, label in ((False, t_final, ""), (True, t_pitch, ".pitch_free")):
        traj = hop_quadruped(t_end, pitch=pitch, options=dense if pitch else None)
        x = takeoff_states(traj)
        names = traj.system.state_names
        wj, wm = x[:, names.index("W_joint")], x[:, names.index("W_motor")]
        figs.append(f"quadruped{'-pitch' if pitch else ''}-eta.png")
        etas = np.diff(wj) / np.diff(wm)
        fig = plot_hopping_efficiency(traj, etas)
        if pitch:  # the trunk pitch beside height and speed
            fig.axes[1].plot(traj.t, traj.output("pitch") / 10, label="pitch / 10 [rad]")
            fig.axes[1].legend(fontsize=7)
        Path(out).mkdir(parents=True, exist_ok=True)
        fig.savefig(Path(out) / figs[-1], dpi=DPI)
        trunk = "pitching trunk (k_phi, d_phi, c_world)" if pitch else "trunk pitch locked"
        rows += [
            row(
                f"modal_hopping{label}.eta (last period)",
                efficiency(traj),
                "1.69",
                kind="other-system",
                claim=ETA_CLAIM,
                place="Sect. V-B, eq. 25, Fig. 6",
                target=1.0,
                compare="at_least",
                source=source,
                note=(
                    f"{len(x)} hops; {trunk}; the sign of the effect (eta > 1) is compared, "
                    f"not the robot's 1.69; largest eta over the hops after the first two "
                    f"{np.max(etas[2:]) if etas.size > 2 else float('nan'):.3f}"
                ),
                cause="the joints do less positive work than the motors",
            ),
            row(
                f"modal_hopping{label}.forward_speed (last takeoff)",
                float(x[-1, names.index("xd")]),
                None,
                kind="regression",
                target=v_des,
                tolerance=5e-3,
                unit="m/s",
                source=f"{EIGENMODES_SOURCE} (the paper prints no speed: the target is our "
                "setting v_des of the low-gain polar speed law)",
                note=trunk,
                cause="the polar speed law no longer reaches its setting",
            ),
        ]
        if pitch:
            largest = float(np.abs(traj.output("pitch")).max())
            rows.append(
                row(
                    "modal_hopping.pitch_free.max_abs_pitch (last period)",
                    pitch_amplitude(traj),
                    None,
                    kind="regression",
                    target=math.pi / 4,
                    compare="at_most",
                    ok=largest < np.pi / 4,
                    unit="rad",
                    source=f"{EIGENMODES_SOURCE} (the robot hops; no pitch control or "
                    "pitch number printed)",
                    note=f"largest |phi| of the run {largest:.3g} rad (< pi/4 passes)",
                    cause="the pitching trunk tips over",
                )
            )
    return rows, figs

"""Demo reproductions of the modes layer: the eigenmodes paper's Fig. 4, the modes
reference table and modal matching (see :mod:`eigengait.cli.demo_reproductions`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from eigengait.cli.repro_rows import (
    Figures,
    Rows,
    _ref_row,
    row,
)


def eigenmodes_fig4(out: Path, *, t_final: float = 3.3) -> tuple[Rows, Figures]:
    """Eigenmodes paper, section V-A and Fig. 4: the pantograph leg released 15 deg along
    its radial mode. Case 1 (matched, eq. 21) stays on the straight line ``z1 = zd1 = 0``;
    case 2 (``alpha`` 1.5 times eq. 21) couples into the other mode."""
    from eigengait.modes import eigenvector_residual, simulate_on_mode
    from eigengait.modes.reference import REFERENCE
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
        _ref_row(REFERENCE["fig4.case1_max_abs_z1"], float(np.abs(d1.z[:, 0]).max()), note=span),
        _ref_row(REFERENCE["fig4.case1_max_abs_z1d"], float(np.abs(d1.zd[:, 0]).max())),
        _ref_row(REFERENCE["fig4.case1_straightness"], float(d1.straightness)),
        _ref_row(REFERENCE["fig4.case2_max_abs_z1"], float(np.abs(d2.z[:, 0]).max())),
        row(
            "fig4.case1_eq7_residual_force (nonlinear eigenvector, 13 x 9 grid of z, zd)",
            residual[1],
            0.0,
            tolerance=1e-8,
            unit="N m",
            source="eigenmodes paper, Definition 1 and eq. 7 (tolerance: the demo's)",
        ),
        row(
            "fig4.case2_eq7_residual_force (not an eigenvector)",
            residual[2],
            1e-5,
            compare="at_least",
            unit="N m",
            source="eigenmodes paper, V-A case 2: the mode is not invariant",
        ),
    ]
    return rows, [fig]


def modes_reference(out: Path, *, grid_points: int = 15) -> tuple[Rows, Figures]:
    """Every entry of :func:`eigengait.modes.reference.reproduce` except the Fig. 4 rows
    (those come from ``eigenmodes_fig4``), and the mode field of the matched two-segment
    leg (``m_l = 0``, ``k1 = k2``): eigenvectors along the columns of W of eq. 12."""
    from eigengait import robots
    from eigengait.modes import mode_field
    from eigengait.modes.reference import REFERENCE, reproduce

    names = [n for n in REFERENCE if not n.startswith("fig4.")]
    rows = [_ref_row(REFERENCE[r["name"]], r["ours"]) for r in reproduce(names)]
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


def modal_matching(out: Path, *, turn_deg: float = 20.0) -> tuple[Rows, Figures]:
    """Modal matching paper, eq. 18 on the pinned two-segment leg (task coordinates of the
    hip, no gravity): from ``q = (-0.6, 0.5)`` to a direction ``turn_deg`` off the mode at
    the start; then the deflection test of Fig. 4a (the hip pushed along the desired
    direction, springs at rest) at the matched and at the start configuration."""
    from eigengait.modes import linear_modes, match_mode, simulate_deflection
    from eigengait.modes.reference import MATCHING, REFERENCE
    from eigengait.robots import two_segment_leg
    from eigengait.viz.modes_plots import plot_deflection, plot_matching_history

    leg = two_segment_leg.build(gravity=False)
    start = {"q1": -0.6, "q2": 0.5}
    w0 = linear_modes(leg, start, task="hip", target=(0.0, -1.0)).mode()
    a = math.radians(turn_deg)
    target = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]) @ w0
    res = match_mode(leg, target, start, task="hip")
    figs = ["matching-two-segment-history.png", "matching-two-segment-deflection.png"]
    plot_matching_history(
        res,
        out / figs[0],
        title=f"modal matching (eq. 18), two-segment leg, hip direction turned {turn_deg:g} deg:"
        f" {res.status} in {res.iterations} iterations, residual {res.residual:.2g}",
    )
    dev = {}
    runs = []
    for name, cfg in (("matched", res.best), ("start", start)):
        _, d = simulate_deflection(
            leg,
            cfg,
            target,
            speed=0.05,
            t_final=0.05,
            task="hip",
            inputs={"theta1": cfg["q1"], "theta2": cfg["q2"]},
            label=f"{name} configuration",
        )
        dev[name] = float(d.distance_q.max() / max(np.abs(d.amplitude).max(), 1e-300))
        runs.append(d)
    plot_deflection(
        runs, out / figs[1], title="matching paper Fig. 4a: two-segment leg, hip deflection"
    )
    ang = math.degrees(float(res.angles[-1]))
    rows = [
        row(
            "matching.two_segment_converged",
            f"{res.status} in {res.iterations} iterations",
            "converges to the desired direction (Newton on eq. 18)",
            compare="check",
            ok=res.status == "converged",
            source=f"{MATCHING}, eqs. 14-18",
            note=f"q = ({res.best['q1']:.4f}, {res.best['q2']:.4f}) rad",
        ),
        _ref_row(REFERENCE["matching.eq18_residual"], float(res.residual)),
        row(
            "matching.eq18_final_angle_to_target",
            ang,
            0.0,
            tolerance=1e-8,
            unit="deg",
            source=f"{MATCHING}, eq. 18 (tolerance: the demo's)",
        ),
        row(
            "matching.fig4a_deflection_deviation_matched",
            100 * dev["matched"],
            1.0,
            compare="at_most",
            unit="% of the amplitude",
            source=f"{MATCHING}, Fig. 4a: the hip moves along the dashed line (bound: demo's)",
        ),
        row(
            "matching.fig4a_deflection_deviation_start",
            100 * dev["start"],
            1000 * dev["matched"],
            compare="at_least",
            unit="% of the amplitude",
            source=f"{MATCHING}, Fig. 4a: unmatched, off the line (>= 10 x matched)",
        ),
    ]
    return rows, figs


# -- orbits layer: SLIP ------------------------------------------------------------------------

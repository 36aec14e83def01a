"""Demo reproductions of the modes layer: the eigenmodes paper's Fig. 4, the modes
reference table and modal matching (see :mod:`eigengait.papers.registry`).

Demo reproductions of the modal controllers (issue 6, items 2 and 4):

* :func:`modal_jumping_repro`: modal matching jumping of the leg on a translating trunk
  (modal matching paper, section VI, Figs. 5-9): the takeoff angle converging to its
  target, the fixed point of the closed-loop return map at takeoff and its multipliers,
  nominal and with the controller's stiffness and trunk inertia off by +-10 %, and the
  fixed point beside the captions' ``chi*`` (:mod:`eigengait.papers.modal_matching_fixed_point`);
* :func:`modal_hopping_repro`: the planar quadruped with two modal legs hopping with
  radial energy injection and polar speed control, trunk pitch locked and free, and its
  efficiency ``eta`` (eigenmodes paper, section V-B, eq. 25).

The papers print fixed points that depend on unprinted parameters (spec B: "reproduce the
structure, not the digits"), so the rows compare statements, not digits.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from eigengait.papers.ledger import (
    Figures,
    Rows,
    _ref_row,
    row,
)


def modal_matching(out: Path, *, turn_deg: float = 20.0) -> tuple[Rows, Figures]:
    """Modal matching paper, eq. 18 on the pinned two-segment leg (task coordinates of the
    hip, no gravity): from ``q = (-0.6, 0.5)`` to a direction ``turn_deg`` off the mode at
    the start; then the deflection test of Fig. 4a (the hip pushed along the desired
    direction, springs at rest) at the matched and at the start configuration."""
    from eigengait.modes import linear_modes, match_mode, simulate_deflection
    from eigengait.papers.modes_reference import MATCHING, REFERENCE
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


MATCHING_SOURCE = "Lakatos, Albu-Schaeffer, RA-L 2016, section VI"


def modal_jumping_repro(
    out: Path, *, t_final: float = 4.0, returns: int = 10
) -> tuple[Rows, Figures]:
    """Figs. 5-9 of the modal matching paper with rows for Fig. 7, the multipliers of
    Figs. 8-9 and the fixed point beside the captions' ``chi*``. One hop of ``t_final``
    seconds gives Figs. 5-7; each of the three fixed points (nominal, +-10 %) is solved
    from its last takeoff and followed for ``returns`` hops from the same perturbed start
    (Figs. 8-9)."""
    from eigengait.control.modal_jumping import GAINS
    from eigengait.control.modal_jumping_study import (
        ReturnMapRun,
        closed_loop_fixed_point,
        convergence_run,
        hop,
        takeoff_angles,
        takeoff_states,
    )
    from eigengait.viz.modal_jumping_map_plots import (
        plot_initial_condition_convergence,
        plot_return_map,
    )
    from eigengait.viz.modal_jumping_plots import (
        plot_jumping_cycle,
        plot_limit_cycle,
        plot_takeoff_angle,
    )

    out = Path(out)
    target = GAINS["alpha_to_des"][0]
    traj = hop(t_final)
    angles = takeoff_angles(traj)
    figs = ["mm-fig5-cycle.png", "mm-fig6-limit-cycle.png", "mm-fig7-takeoff.png"]
    plot_jumping_cycle(traj, out / figs[0])
    plot_limit_cycle(traj, out / figs[1])
    plot_takeoff_angle(angles, target, out / figs[2])
    rows = [
        row(
            "modal_jumping.takeoff_angle (last hop)",
            float(angles[-1]),
            target,
            tolerance=0.01,
            unit="rad",
            source=f"{MATCHING_SOURCE}, Fig. 7 (converges to the desired angle)",
            note=f"{len(angles)} hops, first {angles[0]:.3f} rad",
        )
    ]
    runs: dict = {}
    start: dict[str, float] = {}
    for label, scales in MODEL_ERRORS:
        fp, floq, pmap = closed_loop_fixed_point(
            guess=takeoff_states(traj)[-1], k_scale=scales[0], m_t_scale=scales[1]
        )
        if not start:  # Figs. 8-9 start all runs from the same perturbed nominal state
            start = fp.state_dict()
            for name, dx in PERTURBATION.items():
                start[name] += dx
        run_traj, dchi = convergence_run(pmap, fp, start, hops=returns)
        runs[label] = ReturnMapRun(fp, floq, run_traj, dchi)
        radius = float(np.abs(floq.multipliers).max())
        x = fp.state_dict()
        rows.append(
            row(
                f"modal_jumping.max |multiplier| at takeoff ({label})",
                radius,
                1.0,
                compare="at_most",
                source=f"{MATCHING_SOURCE}, Figs. 8-9 (all eigenvalue magnitudes < 1)",
                note=(
                    f"fixed point converged: {fp.converged}; forward speed "
                    f"{x['x_b1d']:.3f} m/s, takeoff angle "
                    f"{np.arctan2(x['x_b1d'], x['x_b2d']):.4f} rad; |chi_k - chi*| "
                    f"{np.abs(dchi[0]).max():.3g} -> {np.abs(dchi[-1]).max():.2g} in "
                    f"{len(dchi) - 1} returns"
                ),
            )
        )
        rows[-1]["ok"] = rows[-1]["ok"] and radius < 1.0 and fp.converged
    figs += ["mm-fig8-initial-conditions.png", "mm-fig9-return-map.png"]
    plot_initial_condition_convergence(runs["nominal"], out / figs[3])
    plot_return_map(runs, out / figs[4])
    rows += _paper_fixed_point_rows(runs, traj.system)
    return rows, figs


# the +-10 % model errors of Fig. 9 (controller stiffness, trunk mass), alternating signs
MODEL_ERRORS = (
    ("nominal", (1.0, 1.0)),
    ("k +10 %, m_t -10 %", (1.1, 0.9)),
    ("k -10 %, m_t +10 %", (0.9, 1.1)),
)


# the perturbation of the initial conditions of Figs. 8-9 (the paper prints none)
PERTURBATION = {"q1": 0.02, "q2": -0.02, "x_b1d": 0.02}


def _paper_fixed_point_rows(runs: dict, system) -> Rows:
    """Rows comparing our takeoff fixed points with the captions' ``chi*`` (Figs. 8-9):
    the reading of the eight entries, and the structure that does not depend on the
    parameters the paper does not print."""
    from eigengait.papers.modal_matching_fixed_point import (
        PAPER_FIXED_POINTS,
        check_reading,
        relative_shift,
        structure,
        to_paper_coordinates,
    )
    from eigengait.robots import jumping_leg

    plant = jumping_leg.build(ground="rigid")
    source = f"{MATCHING_SOURCE}, caption of"
    rows = []
    for fig, chi in PAPER_FIXED_POINTS.items():
        chk = check_reading(chi, plant)
        rows.append(
            row(
                f"modal_jumping.chi* reading ({fig}): hip velocity direction from q_j, qd_j",
                chk.joint_velocity_angle,
                chk.velocity_angle,
                tolerance=0.05,
                unit="rad",
                source=f"{source} {fig} (atan2 of the printed xd_b, zd_b)",
                note=(
                    f"entries read as (x_b, z_b, q_hip, q_knee rel., xd_b, zd_b, qd_hip, "
                    f"qd_knee); an absolute knee angle would give "
                    f"{chk.absolute_reading_angle:.3f} rad; implied segment length "
                    f"{chk.segment_length:.4f} m (jumping_leg 0.08 m); tolerance: 2-digit "
                    f"rounding and a foot not at rest on compliant ground"
                ),
            )
        )
    chi = {k: to_paper_coordinates(r.fixed_point.state_dict(), system) for k, r in runs.items()}
    ours, paper = structure(chi["nominal"]), structure(PAPER_FIXED_POINTS["Fig. 8"])
    fmt = ", ".join
    rows.append(
        row(
            "modal_jumping.chi* (nominal) in the paper's coordinates: sign structure",
            f"({fmt(f'{v:.3g}' for v in chi['nominal'])})",
            f"({fmt(f'{v:g}' for v in PAPER_FIXED_POINTS['Fig. 8'])})",
            compare="check",
            ok=ours.signs_agree and paper.signs_agree,
            source=f"{source} Fig. 8",
            note=(
                "z_b < 0, xd_b, zd_b > 0, knee extending, hip rate against knee rate; "
                "digits not comparable (the paper prints no parameters or gains); our "
                "knee bends forward (q_knee > 0), the paper's backward; takeoff angle "
                f"{ours.takeoff_angle:.3f} (our target) vs {paper.takeoff_angle:.3f} rad"
            ),
        )
    )
    rows.append(
        row(
            "modal_jumping.chi* (nominal): hip rate / knee rate at takeoff",
            ours.rate_ratio,
            paper.rate_ratio,
            tolerance=0.05,
            source=f"{source} Fig. 8",
            note="-1/2: the leg extends along its axis; the rest is its rotation at takeoff",
        )
    )
    shift = max(relative_shift(chi["nominal"], c) for k, c in chi.items() if k != "nominal")
    published = relative_shift(PAPER_FIXED_POINTS["Fig. 8"], PAPER_FIXED_POINTS["Fig. 9"])
    rows.append(
        row(
            "modal_jumping.chi* shift under the +-10 % model error (largest relative)",
            shift,
            published,
            compare="check",
            ok=shift <= 0.1,
            source=f"{source} Figs. 8-9 ('a slightly changed ... fixed point')",
            note="criterion: below the 10 % parameter error; angle and velocity entries",
        )
    )
    return rows

"""Demo reproductions of the modal controllers (issue 6, items 2 and 4):

* :func:`modal_jumping_repro`: modal matching jumping of the leg on a translating trunk
  (modal matching paper, section VI, Figs. 5-9): the takeoff angle converging to its
  target, the fixed point of the closed-loop return map at takeoff and its multipliers,
  nominal and with the controller's stiffness and trunk inertia off by +-10 %, and the
  fixed point beside the captions' ``chi*`` (:mod:`eigengait.control.modal_jumping_paper`);
* :func:`modal_hopping_repro`: the planar quadruped with two modal legs hopping with
  radial energy injection and polar speed control, trunk pitch locked and free, and its
  efficiency ``eta`` (eigenmodes paper, section V-B, eq. 25).

The papers print fixed points that depend on unprinted parameters (spec B: "reproduce the
structure, not the digits"), so the rows compare statements, not digits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eigengait.cli.repro_rows import Figures, Rows, row

MATCHING_SOURCE = "Lakatos, Albu-Schaeffer, RA-L 2016, section VI"
EIGENMODES_SOURCE = "Lakatos, Friedl, Albu-Schaeffer, RA-L 2017, section V-B"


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
    from eigengait.control.modal_jumping_paper import (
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
        f"{EIGENMODES_SOURCE}, eq. 25 and Fig. 6 (experiment: max 1.69; a simulation need "
        "only show eta > 1)"
    )
    rows, figs = [], []
    dense = SimOptions(rtol=1e-9, atol=1e-9, max_events=5000, dense_dt=1e-3)  # for max |phi|
    for pitch, t_end, label in ((False, t_final, ""), (True, t_pitch, ".pitch_free")):
        traj = hop_quadruped(t_end, pitch=pitch, options=dense if pitch else None)
        x = takeoff_states(traj)
        names = traj.system.state_names
        wj, wm = x[:, names.index("W_joint")], x[:, names.index("W_motor")]
        figs.append(f"quadruped{'-pitch' if pitch else ''}-eta.png")
        fig = plot_hopping_efficiency(traj, np.diff(wj) / np.diff(wm))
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
                1.0,
                compare="at_least",
                source=source,
                note=f"{len(x)} hops; {trunk}",
            ),
            row(
                f"modal_hopping{label}.forward_speed (last takeoff)",
                float(x[-1, names.index("xd")]),
                v_des,
                tolerance=5e-3,
                unit="m/s",
                source=f"{EIGENMODES_SOURCE} (low-gain polar speed law; target is our setting)",
                note=trunk,
            ),
        ]
        if pitch:
            largest = float(np.abs(traj.output("pitch")).max())
            rows.append(
                row(
                    "modal_hopping.pitch_free.max_abs_pitch (last period)",
                    pitch_amplitude(traj),
                    "bounded (no tip-over)",
                    compare="check",
                    ok=largest < np.pi / 4,
                    unit="rad",
                    source=f"{EIGENMODES_SOURCE} (the robot hops; no pitch control or "
                    "pitch number printed)",
                    note=f"largest |phi| of the run {largest:.3g} rad (< pi/4 passes)",
                )
            )
    return rows, figs

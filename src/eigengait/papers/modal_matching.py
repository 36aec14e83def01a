"""Reproductions of the modal matching paper (Lakatos and Albu-Schaeffer, RA-L 2016; see
:mod:`eigengait.papers.registry`):

* :func:`modal_matching`: modal matching (eq. 18) of the two-segment leg and the
  deflection test of Fig. 4a;
* :func:`modal_jumping_repro`: modal matching jumping of the leg on a translating trunk
  (section VI, Figs. 5-9) with the controller set to what the captions' ``chi*`` fixes
  (the desired takeoff angle 0.426 rad, the knee bent behind the leg axis): the symmetric
  stance of Fig. 5, the takeoff angle of Fig. 7, the multipliers of the return map at
  takeoff, nominal and with the controller's stiffness and trunk inertia off by +-10 %
  (Figs. 8-9), and every entry of the captions' ``chi*`` beside ours
  (:mod:`eigengait.papers.modal_matching_fixed_point`).

The paper prints none of the leg's parameters or the controller's gains, so the ``chi*``
rows differ; their cause says what is missing (:data:`UNPRINTED`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from eigengait.papers.ledger import Figures, Rows, row
from eigengait.papers.modes_reference import MATCHING, REFERENCE, ledger_row


def modal_matching(out: Path, *, turn_deg: float = 20.0) -> tuple[Rows, Figures]:
    """Modal matching paper, eq. 18 on the pinned two-segment leg (task coordinates of the
    hip, no gravity): from ``q = (-0.6, 0.5)`` to a direction ``turn_deg`` off the mode at
    the start; then the deflection test of Fig. 4a (the hip pushed along the desired
    direction, springs at rest) at the matched and at the start configuration."""
    from eigengait.modes import linear_modes, match_mode, simulate_deflection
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
    converge = (
        "the recursion (14) converges to a z_inf which minimizes the error w_des - w ... "
        "the modal matching recursion (17) reduces to [the recursion below eq. 18]"
    )
    along = (
        "Fig. 4(a) depicts an example simulation result of the mode matching procedure. In "
        "the shown case, the deflection behavior is such that the motion is almost linear in "
        "the desired direction especially in the first part of the motion."
    )
    rows = [
        row(
            "matching.two_segment_converged",
            f"{res.status} in {res.iterations} iterations",
            "converges to the desired direction (Newton on eq. 18)",
            kind="published-statement",
            claim=converge,
            place="Sect. IV-C, eqs. 14-18",
            compare="check",
            ok=res.status == "converged",
            source=f"{MATCHING}, eqs. 14-18",
            note=f"q = ({res.best['q1']:.4f}, {res.best['q2']:.4f}) rad",
        ),
        ledger_row(REFERENCE["matching.eq18_residual"], float(res.residual)),
        row(
            "matching.eq18_final_angle_to_target",
            ang,
            "y(q_j) = y(w_des): the mode direction on the desired one (eq. 18)",
            kind="published-formula",
            claim=converge,
            place="Sect. V-B, eq. 18",
            target=0.0,
            tolerance=1e-8,
            tolerance_reason="numerical: Newton converged to round-off",
            unit="deg",
            source=f"{MATCHING}, eq. 18",
        ),
        row(
            "matching.fig4a_deflection_deviation_matched",
            100 * dev["matched"],
            "the motion is almost linear in the desired direction",
            kind="published-statement",
            claim=along,
            place="Sect. V-B, Fig. 4(a)",
            target=1.0,
            compare="at_most",
            unit="% of the amplitude",
            source=f"{MATCHING}, Fig. 4a (bound: ours, 'almost linear' read as within 1 %)",
        ),
        row(
            "matching.fig4a_deflection_deviation_start",
            100 * dev["start"],
            "the oscillation depends on the configuration (unmatched: off the line)",
            kind="published-statement",
            claim="The nonlinear oscillation is depending on the configuration. The basic idea "
            "of modal matching is to modify the mode by changing the configuration.",
            place="Sect. II",
            target=1000 * dev["matched"],
            compare="at_least",
            unit="% of the amplitude",
            source=f"{MATCHING}, Sect. II and Fig. 4a (bound: ours, >= 10 x the matched one)",
        ),
    ]
    return rows, figs


MATCHING_SOURCE = "Lakatos, Albu-Schaeffer, RA-L 2016, section VI"

# the +-10 % model errors of Fig. 9 (controller stiffness, trunk mass), alternating signs;
# the caption does not say which sign goes with which parameter: both are run, and the
# first is the one compared with the caption's chi*
MODEL_ERRORS = (
    ("nominal", (1.0, 1.0)),
    ("k +10 %, m_t -10 %", (1.1, 0.9)),
    ("k -10 %, m_t +10 %", (0.9, 1.1)),
)
# the perturbation of the initial conditions of Figs. 8-9 (the paper prints none)
PERTURBATION = {"q1": 0.02, "q2": -0.02, "x_b1d": 0.02}
#: what the paper does not print and the fixed point depends on (the cause of a chi* row
#: that differs)
UNPRINTED = (
    "the paper prints none of the parameters its fixed point depends on: segment lengths, "
    "masses, inertias and joint stiffness of its leg ('a system as depicted in Fig. 2'; we "
    "use the jumping leg of Stratmann et al. 2017: 0.08 m segments, k = 1.46 Nm/rad), the "
    "gains k_alpha, k_y, the push-off threshold eps_tau_n and switching amplitude "
    "theta_hat (eq. 23), the flight leg placement, the nullspace configuration z_des of "
    "eq. 17, and its compliant contact model [24] (ours: rigid, plastic impact). Only "
    "alpha_TO_des and the knee direction are read from chi* itself"
)
_CHI_ENTRIES = (
    (1, "z_b", "m", "the hip height below the stretched-leg height (datum: our reading)"),
    (2, "q_hip", "rad", "the thigh at takeoff; set by the leg geometry and z_des"),
    (3, "q_knee", "rad", "the knee at takeoff; set by the leg geometry and z_des"),
    (4, "xd_b", "m/s", "the takeoff speed is set by the energy input theta_hat, eps_tau_n"),
    (5, "zd_b", "m/s", "the takeoff speed is set by the energy input theta_hat, eps_tau_n"),
    (6, "qd_hip", "rad/s", "the joint rates scale with the takeoff speed / segment length"),
    (7, "qd_knee", "rad/s", "the joint rates scale with the takeoff speed / segment length"),
)
_CAPTION = (
    "Graphical representation of the Poincare return map corresponding to the exponentially "
    "stable fixed-point (eigenvalues magnitude of the Jacobian linearization are strictly "
    "less than one) chi* = "
)
_PRINTED = {
    "Fig. 8": ("0", "-0.02", "0.77", "-0.89", "0.64", "1.41", "-19.55", "40.48"),
    "Fig. 9": ("0", "-0.02", "0.78", "-0.90", "0.68", "1.45", "-19.68", "41.34"),
}


def modal_jumping_repro(
    out: Path, *, t_final: float = 4.0, returns: int = 10
) -> tuple[Rows, Figures]:
    """Figs. 5-9 of the modal matching paper with the controller set to what the captions'
    ``chi*`` fixes (:data:`~eigengait.papers.modal_matching_fixed_point.PAPER_SETTINGS`:
    the desired takeoff angle 0.426 rad and the knee bent behind the leg axis), rows for
    Fig. 5 (the symmetric stance), Fig. 7, the multipliers of Figs. 8-9 and every entry of
    the captions' ``chi*`` beside ours. One hop of ``t_final`` seconds gives Figs. 5-7;
    each of the three fixed points (nominal, +-10 %) is solved from its last takeoff and
    followed for ``returns`` hops from the same perturbed start (Figs. 8-9)."""
    from eigengait.control.modal_jumping import DROP
    from eigengait.control.modal_jumping_study import (
        ReturnMapRun,
        closed_loop_fixed_point,
        convergence_run,
        hop,
        takeoff_angles,
        takeoff_states,
    )
    from eigengait.papers.modal_matching_fixed_point import (
        PAPER_SETTINGS,
        stance_symmetry,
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
    settings = dict(PAPER_SETTINGS)
    target = settings["alpha_to_des"]
    knee = settings["knee_td"]
    # the drop of the controller's default run with the knee bent the paper's way
    drop = dict(DROP, q1=-knee / 2, q2=knee / 2)
    traj = hop(t_final, init=drop, **settings)
    angles = takeoff_angles(traj)
    figs = ["mm-fig5-cycle.png", "mm-fig6-limit-cycle.png", "mm-fig7-takeoff.png"]
    plot_jumping_cycle(traj, out / figs[0])
    plot_limit_cycle(traj, out / figs[1])
    plot_takeoff_angle(angles, target, out / figs[2])
    sym = stance_symmetry(traj)
    rows = [
        row(
            "modal_jumping.takeoff_angle (last hop)",
            float(angles[-1]),
            "the takeoff angle converges to the desired one (Fig. 7)",
            kind="published-statement",
            claim="Fig. 7. Convergence of the takeoff angle. Solid line represents the current "
            "takeoff angle and dashed line the desired takeoff angle.",
            place="Sect. VI, Fig. 7",
            target=target,
            tolerance=1e-3,
            unit="rad",
            source=f"{MATCHING_SOURCE}, Fig. 7",
            note=(
                f"{len(angles)} hops, first {angles[0]:.3f} rad; the desired angle "
                f"{target:.4f} rad = atan2(0.64, 1.41) of Fig. 8's chi* (the repetitive law is "
                "at a fixed point only at the desired angle), not printed as such"
            ),
            cause="the takeoff angle has not converged within the run",
        ),
        row(
            "modal_jumping.stance symmetry (Fig. 5): |off_TD + off_TO| / (|off_TD| + |off_TO|)",
            sym.asymmetry,
            "A symmetric motion of the hip (red dots) between the first TD and TO",
            kind="published-statement",
            claim="The horizontal positions of the hip at TD and takeoff (TO) are marked by "
            "vertical dotted lines. A symmetric motion of the hip (red dots) between the first "
            "TD and TO can be observed.",
            place="Sect. VI, Fig. 5",
            target=0.1,
            compare="at_most",
            source=f"{MATCHING_SOURCE}, Fig. 5 (bound: ours; 0 is a stance mirrored about the "
            "foot)",
            note=(
                f"hip - foot {100 * sym.offset_td:+.2f} cm at TD, {100 * sym.offset_to:+.2f} cm "
                f"at TO; hip velocity ({sym.velocity_td[0]:.3f}, {sym.velocity_td[1]:.3f}) m/s "
                f"before the TD impact, ({sym.velocity_to[0]:.3f}, {sym.velocity_to[1]:.3f}) "
                f"at TO; push-off at {100 * sym.pushoff_fraction:.0f} % of a "
                f"{1e3 * sym.duration:.0f} ms stance"
            ),
            cause=(
                "the hip is ahead of the foot at both touchdown and takeoff: the integral "
                "takeoff-angle law settles at an angle of attack that places the mode, and "
                "with it the foot, behind the touchdown velocity, because our hop is slower "
                "than the paper's (the takeoff speed is set by the unprinted switching "
                "amplitude theta_hat and threshold eps_tau_n: a larger theta_hat moves the "
                "touchdown foot forward but the other default gains lose the gait above "
                "theta_hat of about 0.8 rad); the early push-off (tau_n reaches "
                "eps_tau_n soon after touchdown) leaves most of the stance passive"
            ),
        ),
    ]
    runs: dict = {}
    start: dict[str, float] = {}
    for label, scales in MODEL_ERRORS:
        fp, floq, pmap = closed_loop_fixed_point(
            guess=takeoff_states(traj)[-1], k_scale=scales[0], m_t_scale=scales[1], **settings
        )
        if not start:  # Figs. 8-9 start all runs from the same perturbed nominal state
            start = fp.state_dict()
            for name, dx in PERTURBATION.items():
                start[name] += dx
        run_traj, dchi = convergence_run(pmap, fp, start, hops=returns)
        runs[label] = ReturnMapRun(fp, floq, run_traj, dchi)
        radius = float(np.abs(floq.multipliers).max())
        fig = "Fig. 8" if label == "nominal" else "Fig. 9"
        rows.append(
            row(
                f"modal_jumping.max |multiplier| at takeoff ({label})",
                radius,
                "eigenvalues magnitude of the Jacobian linearization strictly less than one",
                kind="published-statement",
                claim=f"{fig}. {_CAPTION}...",
                place=f"Sect. VI, {fig}",
                target=1.0,
                compare="at_most",
                ok=radius < 1.0 and fp.converged,
                source=f"{MATCHING_SOURCE}, {fig}",
                note=(
                    f"fixed point converged: {fp.converged}; |chi_k - chi*| "
                    f"{np.abs(dchi[0]).max():.3g} -> {np.abs(dchi[-1]).max():.2g} in "
                    f"{len(dchi) - 1} returns"
                ),
                cause="the fixed point is unstable or was not found",
            )
        )
    figs += ["mm-fig8-initial-conditions.png", "mm-fig9-return-map.png"]
    plot_initial_condition_convergence(runs["nominal"], out / figs[3])
    plot_return_map(runs, out / figs[4])
    rows += _paper_fixed_point_rows(runs, traj.system)
    return rows, figs


def _paper_fixed_point_rows(runs: dict, system) -> Rows:
    """Every entry of the captions' ``chi*`` (Figs. 8-9, at the printed precision) beside
    our takeoff fixed point in the paper's coordinates, and the size of the shift between
    the two fixed points."""
    from eigengait.papers.modal_matching_fixed_point import (
        PAPER_COORDINATES,
        PAPER_FIXED_POINTS,
        relative_shift,
        takeoff_angle_of,
        to_paper_coordinates,
    )

    chi = {k: to_paper_coordinates(r.fixed_point.state_dict(), system) for k, r in runs.items()}
    ours_for = {"Fig. 8": "nominal", "Fig. 9": MODEL_ERRORS[1][0]}
    rows = []
    for fig, label in ours_for.items():
        printed = _PRINTED[fig]
        ours = chi[label]
        speed, paper_speed = np.hypot(ours[4], ours[5]), np.hypot(*PAPER_FIXED_POINTS[fig][4:6])
        for i, name, unit, why in _CHI_ENTRIES:
            rows.append(
                row(
                    f"modal_jumping.chi* {name} ({fig}, ours: {label})",
                    float(ours[i]),
                    printed[i],
                    kind="published-number",
                    claim=f"{fig}. {_CAPTION}({', '.join(printed)})",
                    place=f"Sect. VI, caption of {fig}",
                    unit=unit,
                    source=f"{MATCHING_SOURCE}, {fig}",
                    note=(
                        f"entry {i + 1} of chi*, read as {PAPER_COORDINATES[i][2]}; takeoff "
                        f"speed ours {speed:.3f} m/s, caption {paper_speed:.3f} m/s"
                    ),
                    cause=f"{why}; {UNPRINTED}",
                )
            )
    shift = max(relative_shift(chi["nominal"], c) for k, c in chi.items() if k != "nominal")
    published = relative_shift(PAPER_FIXED_POINTS["Fig. 8"], PAPER_FIXED_POINTS["Fig. 9"])
    a8, a9 = (takeoff_angle_of(PAPER_FIXED_POINTS[f]) for f in ("Fig. 8", "Fig. 9"))
    rows.append(
        row(
            "modal_jumping.chi* shift under the +-10 % model error (largest relative)",
            shift,
            "a slightly changed but also exponentially stable fixed-point",
            kind="published-statement",
            claim="Fig. 9. ... the model parameters considered in the modal matching controller "
            "are perturbed (joint stiffness and trunk inertia of the model deviate by 10%, sign "
            "alternately). Note that the parameter deviation leads to a slightly changed but "
            "also exponentially stable fixed-point.",
            place="Sect. VI, caption of Fig. 9",
            target=0.1,
            compare="at_most",
            source=f"{MATCHING_SOURCE}, Figs. 8-9 (bound: ours, 'slightly' read as below the "
            "10 % parameter error)",
            note=(
                f"largest of |delta| / |chi*| over (angles), (hip velocity), (joint rates); the "
                f"captions' own shift Fig. 8 -> 9: {published:.3f}; their takeoff angles "
                f"{a8:.3f} and {a9:.3f} rad differ by more than the rounding (+-0.004 rad), "
                "which an integral takeoff-angle law would not allow"
            ),
            cause="the fixed point moves by more than the parameter error",
        )
    )
    return rows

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
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eigengait.cli.repro_rows import Figures, Rows, row

M1 = "Diehl, Bock, Diedam, Wieber, Fast Motions 2006 (spec M1)"
OJA = "Stratmann, Lakatos, Oezparpucu, Albu-Schaeffer, RA-L 2017"
#: The paper's size of :func:`oja_jumping`: 8 jumps on the reference mesh of
#: :mod:`eigengait.ocp.jumping` (``REFERENCE_INTERVALS``, ``REFERENCE_STEPS``), the
#: 18-value fixed-alpha sweep and alpha(t).
OJA_FULL = {"jumps": 8, "intervals": (15, 20, 40), "steps": 1, "sweep": 18}  # = REFERENCE_*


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


def ocp_periodic_slip(out: Path) -> tuple[Rows, Figures]:
    from eigengait.ocp.gaits import solve_periodic_slip
    from eigengait.ocp.plots import plot_solution

    sol, res, floq = solve_periodic_slip()
    rows = [
        row(
            "replay returns to the initial apex state",
            res.periodicity_error,
            1e-6,
            compare="at_most",
            source="issue 7 acceptance 4",
        ),
        row(
            "spectral radius of the apex map",
            floq.spectral_radius,
            1.0974,
            tolerance=1e-3,
            source="docs/ocp.md (regression)",
        ),
        row(
            "optimal cost int F^2 dt",
            sol.cost,
            3.0354e4,
            tolerance=30.0,
            unit="N^2 s",
            source="docs/ocp.md (regression)",
        ),
    ]
    fig = plot_solution(sol, str(out / "ocp_periodic_slip.png"), states=("y", "vx", "vy"))
    return rows, [Path(fig).name]


def oja_jumping(
    out: Path,
    *,
    jumps: int = 1,
    intervals: tuple[int, int, int] = (15, 10, 40),
    steps: int = 4,
    sweep: int = 0,
) -> tuple[Rows, Figures]:
    """Fig. 1 of the paper; with ``sweep > 0`` also Fig. 2 (:func:`oja_alpha_rows`: the
    fixed-``alpha`` sweep over ``sweep`` values and ``alpha(t)``) and the event-exact
    replay of the constant-``alpha`` optimum. The limit-cycle quantities (height,
    period, fit) are compared only from 4 jumps on. The demo runs 1 jump on a coarse
    mesh; the paper's size is :data:`OJA_FULL` (``eigengait reproduce oja --full --out
    OUT``, about 15 CPU minutes). ``intervals``: (stance, flight, first stance),
    ``steps``: RK4 steps per interval."""
    from eigengait.ocp import MultipleShooting
    from eigengait.ocp.jumping import JumpSetup, jump_summary, solve_jumping
    from eigengait.ocp.plots import plot_jumping

    setup, method = JumpSetup(jumps, "constant", *intervals), MultipleShooting(steps)
    if sweep:
        from eigengait.ocp.jumping_studies import oja_reference

        res = oja_reference(jumps=jumps, n=sweep, setup=setup, method=method)
        sol, s = res["constant"], res["summary"]
        _write_reference(out / "oja_reference.json", res)
    else:
        sol = solve_jumping(setup, method=method)
        s, res = jump_summary(sol), None
    rows = _fig1_rows(s, jumps)
    figs = [plot_jumping(sol, str(out / "oja_jumping_fig1.png"), summary=s)]
    if res is not None:
        more, extra = oja_alpha_rows(out, res)
        rows += more
        figs += extra
    return rows, [Path(f).name for f in figs]


def _fig1_rows(s: dict, jumps: int) -> Rows:
    from eigengait.ocp.jumping import PAPER

    rows = [
        row(
            "alpha* / pi",
            s["alpha_over_pi"],
            PAPER["alpha_star_over_pi"],
            tolerance=0.05,
            source=f"{OJA}, III-B",
            note=f"{jumps} jumps; tolerance ours",
        ),
        row(
            "theta_hat at its bound (fraction of stance intervals)",
            s["bang_bang_fraction"],
            0.6,
            compare="at_least",
            source=f"{OJA}, Fig. 1(D): clear bang-bang",
            note="threshold ours; the switching intervals are in between",
        ),
        row(
            "switch of theta_hat to the lowest trunk position",
            s["switch_to_lowest_point_s"],
            s["stance_interval_s"],
            compare="at_most",
            unit="s",
            source=f"{OJA}, III-B",
            note="paper: < 9.4 ms (its mesh); ours: at most one mesh interval",
        ),
    ]
    if jumps >= 4:
        peaks = np.array(s["peak_heights_cm"])
        rows += [
            row(
                "final jumping height",
                s["final_height_cm"],
                PAPER["limit_height_cm"],
                tolerance=1.5,
                unit="cm",
                source=f"{OJA}, III-B",
                note="trunk apex over the standing height; uniform-rod inertias",
            ),
            row(
                "limit height of the exponential fit",
                s.get("limit_height_cm", np.nan),
                PAPER["limit_height_cm"],
                tolerance=1.5,
                unit="cm",
                source=f"{OJA}, III-B, Fig. 1(C)",
            ),
            row(
                "time constant of the fit",
                s.get("time_constant_s", np.nan),
                PAPER["time_constant_s"],
                tolerance=1.0,
                unit="s",
                source=f"{OJA}, III-B",
                note="tolerance ours; not reproduced (0.67-0.79 s): it depends on the first "
                "stance, which pumps from the assumed standing state",
            ),
            row(
                "period of the last jumps",
                s["period_s"],
                PAPER["period_s"],
                tolerance=0.05,
                unit="s",
                source=f"{OJA}, III-B",
            ),
            row(
                "peak heights increase monotonically",
                float(np.min(np.diff(peaks))),
                "successive peak differences > 0 (converging)",
                compare="check",
                ok=bool(np.all(np.diff(peaks) > 0)),
                source=f"{OJA}, III-B",
            ),
        ]
    return rows


def _write_reference(path: Path, res: dict) -> None:
    """The numbers of an ``oja_reference`` run as JSON (summary, sweep, alpha(t), replay)."""
    import json

    from eigengait.serialize import jsonable

    data = {
        "summary": res["summary"],
        "sweep": {k: res["sweep"][k] for k in ("alphas", "heights_cm", "status")},
        "alpha_t": {k: v for k, v in res["alpha_t"].items() if k != "solution"},
        "alpha_t_summary": res.get("alpha_t_summary"),
        "replay": res["replay"].as_dict() if "replay" in res else None,
        "replay_error": res.get("replay_error"),
        **{
            k: res[k].as_dict()
            for k in ("replay_restarted", "replay_after_first_stance")
            if k in res
        },
    }
    path.write_text(json.dumps(jsonable(data), indent=1))


def oja_alpha_rows(out: Path, res: dict) -> tuple[Rows, list[str]]:
    """Rows and figures of Fig. 2 from an :func:`eigengait.ocp.jumping_studies.oja_reference`
    result: the fixed-alpha sweep (the paper's 18 values are printed as "[1.1 rad,
    1.95 rad]", which lies outside alpha in [pi, 2 pi]: the reading in units of pi is the
    consistent one), the alpha(t) variant and the replay of the constant-alpha optimum."""
    from eigengait.ocp.jumping import PAPER
    from eigengait.ocp.plots import plot_alpha_sweep, plot_alpha_t

    sweep, tv = res["sweep"], res["alpha_t"]
    h, a = np.array(sweep["heights_cm"]), np.array(sweep["alphas"])
    ok = np.isfinite(h)
    low, high = h[ok & (a < 1.5 * np.pi)], h[ok & (a > 1.5 * np.pi)]
    best = float(a[np.nanargmax(h)]) if ok.any() else np.nan
    rows = [
        row(
            "fixed-alpha sweep: lowest height",
            np.nanmin(h) if ok.any() else np.nan,
            PAPER["sweep_range_cm"][0],
            tolerance=1.5,
            unit="cm",
            source=f"{OJA}, Fig. 2(A)",
            note=f"{len(a)} values, {int(ok.sum())} solved",
        ),
        row(
            "fixed-alpha sweep: highest height",
            np.nanmax(h) if ok.any() else np.nan,
            PAPER["sweep_range_cm"][1],
            tolerance=1.5,
            unit="cm",
            source=f"{OJA}, Fig. 2(A)",
        ),
        row(
            "fixed-alpha sweep: best alpha / pi",
            best / np.pi,
            PAPER["alpha_star_over_pi"],
            tolerance=0.06,
            source=f"{OJA}, Fig. 2(A)",
            note="grid spacing 0.05 pi",
        ),
        row(
            "alpha < 1.5 pi always worse",
            float(low.max()) if low.size else np.nan,
            "every alpha < 1.5 pi below every alpha > 1.5 pi",
            compare="check",
            ok=bool(low.size and high.size and low.max() < high.min()),
            source=f"{OJA}, Fig. 2(A)",
        ),
        row(
            "height gain of alpha(t) over constant alpha",
            tv["gain_percent"],
            PAPER["alpha_t_gain_percent"],
            tolerance=2.0,
            unit="%",
            source=f"{OJA}, IV-B2",
        ),
    ]
    if "replay_after_first_stance" in res:
        rows.append(
            row(
                "event-exact replay from the first liftoff: final-apex mismatch",
                res["replay_after_first_stance"].mismatch,
                1e-3,
                compare="at_most",
                source="issue 7 (re-simulation check)",
                note="max-norm over the state, 7 jumps; threshold ours",
            )
        )
        rows.append(
            row(
                "event-exact replay from the initial state: final-apex mismatch",
                res["replay"].mismatch if "replay" in res else np.nan,
                1e-3,
                compare="at_most",
                source="issue 7 (re-simulation check)",
                note="fails when the first stance's grazing arc lifts off early (docs/ocp.md)",
            )
        )
    figs = [
        plot_alpha_sweep(
            a,
            h,
            str(out / "oja_alpha_sweep_fig2a.png"),
            alpha_star=res["constant"].static("alpha"),
        )
    ]
    if tv["solution"].success:
        figs.append(plot_alpha_t(tv["solution"], str(out / "oja_alpha_t_fig2bc.png")))
    return rows, figs


def oja_alpha(out: Path, *, jumps: int = 1, n: int = 6, steps: int = 4) -> tuple[Rows, Figures]:
    """Fig. 2 alone: the fixed-alpha sweep over ``n`` values and alpha(t), warm started
    from the constant-alpha optimum (the full size is part of :data:`OJA_FULL`)."""
    from eigengait.ocp import MultipleShooting
    from eigengait.ocp.jumping_studies import oja_reference

    res = oja_reference(jumps=jumps, n=n, method=MultipleShooting(steps), replay=False)
    rows, figs = oja_alpha_rows(out, res)
    return rows, [Path(f).name for f in figs]

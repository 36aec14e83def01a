"""Demo reproduction of modal bang-bang control with Oja's rule (issue 6, item 1):
Stratmann, Lakatos, Oezparpucu, Albu-Schaeffer, RA-L 2017, section V-A1 and Fig. 3, on the
compliant jumping leg.

:func:`oja_bang_bang` computes with :mod:`eigengait.control.oja`: the drop from 2 cm and
its convergence test, the converged weights against an offline PCA of the same run, eq.
(7) against the simulated jump of the spring potential, the screening of Fig. 3A (saved
as ``oja-screening.npz``) with its peak line, and a Monte Carlo of Oja's rule from random
``(c, alpha0)``. The demo sizes are small; ``benchmarks``-free full sizes (40 trials,
fine grids) are the keyword arguments. Oja's rate ``gamma`` is 1 1/s instead of the
paper's 0.1 1/s (see :mod:`eigengait.control.oja`: same converged weights, ten times
shorter transient), stated in the rows.

Reproductions of the OCP layer (issue 7) for ``eigengait demo``.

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

import math
from pathlib import Path

import numpy as np

from eigengait.papers.ledger import Figures, Rows, row

OJA_SOURCE = "Stratmann et al., RA-L 2017, section V-A1"


def oja_bang_bang(
    out: Path,
    *,
    energies: int = 3,
    alphas: int = 7,
    trials: int = 3,
    t_mc: float = 30.0,
    refine: int = 0,
    gamma: float = 1.0,
    seed: int = 1,
) -> tuple[Rows, Figures]:
    """Fig. 3A/B and the section V-A1 numbers of the Oja/bang-bang paper."""
    from eigengait import robots
    from eigengait.control import metrics, oja
    from eigengait.control.bangbang import modal_bang_bang
    from eigengait.viz.control_oja_plots import plot_oja_run, plot_screening

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plant = robots.get("jumping_leg", ground="compliant")
    standing = oja.standing_height(plant)
    rows: Rows = []
    # -- the drop with Oja's rule, and its offline PCA ---------------------------------
    closed = modal_bang_bang(plant, energy=0.4, gamma=gamma, alpha0=1.68 * math.pi)
    first = oja.run_bang_bang(closed, 30.0, dense=True)
    tail = oja.run_bang_bang(closed, 10.0, init=first.final_state_dict(), dense=True)
    _, peaks = oja.peak_states(tail)
    pca = oja.principal_component_check(tail, tail.t[0])
    rows.append(row(
        "oja.drop from 2 cm converges to periodic jumping", bool(oja.is_converged(peaks)),
        "converges", compare="check", ok=oja.is_converged(peaks), source=OJA_SOURCE,
        note=f"c = 0.4 J, peak {100 * (peaks[-1, 0] - standing):.2f} cm above standing, "
        f"test of section V-A1 on the last two peaks",
    ))  # fmt: skip
    rows.append(row(
        "oja.converged weight angle - offline PCA angle", (pca["oja"] - pca["pca_uncentred"])
        / math.pi, 0.0, tolerance=0.01, unit="pi", source=f"{OJA_SOURCE} (PCA check)",
        note=f"Oja {pca['oja'] / math.pi:.4f} pi, uncentred PCA "
        f"{pca['pca_uncentred'] / math.pi:.4f} pi, centred PCA "
        f"{pca['pca_centred'] / math.pi:.4f} pi, |w| = {pca['w_norm']:.4f}",
    ))  # fmt: skip
    energy = oja.switch_energy_check(first)
    rows.append(row(
        "oja.eq. (7) energy per switch - simulated spring-potential jump",
        float(np.max(np.abs(energy["simulated"] - energy["predicted"]))), 0.0,
        tolerance=1e-9, unit="J", source="Stratmann et al., RA-L 2017, eq. (7)",
        note=f"{energy['simulated'].size} switches, c = {energy['predicted'][0]:.3f} J",
    ))  # fmt: skip
    eta = metrics.efficiency_eta(tail)
    rows.append(row(
        "oja.eta (eq. 25 of the eigenmodes paper) of the jumping cycle", eta, 1.0,
        compare="at_least", source="Lakatos et al., RA-L 2017, eq. (25) (spec A: eta > 1)",
        note="positive joint work / positive motor work over the last 10 s",
    ))  # fmt: skip
    figs = ["oja-drop.png"]
    plot_oja_run(first, out / figs[0])
    # -- screening (Fig. 3A) and Monte Carlo ------------------------------------------
    c_grid = np.linspace(0.057, 0.563, energies) if energies > 1 else np.array([0.3])
    a_grid = np.linspace(1.5, 2.0, alphas) * math.pi
    scr = oja.jump_height_screening(plant, c_grid, a_grid)
    np.savez_compressed(out / "oja-screening.npz", **scr)
    if refine:  # section V-A1: extra angles between the neighbours of the maximum
        for i, c in enumerate(c_grid):
            if np.isfinite(scr["peak_alpha"][i]):
                scr["peak_alpha"][i] = oja.refine_peak(plant, c, a_grid, scr["height"][i], n=refine)
    live = np.isfinite(scr["peak_alpha"])
    peak = scr["peak_alpha"][live] / math.pi
    rows.append(row(
        "oja.peak angle of the screening, mean over c", float(np.mean(peak)), 1.772,
        tolerance=0.03, unit="pi", source=f"{OJA_SOURCE} ((1.772 +- 0.006) pi)",
        note=f"std {np.std(peak):.4f} pi over {peak.size} energies, grid step "
        f"{(a_grid[1] - a_grid[0]) / math.pi:.3f} pi, refined by {refine} angles; silent at "
        f"{np.sum(~live)} energies",
    ))  # fmt: skip
    # lift-off (Fig. 3A: the stable range of alpha shrinks above about 0.12 J)
    c_fine = np.linspace(0.06, 0.30, 7)
    lift = oja.jump_height_screening(plant, c_fine, [1.775 * math.pi])["liftoff"][:, 0]
    c_lift = float(c_fine[np.argmax(lift)]) if lift.any() else float("nan")
    live_counts = np.isfinite(scr["height"]).sum(axis=1)
    rows.append(row(
        "oja.smallest energy per switch with lift-off (alpha = 1.775 pi)", c_lift, 0.12,
        tolerance=0.05, unit="J", source=f"{OJA_SOURCE}, Fig. 3A (about 0.12 J)",
        note=f"scan step {c_fine[1] - c_fine[0]:.3f} J; screened angles with persistent "
        "motion per energy: "
        + ", ".join(f"{c:.3f} J: {n}" for c, n in zip(c_grid, live_counts, strict=True)),
    ))  # fmt: skip
    mc = oja.oja_monte_carlo(plant, scr, trials=trials, gamma=gamma, t_final=t_mc, seed=seed)
    np.savez_compressed(out / "oja-monte-carlo.npz", **mc)
    n_up = int(mc["improved"].sum())
    rows.append(row(
        "oja.Monte Carlo: fraction of trials improving the jumping height", n_up / trials,
        36 / 40, compare="at_least" if trials < 40 else "abs", tolerance=0.15,
        source=f"{OJA_SOURCE} (36 of 40)",
        note=f"{n_up} of {trials}, gamma = {gamma} 1/s, {t_mc:g} s per trial"
        + (" (few trials: at least half, i.e. better than chance)" if trials < 40 else ""),
    ))  # fmt: skip
    if trials < 40:
        rows[-1]["published"], rows[-1]["ok"] = 0.5, n_up / trials >= 0.5
    rows.append(row(
        "oja.Monte Carlo: mean converged weight angle", float(np.mean(mc["alpha_final"]))
        / math.pi, 1.772, tolerance=0.03, unit="pi",
        source=f"{OJA_SOURCE} (converged weights near the peak line, (1.772 +- 0.006) pi)",
        note=f"std {np.std(mc['alpha_final']) / math.pi:.4f} pi",
    ))  # fmt: skip
    figs.append("oja-fig3a-screening.png")
    plot_screening(scr, out / figs[-1], monte_carlo=mc)
    return rows, figs


OJA = "Stratmann, Lakatos, Oezparpucu, Albu-Schaeffer, RA-L 2017"


#: The paper's size of :func:`oja_jumping`: 8 jumps on the reference mesh of
#: :mod:`eigengait.ocp.jumping` (``REFERENCE_INTERVALS``, ``REFERENCE_STEPS``), the
#: 18-value fixed-alpha sweep and alpha(t).
OJA_FULL = {"jumps": 8, "intervals": (15, 20, 40), "steps": 1, "sweep": 18}  # = REFERENCE_*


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
        from eigengait.papers.oja_sweep import oja_reference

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
    """Rows and figures of Fig. 2 from an :func:`eigengait.papers.oja_sweep.oja_reference`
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
    from eigengait.papers.oja_sweep import oja_reference

    res = oja_reference(jumps=jumps, n=n, method=MultipleShooting(steps), replay=False)
    rows, figs = oja_alpha_rows(out, res)
    return rows, [Path(f).name for f in figs]

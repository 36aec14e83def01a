"""Reproductions of Stratmann, Lakatos, Oezparpucu, Albu-Schaeffer, "Legged elastic
multibody systems: adjusting limit cycles to close-to-optimal energy efficiency", RA-L 2017
(seed ``oja``), at the paper's size.

* :func:`oja_bang_bang`: section V-A1/V-B1 and Fig. 3 on the compliant ground with
  :mod:`eigengait.control.oja`: the drop from 2 cm and its convergence test, the converged
  weights against an offline PCA, eq. (7), the parameter screening of Fig. 3A (40 angles
  over [1.5 pi, 2 pi] per energy plus 20 between the neighbours of the maximum, as the
  paper does), the lift-off energy, Fig. 3C and the Monte Carlo of Oja's rule with the
  paper's 40 trials. Screening and Monte Carlo run on the studies layer's process pool
  (:class:`eigengait.studies.executors.ProcessPool`). Oja's rate ``gamma`` is 1 1/s instead
  of the paper's 0.1 1/s (see :mod:`eigengait.control.oja`: same converged weights, ten
  times shorter transient), stated in the rows.
* :func:`oja_jumping`: sections III-B and IV-B, Figs. 1-2 on the rigid ground with
  :mod:`eigengait.ocp.jumping` (see there for the model assumptions).

Every row quotes the paper (``claim``) and says where (``place``); ``published`` holds only
what the paper prints.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

from eigengait.papers.ledger import Figures, Rows, row

OJA = "Stratmann, Lakatos, Oezparpucu, Albu-Schaeffer, RA-L 2017"
OJA_SOURCE = f"{OJA}, section V"
GAMMA_NOTE = "gamma = {g:g} 1/s (paper 0.1 1/s: same converged weights, control/oja.py)"
#: The energies of the screening: regularly spaced over the paper's [0.057, 0.563] J.
SCREEN_ENERGIES = 5
LIFTOFF_SCAN = (0.08, 0.16, 0.005)  # J: start, stop, step of the lift-off scan


@functools.cache
def _compliant_leg():
    from eigengait import robots

    return robots.get("jumping_leg", ground="compliant")


def _screen_task(task: tuple[float, float]):
    """Process-pool worker: one fixed-weight run ``(c, alpha)`` of the screening."""
    from eigengait.control import oja

    return oja.fixed_weight_run(_compliant_leg(), *task)


def _oja_task(task: tuple[float, float, float, float]) -> dict:
    """Process-pool worker: one Monte Carlo trial ``(c, alpha0, gamma, t_final)``."""
    from eigengait.control import oja

    c, a0, gamma, t_final = task
    return oja.oja_trial(_compliant_leg(), c, a0, gamma=gamma, t_final=t_final)


def _indexed(fn, tasks, i):
    return i, fn(tasks[i])


def pool_map(fn, tasks: list, workers: int | None = None) -> list:
    """``[fn(t) for t in tasks]`` on the studies layer's process pool (results in order)."""
    from eigengait.studies.executors import ProcessPool

    out = [None] * len(tasks)
    with ProcessPool(workers) as pool:
        for i, res in pool.map_unordered(functools.partial(_indexed, fn, tasks), range(len(tasks))):
            out[i] = res
    return out


def screening(energies, alphas, refine: int, workers: int | None = None) -> dict:
    """Fig. 3A as section V-A1 describes it: every energy on the ``alphas`` grid, then
    ``refine`` angles between the neighbours of each energy's maximum
    (:func:`eigengait.control.oja.refine_grid`); ``peak_alpha`` is the highest of all,
    ``refined_alpha``/``refined_height`` the fine grids."""
    from eigengait.control import oja

    energies, alphas = np.asarray(energies, float), np.asarray(alphas, float)
    tasks = [(float(c), float(a)) for c in energies for a in alphas]
    scr = oja.screening_arrays(energies, alphas, pool_map(_screen_task, tasks, workers))
    live = [i for i in range(energies.size) if np.isfinite(scr["height"][i]).any()]
    fine = {i: oja.refine_grid(alphas, scr["height"][i], refine) for i in live} if refine else {}
    tasks = [(float(energies[i]), float(a)) for i in fine for a in fine[i]]
    runs = iter(pool_map(_screen_task, tasks, workers))
    scr["refined_alpha"] = np.full((energies.size, refine), np.nan)
    scr["refined_height"] = np.full((energies.size, refine), np.nan)
    for i, grid in fine.items():
        h = np.array([np.nan if r.silent else r.height for r in (next(runs) for _ in grid)])
        scr["refined_alpha"][i], scr["refined_height"][i] = grid, h
        both_a = np.concatenate([alphas, grid])
        both_h = np.concatenate([scr["height"][i], h])
        scr["peak_alpha"][i] = both_a[np.nanargmax(both_h)]
    scr["peak_height"] = np.array(
        [np.nanmax(np.concatenate([scr["height"][i], scr["refined_height"][i]]))
         if i in fine else np.nan for i in range(energies.size)]
    )  # fmt: skip
    return scr


def _binomial_tail(k: int, n: int) -> float:
    """P(X >= k) for X ~ Binomial(n, 1/2): the paper's chance hypothesis (V-B1)."""
    return sum(math.comb(n, j) for j in range(k, n + 1)) / 2.0**n


def oja_bang_bang(
    out: Path,
    *,
    energies: int = SCREEN_ENERGIES,
    alphas: int = 40,
    refine: int = 20,
    trials: int = 40,
    t_mc: float = 40.0,
    gamma: float = 1.0,
    seed: int = 1,
    workers: int | None = None,
    eta_target: float | None = None,
) -> tuple[Rows, Figures]:
    """Fig. 3 and the section V numbers of the Oja/bang-bang paper at its size: ``alphas``
    angles over [1.5 pi, 2 pi] and ``refine`` more around each maximum at ``energies``
    energies over [0.057, 0.563] J; ``trials`` Monte Carlo trials of ``t_mc`` s with
    Oja's rate ``gamma``; ``workers`` processes (default: all cores)."""
    from eigengait.control import metrics, oja
    from eigengait.control.bangbang import modal_bang_bang
    from eigengait.viz.control_oja_plots import plot_oja_run, plot_screening

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plant = _compliant_leg()
    standing = oja.standing_height(plant)
    rows: Rows = []
    # -- the drop with Oja's rule, and its offline PCA ---------------------------------
    closed = modal_bang_bang(plant, energy=0.4, gamma=gamma, alpha0=1.68 * math.pi)
    first = oja.run_bang_bang(closed, 30.0, dense=True)
    tail = oja.run_bang_bang(closed, 10.0, init=first.final_state_dict(), dense=True)
    _, peaks = oja.peak_states(tail)
    pca = oja.principal_component_check(tail, tail.t[0])
    conv = oja.is_converged(peaks)
    rows.append(row(
        "drop from 2 cm converges (test of V-A1 on the last two peaks)", conv,
        "the trajectory converges (test of V-A1)", kind="published-statement",
        claim="To start the movement, we drop the leg with a vertical distance of 0.02 m "
        "between foot and ground ... After convergence of the trajectory and weights, the "
        "final weight is recorded. We hereby define that the trajectory is converged when "
        "the states (x_b2, q1, q2, q1d, q2d) at two consecutive peak positions differ by "
        "less than 10^-3 x (10 cm, pi rad, pi rad, pi rad/s, pi rad/s)",
        place="section V-A1", compare="check", ok=conv, source=OJA_SOURCE,
        note=f"c = 0.4 J, alpha0 = 1.68 pi, {GAMMA_NOTE.format(g=gamma)}; last peak "
        f"{100 * (peaks[-1, 0] - standing):.2f} cm above standing after 40 s",
    ))  # fmt: skip
    pca_claim = (
        "Oja's rule reliably extracts the dominant principal component, as verified in "
        "comparison to the PCA performed by Matlab."
    )
    for name, key, cause in (
        ("uncentred", "pca_uncentred", "Oja's rule should converge to this eigenvector"),
        ("centred (Matlab's pca default)", "pca_centred",
         "eq. (5) has no mean term, so Oja's rule converges to the eigenvector of the "
         "uncentred second moment E[q q^T]; the joint motion about theta0 has a non-zero "
         "mean, which the centred PCA removes"),
    ):  # fmt: skip
        gap = (pca["oja"] - pca[key]) / math.pi
        rows.append(row(
            f"converged weight angle - offline {name} PCA angle", gap,
            "agrees with the PCA", kind="published-statement", claim=pca_claim,
            place="section V-B1", target=0.0, tolerance=0.01, compare="abs", unit="pi",
            tolerance_reason="ours: the paper gives no number; 0.01 pi",
            source=OJA_SOURCE, cause=f"gap {gap:+.4f} pi: {cause}",
            note=f"Oja {pca['oja'] / math.pi:.4f} pi, PCA {pca[key] / math.pi:.4f} pi, "
            f"|w| = {pca['w_norm']:.4f}; the 10 s after a 30 s transient at c = 0.4 J",
        ))  # fmt: skip
    energy = oja.switch_energy_check(first)
    rows.append(row(
        "eq. (7) energy per switch - simulated jump of the spring potential",
        float(np.max(np.abs(energy["simulated"] - energy["predicted"]))),
        "c = eps_tau theta_z + k theta_z^2 / 2", kind="published-formula",
        claim="The performed work equals the change of potential energy, ... = eps_tau "
        "theta_z + 1/2 k theta_z^2", place="eq. (7)", target=0.0, tolerance=1e-9,
        tolerance_reason="round-off of the simulated spring potentials",
        unit="J", source=f"{OJA}, eq. (7)",
        note=f"{energy['simulated'].size} switches, c = {energy['predicted'][0]:.3f} J",
    ))  # fmt: skip
    eta = metrics.efficiency_eta(tail)
    rows.append(row(
        "eta (eq. 25 of the eigenmodes paper) of the jumping cycle", eta, None,
        kind="regression", target=eta_target if eta_target is not None else ETA_EARLIER,
        tolerance=1e-3, source="eigengait (this paper claims no eta)",
        claim="(none: the paper reports no efficiency eta; kept to catch changes of the "
        "closed loop)", place="-",
        note="positive joint work / positive motor work over the 10 s tail",
        cause="the closed loop's energy flow changed",
    ))  # fmt: skip
    figs = ["oja-drop.png"]
    plot_oja_run(first, out / figs[0])
    # -- screening (Fig. 3A) ------------------------------------------------------------
    c_grid = np.linspace(0.057, 0.563, energies)
    a_grid = np.linspace(1.5, 2.0, alphas) * math.pi
    scr = screening(c_grid, a_grid, refine, workers)
    scr["theta_hat"] = np.array([oja._amplitude(plant, c, 0.5) for c in c_grid])
    rows += _screening_rows(scr, a_grid, refine)
    # -- lift-off (Fig. 3A/D) --------------------------------------------------------------
    rows += _liftoff_rows(scr, workers)
    # -- Monte Carlo -----------------------------------------------------------------------
    draws = oja.monte_carlo_draws(scr, trials, seed)
    tasks = [(c, a0, gamma, t_mc) for c, a0 in draws]
    mc = oja.monte_carlo_arrays(draws, pool_map(_oja_task, tasks, workers))
    np.savez_compressed(out / "oja-screening.npz", **scr)
    np.savez_compressed(out / "oja-monte-carlo.npz", **mc)
    rows += _monte_carlo_rows(mc, scr, trials, gamma, t_mc)
    figs.append("oja-fig3a-screening.png")
    plot_screening(scr, out / figs[-1], monte_carlo=mc)
    return rows, figs


#: Our earlier eta of the drop's 10 s tail (c = 0.4 J, gamma = 1 1/s), the regression target.
ETA_EARLIER = 1.4124  # eigengait 0.1.0, before issue 13


def _screening_rows(scr: dict, a_grid: np.ndarray, refine: int) -> Rows:
    """The peak-angle rows (V-B1, Fig. 3B) and Fig. 3C from a :func:`screening`."""
    c, h = scr["energy"], scr["height"]
    live = np.isfinite(scr["peak_alpha"])
    peak = scr["peak_alpha"][live] / math.pi
    mean, std = float(np.mean(peak)), float(np.std(peak))
    fine = np.diff(scr["refined_alpha"][live], axis=1) / math.pi if refine > 1 else np.array([])
    grid = (
        f"{a_grid.size} angles over [1.5, 2] pi (step {(a_grid[1] - a_grid[0]) / math.pi:.4f} "
        f"pi) and {refine} between the neighbours of each maximum (step "
        f"{np.nanmax(fine) if fine.size else float('nan'):.4f} pi) at {c.size} energies "
        f"{', '.join(f'{x:.3f}' for x in c)} J"
    )
    claim = (
        "We find that the peak angle averaged over the full range of c amounts to "
        "(1.772 +- 0.006) pi (mean +- std), which significantly deviates from the "
        "expectation of 1.750 pi."
    )
    rows = [
        row(
            "peak angle of the screening, mean over c",
            mean,
            "1.772",
            kind="published-number",
            claim=claim,
            place="section V-B1, Fig. 3(A, B)",
            tolerance=0.006,
            tolerance_reason="the paper's stated spread: std 0.006 pi over c",
            unit="pi",
            source=OJA_SOURCE,
            note=f"std {std:.4f} pi over {peak.size} energies; {grid}",
            cause=f"mean {mean:.4f} pi: {mean - 1.772:+.4f} pi from the paper's 1.772 pi "
            "(uniform-rod inertias and the assumed rest posture theta0 of the model; the "
            "paper's energy grid is not printed)",
        ),
        row(
            "peak angle std over c",
            std,
            "0.006",
            kind="published-number",
            claim=claim,
            place="section V-B1",
            unit="pi",
            source=OJA_SOURCE,
            note=f"{peak.size} energies (the paper's count is not printed): "
            + ", ".join(f"{x:.4f}" for x in peak),
            cause="the spread over our energies differs from the paper's",
        ),
    ]
    se = std / math.sqrt(max(peak.size - 1, 1))
    dev = abs(mean - 1.75) > 2 * se
    rows.append(row(
        "peak angle deviates significantly from 1.750 pi", mean - 1.75,
        "significantly deviates from the expectation of 1.750 pi",
        kind="published-statement", claim=claim, place="section V-B1", compare="check",
        ok=bool(dev), unit="pi", source=OJA_SOURCE,
        note=f"|mean - 1.75| = {abs(mean - 1.75):.4f} pi vs 2 standard errors {2 * se:.4f} pi",
        cause="our mean peak angle is within two standard errors of 1.750 pi",
    ))  # fmt: skip
    # Fig. 3C: relative and absolute improvement peak vs minimum over the persistent angles
    ok = np.isfinite(scr["peak_height"])
    low = np.array([np.nanmin(r) if np.isfinite(r).any() else np.nan for r in h])
    rel = 100 * (scr["peak_height"] - low) / low
    gain = 100 * (scr["peak_height"] - low)
    claim3c = (
        "we derive the relative difference between the peak jumping height and the minimum "
        "jumping height at each energy value c. Conditions where the leg falls silent are "
        "excluded. Fig. 3(C) demonstrates that this difference increases monotonically "
        "with c. Within our parameter range, tuning of the transformation weights can lead "
        "to relative improvements of more than 15% or 2.6 cm."
    )
    per_c = ", ".join(
        f"{x:.3f} J: {r:.1f} % / {g:.2f} cm"
        for x, r, g in zip(c[ok], rel[ok], gain[ok], strict=True)
    )
    mono = bool(ok.sum() >= 3 and np.all(np.diff(rel[ok]) > 0))  # needs a trend to see
    rows += [
        row(
            "Fig. 3C: improvement increases monotonically with c",
            mono,
            "increases monotonically with c",
            kind="published-statement",
            claim=claim3c,
            place="section V-B1, Fig. 3(C)",
            compare="check",
            ok=mono,
            source=OJA_SOURCE,
            note=per_c,
            cause="not monotonic over our energies (or fewer than 3 persistent)",
        ),
        row(
            "Fig. 3C: largest relative improvement (peak vs lowest persistent angle)",
            float(np.nanmax(rel)),
            "> 15 %",
            kind="published-number",
            claim=claim3c,
            place="section V-B1, Fig. 3(C)",
            target=15.0,
            compare="at_least",
            unit="%",
            source=OJA_SOURCE,
            note=per_c,
            cause="our largest relative improvement stays below the paper's 15 %",
        ),
        row(
            "Fig. 3C: largest absolute improvement",
            float(np.nanmax(gain)),
            "2.6",
            kind="published-number",
            claim=claim3c,
            place="section V-B1, Fig. 3(C)",
            unit="cm",
            source=OJA_SOURCE,
            note=per_c,
            cause="the paper's 2.6 cm at its largest energy; ours differs (see the row "
            "notes: jumping heights of the uniform-rod model with the assumed theta0)",
        ),
    ]
    return rows


def _liftoff_rows(scr: dict, workers: int | None) -> Rows:
    """The lift-off energy (Fig. 3A caption, V-B1) on a scan at the peak angle, and the
    range of persistent angles below and above it; 0.057 J as stable."""

    c0, c1, dc = LIFTOFF_SCAN
    c_scan = np.arange(c0, c1 + dc / 2, dc)
    live = np.isfinite(scr["peak_alpha"])
    alpha = float(np.mean(scr["peak_alpha"][live]))
    runs = pool_map(_screen_task, [(float(c), alpha) for c in c_scan], workers)
    lift = np.array([r.liftoff and not r.silent for r in runs])
    first = int(np.argmax(lift)) if lift.any() else -1
    c_lift = float(c_scan[first] - dc / 2) if first > 0 else float("nan")
    claim = (
        "the range of transformation weights that lead to periodic movement decreases "
        "abruptly for values of c exceeding approximately 0.12 J. This matches the energy "
        "required for lift-off, whereas for smaller energies the leg oscillates with the "
        "foot attached to the ground."
    )
    rows = [
        row(
            "energy per switch at which the leg lifts off (at the mean peak angle)",
            c_lift,
            "0.12",
            kind="published-number",
            claim=claim,
            place="section V-B1, Fig. 3(A) caption (c >~ 0.12 J)",
            unit="J",
            source=OJA_SOURCE,
            note=f"scan {c0}-{c1} J in steps of {dc} J at alpha = {alpha / math.pi:.4f} pi; "
            "ours = midpoint between the last energy without and the first with lift-off "
            "at the last peak",
            cause="lift-off at another energy in our model (uniform-rod inertias, assumed theta0)",
        )
    ]
    frac = np.isfinite(scr["height"]).mean(axis=1)
    below, above = scr["energy"] < c_lift, scr["energy"] > c_lift
    if below.any() and above.any():
        fb, fa = float(frac[below][-1]), float(frac[above][0])
        ok = fb > fa
        rows.append(row(
            "range of persistent angles: just below vs just above lift-off", fa - fb,
            "decreases abruptly above about 0.12 J", kind="published-statement",
            claim=claim, place="section V-B1, Fig. 3(A)", compare="check", ok=ok,
            source=OJA_SOURCE,
            note=f"fraction of [1.5, 2] pi with persistent motion: {fb:.2f} at "
            f"{scr['energy'][below][-1]:.3f} J, {fa:.2f} at {scr['energy'][above][0]:.3f} J; "
            "all: " + ", ".join(f"{x:.3f} J: {f:.2f}" for x, f in zip(scr['energy'], frac,
                                                                        strict=True)),
            cause="the range does not shrink across lift-off in our screening",
        ))  # fmt: skip
    ends = np.isfinite(scr["height"][[0, -1]]).any(axis=1)
    rows.append(row(
        "persistent motion at both ends of [0.057, 0.563] J", bool(ends.all()),
        "[0.057 N m, 0.563 N m], which we found to induce stable jumping",
        kind="published-statement",
        claim="The energy c is drawn from the interval [0.057 N m, 0.563 N m], which we "
        "found to induce stable jumping.", place="section V-A1", compare="check",
        ok=bool(ends.all()), source=OJA_SOURCE,
        note=f"persistent angles: {int(np.isfinite(scr['height'][0]).sum())} at 0.057 J, "
        f"{int(np.isfinite(scr['height'][-1]).sum())} at 0.563 J of {scr['alpha'].size}",
        cause="the motion falls silent for every screened angle at an end of the interval",
    ))  # fmt: skip
    return rows


def _monte_carlo_rows(mc: dict, scr: dict, trials: int, gamma: float, t_mc: float) -> Rows:
    """The Monte Carlo rows of V-B1 (36 of 40, the binomial test, alignment with the peak
    line, the residual deviation)."""
    n_up = int(mc["improved"].sum())
    live = np.isfinite(scr["peak_alpha"])
    peak_at = np.interp(mc["energy"], scr["energy"][live], scr["peak_alpha"][live])
    d0 = np.abs(mc["alpha0"] - peak_at) / math.pi
    d1 = (mc["alpha_final"] - peak_at) / math.pi
    setting = (
        f"{trials} trials of {t_mc:g} s, {GAMMA_NOTE.format(g=gamma)}; "
        f"{int(mc['converged'].sum())} converged by the V-A1 test; c drawn over "
        f"[{scr['energy'][live].min():.3f}, {scr['energy'][live].max():.3f}] J (the screened "
        "energies with persistent motion)"
    )
    claim = (
        "In 36 out of 40 trials, our algorithm improves the transformation weights and leads "
        "to an angle that is associated with an increased jumping height. If improvement was "
        "purely based on chance, we would expect to find 20 successful trials, distributed "
        "according to a binomial distribution. This assumption can be rejected by p < e-6."
    )
    p = _binomial_tail(n_up, trials)
    rows = [
        row(
            "Monte Carlo: trials improving the jumping height",
            n_up,
            "36",
            kind="published-number",
            claim=claim,
            place="section V-B1",
            unit="of 40",
            source=OJA_SOURCE,
            note=setting,
            cause=f"{n_up} of {trials}; a 40-trial count has a binomial spread of about "
            f"{math.sqrt(trials * 0.9 * 0.1):.1f} trials at p = 0.9, and our draws of "
            "(c, alpha0) follow our screening's persistent range",
        ),
        row(
            "Monte Carlo: binomial p-value against chance (p = 1/2)",
            p,
            "p < e-6",
            kind="published-statement",
            claim=claim,
            place="section V-B1",
            target=1e-6,
            compare="at_most",
            source=OJA_SOURCE,
            note=f"P(X >= {n_up}) for X ~ B({trials}, 1/2); 'e-6' read as 1e-6 (36 of 40 "
            f"gives {_binomial_tail(36, 40):.1e})",
            cause="our improvement count is not significant at 1e-6",
        ),
    ]
    aligned = float(np.mean(np.abs(d1))) < float(np.mean(d0))
    rows.append(row(
        "Monte Carlo: converged weights closer to the peak line than the initial ones",
        float(np.mean(np.abs(d1))), "closely aligns the initial weights with the peak angle",
        kind="published-statement",
        claim="It closely aligns the randomly chosen initial weights with the peak angle "
        "[cf. Fig. 3(A)].", place="section V-B1, Fig. 3(A)", compare="check", ok=aligned,
        unit="pi", source=OJA_SOURCE,
        note=f"mean |alpha - peak(c)|: {np.mean(d0):.4f} pi at the start, "
        f"{np.mean(np.abs(d1)):.4f} pi converged; {setting}",
        cause="the converged weights are not closer to the peak line",
    ))  # fmt: skip
    se = float(np.std(d1)) / math.sqrt(max(trials - 1, 1))
    rows.append(row(
        "Monte Carlo: converged weights deviate significantly from the peak line",
        float(np.mean(d1)), "a small but significant deviation", kind="published-statement",
        claim="Whereas the simulation results identify a small but significant deviation "
        "between converged and optimal weights ... our Monte Carlo approach demonstrates "
        "that Oja's rule does not precisely extract the optimal linear weights.",
        place="sections V-B2, VI", compare="check", ok=abs(float(np.mean(d1))) > 2 * se,
        unit="pi", source=OJA_SOURCE,
        note=f"mean alpha_final - peak(c) = {np.mean(d1):+.4f} pi, 2 standard errors "
        f"{2 * se:.4f} pi",
        cause="the mean deviation is within two standard errors of zero",
    ))  # fmt: skip
    return rows


# the optimal-control reference (sections III-IV) lives in its own module
from eigengait.papers.oja_reference import OJA_DEMO, OJA_FULL, oja_jumping  # noqa: E402

__all__ = ["OJA_DEMO", "OJA_FULL", "oja_bang_bang", "oja_jumping"]

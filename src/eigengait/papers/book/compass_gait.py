"""Demo reproductions of the orbits layer: the SLIP gait family and stability map, the
nominal compass gait, its multipliers over the retraction speed and its basin (see
:mod:`eigengait.papers.registry`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eigengait.papers.ledger import (
    COMPASS_GUESS,
    COMPASS_SOURCE,
    Figures,
    Rows,
    row,
)


def _param(system, name: str) -> float:
    return float(system.parameter_vector()[system.parameter_names.index(name)])


# -- orbits layer: compass gait ------------------------------------------------------------------
def _compass_map():
    from eigengait.orbits import PoincareMap
    from eigengait.robots import compass_gait

    return PoincareMap(
        compass_gait.build(),
        "heelstrike",
        guess=COMPASS_GUESS,
        coordinates=("theta", "thetad"),
        t_max=8.0,
    )


#: The chapter's stable range of the retraction speed, as issue 13 quotes it (the chapter
#: itself is withheld from the seeds; the spec summary B2 does not print the range).
STABLE_RANGE_CLAIM = "the gait is stable for -0.18 < phid < 0.009"
RANGE_SOURCE = (
    f"{COMPASS_SOURCE}: chapter withheld; the range as quoted from the chapter in issue 13 "
    "(not in the spec summary)"
)
NOMINAL_CLAIM = (
    "Nominal gait (the passive 'long period' gait): theta = 0.1534 rad, phi = 0.3068 rad, "
    "thetad = -0.1561 rad/s at the start of a step, step time 3.853 s"
)
NOMINAL_SOURCE = f"{COMPASS_SOURCE}: the spec summary B2 of the withheld chapter, quoted"


LYAPUNOV_CLAIM = (
    "Lyapunov sublevel sets: if v' = <grad v, F> < 0 on K = {v <= R}, K lies in the basin."
)


def nominal_gait(pmap=None, theta0: float = 0.1534):
    """The chapter's nominal gait computed from the model: the fixed point of the
    heel-strike map that starts at ``theta = theta0`` with ``phi_lc = 2 theta0``, solved
    for ``thetad0`` and the step time ``T_lc`` (a free parameter; any ``phid != 0`` makes
    it determined, the gait does not depend on ``phid``)."""
    from eigengait.orbits import NewtonOptions, find_fixed_point

    pmap = pmap or _compass_map()
    return find_fixed_point(
        pmap,
        {"theta": theta0, "thetad": -0.1561},
        params={"phid": -0.1, "phi_lc": 2 * theta0},
        free=("T_lc",),
        fix={"theta": theta0},
        options=NewtonOptions(tol=1e-13),
    )


def compass_gait(out: Path) -> tuple[Rows, Figures]:
    """Spec B2: the nominal gait computed from the model (``T_lc`` = its step time, so
    the swing line passes through the nominal heel strike and retraction leaves the gait
    unchanged), and the gait family over the retraction speed ``phid`` in [-0.3, 0.1]
    with its multipliers, the flip and the +1 crossing beside the chapter's stable range
    ``-0.18 < phid < 0.009``; the points next to the +1 crossing (0.0085, 0.009), where
    Newton from the nominal guess stalls, by :func:`~eigengait.orbits.robust_fixed_point`."""
    from eigengait.orbits import (
        ContinuationOptions,
        NewtonOptions,
        continue_gait_family,
        find_fixed_point,
        floquet_multipliers,
        join_families,
        robust_fixed_point,
    )
    from eigengait.robots import compass_gait as cg_model
    from eigengait.viz.orbit_plots import plot_gait_family

    cg = _compass_map()
    nom = nominal_gait(cg)
    T_lc = nom.free["T_lc"]
    # the printed theta0 = 0.1534 fixes the step time only to its rounding (+-5e-5 rad)
    spread = max(abs(nominal_gait(cg, 0.1534 + d).free["T_lc"] - T_lc) for d in (-5e-5, 5e-5))
    params = {"T_lc": T_lc, "phi_lc": 0.3068}
    fp = find_fixed_point(cg, params={**params, "phid": -0.1}, options=NewtonOptions(tol=1e-12))
    moved = float(np.abs(fp.z - nom.z).max())
    rows = [
        row(
            "compass.nominal thetad0",
            float(nom.z[1]),
            "-0.1561",
            kind="published-number",
            claim=NOMINAL_CLAIM,
            place="chapter, nominal gait (spec B2)",
            unit="rad/s",
            source=NOMINAL_SOURCE,
            note="fixed point with theta0 = phi_lc / 2 = 0.1534 held (the input, so theta0 "
            "itself is no row)",
            cause="the computed gait's thetad0 differs from the printed one",
        ),
        row(
            "compass.nominal step time",
            T_lc,
            "3.853",
            kind="published-number",
            claim=NOMINAL_CLAIM,
            place="chapter, nominal gait (spec B2)",
            tolerance=spread,
            tolerance_reason=f"the printed theta0 = 0.1534 (+-5e-5 rad) fixes the step time "
            f"only to +-{spread:.4f} s (dT/dtheta0 = {spread / 5e-5:.0f} s/rad)",
            unit="s",
            source=NOMINAL_SOURCE,
            note=f"T_lc of the model = this computed step time ({cg_model.NOMINAL_STEP_TIME:.6f}"
            " s by default), not the rounded 3.853",
            cause="outside the rounding of the printed theta0",
        ),
        row(
            "compass.retraction leaves the nominal gait unchanged (phid = -0.1)",
            moved,
            "the swing line passes through (T_lc, phi_lc) of the nominal gait",
            kind="published-statement",
            claim="the swing leg angle is a straight line in time through (T_lc, phi_lc) "
            "with slope phid ... Use the nominal step time and heel-strike angle for "
            "(T_lc, phi_lc)",
            place="spec B2",
            compare="check",
            ok=moved < 1e-9 and abs(fp.period - T_lc) < 1e-9,
            source=NOMINAL_SOURCE,
            note=f"max |z(phid = -0.1) - z_nominal| = {moved:.1e}, period {fp.period:.9f} s",
            cause="the fixed point moves with phid: T_lc is not the computed step time",
        ),
    ]
    opts = ContinuationOptions(step=0.05, max_step=0.3)
    up = continue_gait_family(cg, fp, "phid", (-0.3, 0.1), direction=1, options=opts)
    down = continue_gait_family(cg, fp, "phid", (-0.3, 0.1), direction=-1, options=opts)
    fam = join_families(down, up)
    fig = "compass-gait-retraction.png"
    plot_gait_family(fam, out / fig, label="retraction speed phid [rad/s]")
    flips = [b.parameter for b in fam.bifurcations if b.kind == "flip"]
    ones = [b.parameter for b in fam.bifurcations if b.kind in ("branch", "fold")]
    # the points beside the +1 crossing that the issue names: Newton from the nominal
    # guess, else continuation from the nearest converged point of the sweep
    anchors, near = [fp], []
    for phid in (0.0, 0.005, 0.008, 0.0085, 0.009):
        g = robust_fixed_point(
            cg, params={**params, "phid": phid}, anchors=anchors, options=NewtonOptions(tol=1e-12)
        )
        anchors.append(g)
        if phid in (0.0085, 0.009):
            near.append((phid, g, floquet_multipliers(cg, g)))
    lo, hi = (
        _refine(cg, nom, params, b, which) for b, which in ((flips, "flip"), (ones, "plus_one"))
    )
    inside = [(p, f) for p, _, f in near]
    rows += [
        row(
            "compass.flip_phid (fast retraction: lower end of the stable range)",
            lo,
            "-0.18",
            kind="published-number",
            claim=STABLE_RANGE_CLAIM,
            place="chapter (withheld), retraction-speed analysis",
            unit="rad/s",
            source=RANGE_SOURCE,
            note=f"{len(flips)} flip(s) on the family phid in [-0.3, 0.1]",
            cause=f"our flip at {lo:.4f} rad/s is {abs(lo + 0.18):.4f} beyond the printed "
            "-0.18 (+-0.005); the chapter's range may be read from a coarse sweep",
        ),
        row(
            "compass.plus_one_crossing_phid (forward swing: upper end of the stable range)",
            hi,
            "0.009",
            kind="published-number",
            claim=STABLE_RANGE_CLAIM,
            place="chapter (withheld), retraction-speed analysis",
            unit="rad/s",
            source=RANGE_SOURCE,
            note="; ".join(
                f"phid = {p:g}: {g.method}, |mu|max = {f.spectral_radius:.5f}" for p, g, f in near
            ),
            cause=f"our +1 crossing at {hi:.5f} rad/s",
        ),
        row(
            "compass.stable at phid = 0.0085, unstable at 0.009 (beside the upper end)",
            ", ".join(f"{p:g}: {f.classification}" for p, f in inside),
            STABLE_RANGE_CLAIM,
            kind="published-statement",
            claim=STABLE_RANGE_CLAIM,
            place="chapter (withheld), retraction-speed analysis",
            compare="check",
            ok=[f.stable for _, f in inside] == [True, False],
            source=RANGE_SOURCE,
            note="fixed points by " + "; ".join(f"{p:g}: {g.method}" for p, g, _ in near),
            cause="the stability verdicts beside 0.009 do not match the printed bound",
        ),
    ]
    return rows, [fig]


def _refine(cg, nom, params, found, which: str) -> float:
    """The retraction speed where the multiplier crosses -1 (``"flip"``) or +1
    (``"plus_one"``), by ``brentq`` around the family's (interpolated) detection in
    ``found`` (NaN unless exactly one); the gait is the nominal one for every ``phid``, so
    each evaluation starts Newton at it."""
    from scipy.optimize import brentq

    from eigengait.orbits import find_fixed_point, floquet_multipliers

    if len(found) != 1:
        return float("nan")

    def f(phid):
        g = find_fixed_point(cg, nom, params={**params, "phid": phid})
        mu = floquet_multipliers(cg, g).nontrivial.real
        return mu.min() + 1 if which == "flip" else mu.max() - 1

    return float(brentq(f, found[0] - 0.02, found[0] + 0.02, xtol=1e-7))


def compass_gait_basin(out: Path, *, n: int = 40, n_steps: int = 30) -> tuple[Rows, Figures]:
    """The basin of the compass gait with ``phid = -0.1`` over an ``n x n`` grid of
    ``(theta, thetad)`` starts (``n_steps`` steps each) and the sampled Lyapunov
    sublevel-set estimate (spec M4)."""
    from eigengait.orbits import basin_of_attraction, find_fixed_point
    from eigengait.viz.orbit_plots import plot_basin

    cg = _compass_map()
    fp = find_fixed_point(cg, params={"phid": -0.1})
    basin = basin_of_attraction(
        cg,
        fp,
        {"theta": np.linspace(0.10, 0.20, n), "thetad": np.linspace(-0.25, -0.05, n)},
        n_steps=n_steps,
    )
    fig = "compass-gait-basin.png"
    plot_basin(basin, out / fig, title=None)
    frac = basin.fraction()
    rows = [
        row(
            "compass_basin.converged_fraction",
            frac,
            kind="regression",
            compare="check",
            ok=0.0 < frac < 1.0 and bool(basin.fell.any()),
            source="regression: a bounded basin (nearby starts converge, far ones fall) by "
            "repeated return maps (spec M4 method; no published basin of this gait)",
            cause="the sampled basin is empty or covers the whole grid",
            note=f"{n} x {n} starts, {n_steps} steps; fell {basin.fell.mean():.1%}",
        )
    ]
    ly = basin.lyapunov
    if ly is None:
        rows.append(
            row(
                "compass_basin.lyapunov_sublevel_set_in_basin",
                "no estimate",
                LYAPUNOV_CLAIM,
                kind="published-statement",
                claim=LYAPUNOV_CLAIM,
                place="spec M4 (Giesl and Wagner chapter)",
                compare="check",
                ok=False,
                source="Giesl, Wagner, Fast Motions 2006 (spec M4)",
                cause="no Lyapunov estimate was found",
            )
        )
    else:
        inside = ly.value(basin.Z0) <= ly.level
        share = float(basin.converged[inside].mean()) if inside.any() else float("nan")
        rows.append(
            row(
                "compass_basin.lyapunov_sublevel_set_in_basin (share of starts with v <= R "
                "that converge)",
                share,
                LYAPUNOV_CLAIM,
                kind="published-statement",
                claim=LYAPUNOV_CLAIM,
                place="spec M4 (Giesl and Wagner chapter)",
                compare="check",
                ok=share == 1.0,
                source="Giesl, Wagner, Fast Motions 2006 (spec M4); sampled estimate",
                cause="some starts inside the sublevel set do not converge",
                note=f"R = {ly.level:.3g}, {int(inside.sum())} starts inside",
            )
        )
    return rows, [fig]

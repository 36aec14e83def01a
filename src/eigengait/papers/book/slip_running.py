"""Demo reproductions of the orbits layer: the SLIP gait family and stability map, the
nominal compass gait, its multipliers over the retraction speed and its basin (see
:mod:`eigengait.papers.registry`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eigengait.papers.ledger import (
    DOCS_ORBITS,
    SLIP_APEX,
    SLIP_SOURCE,
    Figures,
    Rows,
    row,
)

SLIP_CLAIM = (
    "The chapter discusses which (k, alpha0) give self-stable running at a given speed and "
    "the speed ranges of stable walking and running."
)
SLIP_PLACE = "chapter (withheld), spring-mass running; spec summary B1"
SLIP_SPEC = f"{SLIP_SOURCE}: the chapter is withheld; the spec summary B1 is quoted"
REGRESSION = f"{DOCS_ORBITS}; the spec summary of the withheld chapter prints no number"


def _slip_map():
    from eigengait.orbits import PoincareMap
    from eigengait.robots import slip

    system = slip.build()
    x = system.state_vector(SLIP_APEX)
    energy = system.output_function("energy", "flight")
    E0 = float(energy(0.0, x, system.parameter_vector(), system.input_vector()))
    return PoincareMap(system, "apex", guess=SLIP_APEX), E0


def _param(system, name: str) -> float:
    return float(system.parameter_vector()[system.parameter_names.index(name)])


def slip_family(out: Path, *, forward_steps: int = 40) -> tuple[Rows, Figures]:
    """SLIP (m = 80 kg, k = 20 kN/m, l0 = 1 m) at the energy of an apex at 1 m and 5 m/s:
    the gait family over ``alpha0`` in 60-75 deg (pseudo-arclength, both directions) with
    fold and flip, and fixed points at 67-70 deg whose Floquet verdict is checked by
    ``forward_steps`` strides of forward simulation."""
    from eigengait.orbits import continue_gait_family, find_fixed_point, join_families
    from eigengait.orbits import stability_map as run_map
    from eigengait.viz.orbit_plots import plot_gait_family

    pm, E0 = _slip_map()
    fix = {"energy": E0}
    fp = find_fixed_point(pm, fix=fix)
    lo, hi = np.radians(60.0), np.radians(75.0)
    up = continue_gait_family(pm, fp, "alpha0", (lo, hi), fix=fix, direction=1)
    down = continue_gait_family(pm, fp, "alpha0", (lo, hi), fix=fix, direction=-1)
    fam = join_families(down, up)
    fig = "slip-alpha0-family.png"
    plot_gait_family(fam, out / fig, scale=180 / np.pi, label="alpha0 [deg]")
    deg = np.degrees
    folds = [deg(b.parameter) for b in fam.bifurcations if b.kind == "fold"]
    flips = [deg(b.parameter) for b in fam.bifurcations if b.kind == "flip"]
    stable_alpha = deg(fam.values[fam.stable])
    rows = []
    if folds and flips and stable_alpha.size:
        band = (min(folds), max(flips))
        inside = bool(np.all((stable_alpha >= band[0] - 0.05) & (stable_alpha <= band[1] + 0.05)))
        rows.append(
            row(
                "slip.stable_band_alpha0 (fold to flip)",
                f"{band[0]:.2f}-{band[1]:.2f} deg",
                "self-stable running for some (k, alpha0) at a given speed",
                kind="published-statement",
                claim=SLIP_CLAIM,
                place=SLIP_PLACE,
                compare="check",
                ok=band[0] < band[1] and inside,
                source=SLIP_SPEC,
                cause="no band of stable gaits between the fold and the flip",
                note=f"{int(fam.stable.sum())} of {fam.values.size} family points stable, "
                "all inside the band",
            )
        )
    else:
        rows.append(
            row(
                "slip.stable_band_alpha0 (fold to flip)",
                f"folds {folds}, flips {flips}, {stable_alpha.size} stable points",
                "self-stable running for some (k, alpha0) at a given speed",
                kind="published-statement",
                claim=SLIP_CLAIM,
                place=SLIP_PLACE,
                compare="check",
                ok=False,
                source=SLIP_SPEC,
                cause="the family has no fold and flip bounding a stable band",
            )
        )
    for kind, found, ref in (("fold", folds, 66.31), ("flip", flips, 68.82)):
        rows.append(
            row(
                f"slip.{kind}_alpha0",
                found[0] if len(found) == 1 else float("nan"),
                kind="regression",
                target=ref,
                tolerance=0.05,
                unit="deg",
                source=REGRESSION,
                cause=f"the {kind} moved from our earlier {ref} deg",
                note=f"{len(found)} {kind}(s) detected",
            )
        )
    rows.append(
        row(
            "slip.family_end_alpha0 (flight phase vanishes)",
            float(deg(up.values[-1])),
            kind="regression",
            target=70.84,
            tolerance=0.05,
            unit="deg",
            source=REGRESSION,
            cause="the end of the family moved",
            note=f"continuation status {up.status}",
        )
    )
    angles = (67.0, 68.0, 69.0, 70.0)
    k = _param(pm.system, "k")
    sm = run_map(
        pm, ("k", [k]), ("alpha0", np.radians(angles)), fix=fix, forward_steps=forward_steps
    )
    for i, a in enumerate(angles):
        mu = sm.multipliers[i, 0]
        mu = mu[np.isfinite(mu)]
        verdict = "stable" if sm.stable[i, 0] else "unstable"
        follow = "attracts" if sm.attracts[i, 0] else "does not attract"
        y, vx = sm.Z[i, 0]
        real = mu.size == 1 and abs(np.imag(mu[0])) < 1e-12
        value = float(np.real(mu[0])) if real else float(np.abs(mu).max(initial=np.nan))
        rows.append(
            row(
                f"slip.alpha0_{a:g}deg: non-trivial multiplier"
                + ("" if real else " (spectral radius)"),
                value,
                kind="regression",
                compare="check",
                ok=bool(sm.found[i, 0]) and bool(sm.stable[i, 0] == sm.attracts[i, 0]),
                source=f"self-consistency: Floquet verdict = {forward_steps} strides of forward "
                "simulation from a perturbed start (no published number)",
                cause="the Floquet verdict and the forward simulation disagree",
                note=f"{verdict}; forward: {follow}; apex ({y:.5f} m, {vx:.5f} m/s)",
            )
        )
    return rows, [fig]


def slip_stability_map(
    out: Path, *, n: int = 20, forward_steps: int = 30, executor: str | None = None
) -> tuple[Rows, Figures]:
    """The SLIP stability map over ``k`` in 10-40 kN/m and ``alpha0`` in 60-75 deg
    (``n x n``) at the energy of an apex at 1 m and 5 m/s, run as the shipped study
    ``slip_stability_map`` (eigengait.studies: one fixed point and Floquet analysis per
    point, on a process pool by default, stored in ``out/slip-stability-map-study``),
    every fixed point checked by ``forward_steps`` strides."""
    from eigengait.studies import library_study, run_study
    from eigengait.studies.edit import with_values
    from eigengait.viz.maps import plot_metric_map

    study = with_values(
        library_study("slip_stability_map").read_text(),
        {"vary.k.n": n, "vary.alpha0.n": n, "analysis.forward_steps": forward_steps},
    )
    res = run_study(
        study, out / "slip-stability-map-study", executor=executor, progress=False, replace=True
    )
    ds = res.dataset.transpose("alpha0", "k")
    fig = "slip-stability-map.png"
    plot_metric_map(
        ds,
        "spectral_radius",
        out / fig,
        x_scale=1e-3,
        y_scale=180 / np.pi,
        x_label="k [kN/m]",
        y_label="alpha0 [deg]",
        mark="stable",
    )
    ks, alphas = ds["k"].values, ds["alpha0"].values
    found = ds["status"].values == 1
    stable = found & (ds["stable"].values == 1)
    agree = (ds["stable"].values == ds["attracts"].values)[found]
    # centre of the stable band at every stiffness that has stable gaits
    cols = [j for j in range(ks.size) if stable[:, j].any()]
    centres = [np.degrees(alphas[stable[:, j]]).mean() for j in cols]
    slope = float(np.polyfit(ks[cols] * 1e-3, centres, 1)[0]) if len(cols) >= 2 else float("nan")
    rows = [
        row(
            "slip_map.floquet_vs_forward_agreement",
            float(agree.mean()) if agree.size else float("nan"),
            kind="regression",
            target=1.0,
            tolerance=0.0,
            source=f"self-consistency: Floquet verdict = {forward_steps} strides of forward "
            "simulation per fixed point (no published number)",
            cause="some Floquet verdicts disagree with the forward simulation",
            note=f"{int(found.sum())} of {found.size} grid points with a gait "
            f"(study on {res.executor} x{res.workers}, {res.wall_time:.1f} s)",
        ),
        row(
            "slip_map.stable_grid_points",
            int(stable.sum()),
            "self-stable running for some (k, alpha0) at a given speed",
            kind="published-statement",
            claim=SLIP_CLAIM,
            place=SLIP_PLACE,
            compare="check",
            ok=int(stable.sum()) >= 1,
            source=SLIP_SPEC,
            cause="no stable gait on the grid",
            note=f"{n} x {n} grid",
        ),
        row(
            "slip_map.stable_band_slope d(alpha0)/dk",
            slope,
            kind="regression",
            target=0.0,
            compare="at_least",
            unit="deg per kN/m",
            source="regression: a stiffer leg needs a steeper angle of attack in our map (the "
            "spec summary of the withheld chapter does not state the trend)",
            cause="the stable band no longer steepens with k",
            note=f"linear fit of the band centre over {len(cols)} stiffnesses",
        ),
    ]
    return rows, [fig]

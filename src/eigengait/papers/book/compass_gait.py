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
    DOCS_ORBITS,
    Figures,
    Rows,
    _model_ref_row,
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


def compass_gait(out: Path) -> tuple[Rows, Figures]:
    """Spec B2: the nominal gait (fixed point of the heel-strike map) with retraction
    (``phid = -0.1``) and with the swing leg fixed (``phid = 0``) beside the spec's values,
    and the gait family over the retraction speed ``phid`` in [-0.3, 0.1] with its
    multipliers, flip and +1 crossing."""
    from eigengait.orbits import (
        ContinuationOptions,
        NewtonOptions,
        continue_gait_family,
        find_fixed_point,
        floquet_multipliers,
        join_families,
    )
    from eigengait.robots import compass_gait as cg_model
    from eigengait.viz.orbit_plots import plot_gait_family

    cg = _compass_map()
    rows = []
    fps = {}
    for phid in (-0.1, 0.0):
        fp = find_fixed_point(cg, params={"phid": phid}, options=NewtonOptions(tol=1e-12))
        fps[phid] = fp
        at = f"phid = {phid:g}"
        note = f"Newton residual {fp.residual:.1e}"
        rows += [
            _model_ref_row(cg_model, "nominal_theta0", float(fp.z[0]), f"compass.theta0 ({at})"),
            _model_ref_row(cg_model, "nominal_thetad0", float(fp.z[1]), f"compass.thetad0 ({at})"),
            _model_ref_row(
                cg_model, "nominal_step_time", float(fp.period), f"compass.step_time ({at})", note
            ),
        ]
    fl = floquet_multipliers(cg, fps[-0.1])
    mu = ", ".join(f"{m.real:.4f}" if abs(m.imag) < 1e-12 else f"{m:.4f}" for m in fl.nontrivial)
    opts = ContinuationOptions(step=0.05, max_step=0.3)
    up = continue_gait_family(cg, fps[-0.1], "phid", (-0.3, 0.1), direction=1, options=opts)
    down = continue_gait_family(cg, fps[-0.1], "phid", (-0.3, 0.1), direction=-1, options=opts)
    fam = join_families(down, up)
    fig = "compass-gait-retraction.png"
    plot_gait_family(fam, out / fig, label="retraction speed phid [rad/s]")
    flips = [b.parameter for b in fam.bifurcations if b.kind == "flip"]
    ones = [b.parameter for b in fam.bifurcations if b.kind in ("branch", "fold")]
    stable_phid = fam.values[fam.stable]
    lo, hi = (min(flips) if flips else np.nan), (max(ones) if ones else np.nan)
    rows += [
        row(
            "compass.multipliers (phid = -0.1)",
            mu,
            "moderate retraction: stable",
            compare="check",
            ok=bool(fl.stable),
            source=COMPASS_SOURCE,
            note=f"{fl.classification}, spectral radius {fl.spectral_radius:.4f}",
        ),
        row(
            "compass.stable_range_phid (flip to +1 crossing)",
            f"{lo:.4f} to {hi:.4f} rad/s",
            "stable for moderate retraction; fast retraction and forward swing unstable",
            compare="check",
            ok=bool(
                flips
                and ones
                and lo < -0.1 < hi
                and stable_phid.size
                and np.all((stable_phid >= lo - 1e-3) & (stable_phid <= hi + 1e-3))
            ),
            source=COMPASS_SOURCE,
            note=f"{int(fam.stable.sum())} of {fam.values.size} family points stable",
        ),
        row(
            "compass.flip_phid (fast retraction)",
            flips[0] if len(flips) == 1 else float("nan"),
            -0.1853,
            tolerance=2e-3,
            unit="rad/s",
            source=DOCS_ORBITS,
        ),
        row(
            "compass.plus_one_crossing_phid (forward swing)",
            ones[0] if len(ones) == 1 else float("nan"),
            0.0079,
            tolerance=2e-3,
            unit="rad/s",
            source=DOCS_ORBITS,
        ),
    ]
    return rows, [fig]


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
            "a bounded basin: nearby starts converge, far ones fall",
            compare="check",
            ok=0.0 < frac < 1.0 and bool(basin.fell.any()),
            source="spec M4 (basin by repeated return maps)",
            note=f"{n} x {n} starts, {n_steps} steps; fell {basin.fell.mean():.1%}",
        )
    ]
    ly = basin.lyapunov
    if ly is None:
        rows.append(
            row(
                "compass_basin.lyapunov_sublevel_set_in_basin",
                "no estimate",
                "the sublevel set v <= R lies in the basin",
                compare="check",
                ok=False,
                source="spec M4",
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
                1.0,
                tolerance=0.0,
                source="spec M4: the sublevel set v <= R lies in the basin (sampled estimate)",
                note=f"R = {ly.level:.3g}, {int(inside.sum())} starts inside",
            )
        )
    return rows, [fig]

"""The paper reproductions of ``eigengait demo``: the flagship results of the modes and
orbits layers, each with figures and rows of a paper-vs-eigengait table.

A reproduction is a function ``fn(out, **sizes) -> (rows, figures)`` that computes every
number in the run with the library's public functions (the ones the tests use), writes its
figures (PNG) into ``out`` and returns table rows made by :func:`row`: the quantity, our
value, the published value (a number, or the published statement for a qualitative
result), the tolerance, the source and whether it holds. Where a paper or the spec prints
no number, the reference is the value documented in ``docs/`` (its source says so: a
regression check, not a published number). :func:`run_reproduction` never raises: a
failing reproduction is recorded with its error and the demo goes on.

* ``eigenmodes_fig4``: eigenmodes paper Fig. 4, the pantograph leg on its radial mode;
* ``modes_reference``: the modes layer's reference table (:mod:`eigengait.modes.reference`)
  with the matched two-segment leg's mode field (eq. 12);
* ``modal_matching``: modal matching (eq. 18) of the two-segment leg and the deflection
  test of the matching paper's Fig. 4a;
* ``slip_family``: the SLIP gait family over ``alpha0`` with fold and flip;
* ``slip_stability_map``: the SLIP stability map over ``(k, alpha0)``;
* ``compass_gait``: the nominal compass gait and its multipliers over the retraction speed;
* ``compass_gait_basin``: the compass gait's basin of attraction and Lyapunov estimate.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

Rows = list[dict]
Figures = list[str]

DOCS_ORBITS = "eigengait docs/orbits.md (regression: no published number)"
SLIP_SOURCE = "Seyfarth et al., Fast Motions 2006 (spec B1)"
COMPASS_SOURCE = "Wisse et al., Fast Motions 2006 (spec B2)"
SLIP_APEX = {"y": 1.0, "vx": 5.0, "vy": 0.0}  # the apex of the spec: 1 m high at 5 m/s
COMPASS_GUESS = {"theta": 0.1534, "thetad": -0.1561}  # the spec's nominal gait (B2)


@dataclass(frozen=True)
class Reproduction:
    """One reproduction: ``function(out, **kwargs) -> (rows, figures)``; ``models`` are
    the zoo models it needs (``--models`` selects the reproductions whose models were
    asked for); ``cheap`` ones (about a second) run in ``--quick``."""

    key: str
    title: str
    paper: str
    models: tuple[str, ...]
    function: Callable[..., tuple[Rows, Figures]]
    cheap: bool = False
    kwargs: Mapping[str, Any] = field(default_factory=dict)


def row(
    quantity: str,
    ours: Any,
    published: Any,
    *,
    tolerance: float | None = None,
    compare: str = "abs",
    unit: str = "",
    source: str = "",
    note: str = "",
    ok: bool | None = None,
) -> dict:
    """A table row. ``compare``: ``"abs"`` (``|ours - published| <= tolerance``),
    ``"at_least"`` (``ours >= published``), ``"at_most"`` (``ours <= published``) or
    ``"check"`` (a qualitative published statement; ``ok`` given by the caller). A
    non-finite ``ours`` never passes."""
    if compare == "check":
        if ok is None:
            raise ValueError("a 'check' row needs ok=")
        passed = bool(ok)
    else:
        x = float(ours)
        p = float(published)
        if not math.isfinite(x):
            passed = False
        elif compare == "abs":
            passed = abs(x - p) <= float(tolerance if tolerance is not None else 0.0)
        elif compare == "at_least":
            passed = x >= p
        elif compare == "at_most":
            passed = x <= p
        else:
            raise ValueError(f"unknown compare {compare!r}")
        ours, published = x, p
    return {
        "quantity": quantity,
        "ours": ours,
        "published": published,
        "tolerance": tolerance,
        "compare": compare,
        "unit": unit,
        "source": source,
        "note": note,
        "ok": passed,
    }


def format_value(value: Any) -> str:
    """A table cell: floats to 6 significant digits (tiny ones in e-notation)."""
    if value is None:
        return ""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    if not math.isfinite(value):
        return str(value)
    if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e6):
        return f"{value:.3e}"
    return f"{value:.6g}"


def format_tolerance(r: Mapping) -> str:
    if r["compare"] == "check":
        return "qualitative"
    if r["compare"] == "at_least":
        return f">= {format_value(r['published'])}"
    if r["compare"] == "at_most":
        return f"<= {format_value(r['published'])}"
    return f"± {r['tolerance']:.3g}"


def _ref_row(ref, ours: float, *, quantity: str | None = None, note: str = "") -> dict:
    """A row of a :class:`eigengait.modes.reference.ReferenceValue` (its published value,
    tolerance, comparison and source)."""
    compare = "at_least" if ref.compare == "at_least" else "abs"
    return row(
        quantity or ref.name,
        ours,
        ref.published,
        tolerance=ref.tolerance,
        compare=compare,
        unit=ref.unit,
        source=ref.source,
        note=note,
    )


def _model_ref_row(module, key: str, ours: float, quantity: str, note: str = "") -> dict:
    """A row of a zoo module's ``REFERENCE[key]`` (value, unit, tolerance, source)."""
    ref = module.REFERENCE[key]
    return row(
        quantity,
        ours,
        ref["value"],
        tolerance=ref["tolerance"],
        unit=ref.get("unit", ""),
        source=f"{ref.get('source', '')}; {module.__name__.rsplit('.', 1)[-1]}.REFERENCE",
        note=note,
    )


# -- modes layer -----------------------------------------------------------------------------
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
    up = continue_gait_family(pm, fp, "alpha0", (lo, hi), fix=fix)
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
                "self-stable running in a narrow band of alpha0",
                compare="check",
                ok=band[0] < band[1] and inside,
                source=SLIP_SOURCE,
                note=f"{int(fam.stable.sum())} of {fam.values.size} family points stable, "
                "all inside the band",
            )
        )
    else:
        rows.append(
            row(
                "slip.stable_band_alpha0 (fold to flip)",
                f"folds {folds}, flips {flips}, {stable_alpha.size} stable points",
                "self-stable running in a narrow band of alpha0",
                compare="check",
                ok=False,
                source=SLIP_SOURCE,
            )
        )
    for kind, found, ref in (("fold", folds, 66.31), ("flip", flips, 68.82)):
        rows.append(
            row(
                f"slip.{kind}_alpha0",
                found[0] if len(found) == 1 else float("nan"),
                ref,
                tolerance=0.05,
                unit="deg",
                source=DOCS_ORBITS,
                note=f"{len(found)} {kind}(s) detected",
            )
        )
    rows.append(
        row(
            "slip.family_end_alpha0 (flight phase vanishes)",
            float(deg(up.values[-1])),
            70.84,
            tolerance=0.05,
            unit="deg",
            source=DOCS_ORBITS,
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
                "Floquet verdict = forward simulation",
                compare="check",
                ok=bool(sm.found[i, 0]) and bool(sm.stable[i, 0] == sm.attracts[i, 0]),
                source=f"issue acceptance 2 ({forward_steps} strides from a perturbed start)",
                note=f"{verdict}; forward: {follow}; apex ({y:.5f} m, {vx:.5f} m/s)",
            )
        )
    return rows, [fig]


def slip_stability_map(out: Path, *, n: int = 25, forward_steps: int = 30) -> tuple[Rows, Figures]:
    """The SLIP stability map over ``k`` in 10-40 kN/m and ``alpha0`` in 60-75 deg
    (``n x n``, one batch) at the energy of an apex at 1 m and 5 m/s, every fixed point
    checked by ``forward_steps`` strides."""
    from eigengait.orbits import stability_map as run_map
    from eigengait.viz.orbit_plots import plot_stability_map

    pm, E0 = _slip_map()
    ks = np.linspace(10e3, 40e3, n)
    alphas = np.radians(np.linspace(60.0, 75.0, n))
    sm = run_map(pm, ("k", ks), ("alpha0", alphas), fix={"energy": E0}, forward_steps=forward_steps)
    fig = "slip-stability-map.png"
    plot_stability_map(
        sm, out / fig, x_scale=1e-3, y_scale=180 / np.pi, x_label="k [kN/m]", y_label="alpha0 [deg]"
    )
    stable = sm.stable & sm.found
    # centre of the stable band at every stiffness that has stable gaits
    cols = [j for j in range(n) if stable[:, j].any()]
    centres = [np.degrees(alphas[stable[:, j]]).mean() for j in cols]
    slope = float(np.polyfit(ks[cols] * 1e-3, centres, 1)[0]) if len(cols) >= 2 else float("nan")
    rows = [
        row(
            "slip_map.floquet_vs_forward_agreement",
            sm.agreement(),
            1.0,
            tolerance=0.0,
            source=f"issue acceptance 2 ({forward_steps} strides per fixed point)",
            note=f"{int(sm.found.sum())} of {n * n} grid points with a gait",
        ),
        row(
            "slip_map.stable_grid_points",
            int(stable.sum()),
            1,
            compare="at_least",
            source=f"{SLIP_SOURCE}: a region of self-stable running",
            note=f"{n} x {n} grid",
        ),
        row(
            "slip_map.stable_band_slope d(alpha0)/dk",
            slope,
            0.0,
            compare="at_least",
            unit="deg per kN/m",
            source=f"{SLIP_SOURCE}: a stiffer leg needs a steeper angle of attack",
            note=f"linear fit of the band centre over {len(cols)} stiffnesses",
        ),
    ]
    return rows, [fig]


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
    up = continue_gait_family(cg, fps[-0.1], "phid", (-0.3, 0.1), options=opts)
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


REPRODUCTIONS: tuple[Reproduction, ...] = (
    Reproduction(
        "eigenmodes_fig4",
        "Eigenmodes paper Fig. 4: the pantograph leg on its radial mode",
        "Lakatos, Friedl, Albu-Schaeffer, RA-L 2017",
        ("pantograph_leg",),
        eigenmodes_fig4,
        cheap=True,
    ),
    Reproduction(
        "modes_reference",
        "Modes reference table (eigengait.modes.reference) and eq. 12 mode field",
        "Lakatos et al. RA-L 2017, Lakatos and Albu-Schaeffer RA-L 2016",
        ("two_segment_leg", "pantograph_leg", "jumping_leg", "pslip_quadruped"),
        modes_reference,
    ),
    Reproduction(
        "modal_matching",
        "Modal matching of the two-segment leg (eq. 18) and Fig. 4a deflection",
        "Lakatos, Albu-Schaeffer, RA-L 2016",
        ("two_segment_leg",),
        modal_matching,
    ),
    Reproduction(
        "slip_family",
        "SLIP gait family over alpha0 (apex 1 m, 5 m/s), fold and flip",
        SLIP_SOURCE,
        ("slip",),
        slip_family,
    ),
    Reproduction(
        "slip_stability_map",
        "SLIP stability map over (k, alpha0)",
        SLIP_SOURCE,
        ("slip",),
        slip_stability_map,
    ),
    Reproduction(
        "compass_gait",
        "Compass gait: nominal gait and multipliers over the retraction speed",
        COMPASS_SOURCE,
        ("compass_gait",),
        compass_gait,
    ),
    Reproduction(
        "compass_gait_basin",
        "Compass gait: basin of attraction and Lyapunov estimate",
        COMPASS_SOURCE,
        ("compass_gait",),
        compass_gait_basin,
    ),
)


def reproduction_plan(
    *,
    quick: bool = False,
    models: Sequence[str] | None = None,
    keys: Sequence[str] | None = None,
) -> list[Reproduction]:
    """The reproductions to run: ``keys`` if given (unknown keys raise ``ValueError``);
    otherwise every one (``quick``: only the cheap ones), restricted to those whose models
    are all in ``models`` when models are given."""
    by_key = {r.key: r for r in REPRODUCTIONS}
    if keys is not None:
        unknown = [k for k in keys if k not in by_key]
        if unknown:
            raise ValueError(f"unknown reproduction(s) {unknown}; known: {list(by_key)}")
        return [by_key[k] for k in keys]
    plan = [r for r in REPRODUCTIONS if r.cheap or not quick]
    if models is not None:
        plan = [r for r in plan if set(r.models) <= set(models)]
    return plan


def run_reproduction(out: str | Path, repro: Reproduction, **kwargs: Any) -> dict:
    """Run one reproduction into ``out``; never raises. Returns ``key``, ``title``,
    ``paper``, ``rows``, ``figures``, ``passed``, ``total``, ``error`` (``None`` or the
    exception with the last frame of its traceback) and ``wall_time``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    record: dict[str, Any] = {
        "key": repro.key,
        "title": repro.title,
        "paper": repro.paper,
        "rows": [],
        "figures": [],
        "passed": 0,
        "total": 0,
        "error": None,
        "wall_time": None,
    }
    t0 = time.perf_counter()
    try:
        rows, figures = repro.function(out, **{**repro.kwargs, **kwargs})
        record["rows"] = list(rows)
        record["figures"] = [f for f in figures if (out / f).is_file()]
        missing = [f for f in figures if not (out / f).is_file()]
        if missing:
            record["error"] = f"figure(s) not written: {', '.join(missing)}"
    except Exception as err:  # the demo reports every failure and goes on
        where = traceback.extract_tb(err.__traceback__)[-1]
        record["error"] = (
            f"{type(err).__name__}: {err} (at {Path(where.filename).name}:{where.lineno})"
        )
    record["passed"] = sum(bool(r["ok"]) for r in record["rows"])
    record["total"] = len(record["rows"])
    record["wall_time"] = time.perf_counter() - t0
    return record


def reproduction_ok(record: Mapping) -> bool:
    """No error and every row holds."""
    return record["error"] is None and record["passed"] == record["total"]

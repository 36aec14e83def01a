"""Every number of the eigenmodes and modal matching papers that the modes layer
reproduces, next to the published value and the tolerance the tests hold it to.

``reproduce()`` computes our value of every entry (a few seconds) and returns the rows of
the table (``name``, ``ours``, ``published``, ``tolerance``, ``compare``, ``unit``,
``source``, ``ok``); ``table()`` formats them. Published values of the zoo models come
from their ``REFERENCE`` dicts (one source of truth); the closed forms (eqs. 12-13, 18-19,
22-23) are published as formulas, so the entry is the largest deviation from them (0
published). ``compare`` is ``"abs"`` (``|ours - published| <= tolerance``) or
``"at_least"`` (``ours >= published``, for "orders of magnitude more").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from eigengait.robots import pantograph_leg as pantograph
from eigengait.robots import two_segment_leg as two_seg

EIGENMODES = "Lakatos, Friedl, Albu-Schaeffer, RA-L 2017"
MATCHING = "Lakatos, Albu-Schaeffer, RA-L 2016"
SEED = 20170


@dataclass(frozen=True)
class ReferenceValue:
    """One published number and how closely we reproduce it."""

    name: str
    published: float
    tolerance: float
    unit: str
    source: str
    compare: str = "abs"

    def ok(self, ours: float) -> bool:
        if not np.isfinite(ours):
            return False
        if self.compare == "at_least":
            return ours >= self.published
        return abs(ours - self.published) <= self.tolerance


def _matched_two_segment(rng):
    k1 = rng.uniform(0.5, 5.0)
    return {
        "m_t": rng.uniform(0.1, 3.0),
        "m_l": 0.0,
        "l": rng.uniform(0.02, 0.5),
        "k1": k1,
        "k2": k1,
    }


def _two_segment_closed_forms() -> dict[str, float]:
    """Max deviations from eqs. 12, 13 (relative), 18 (relative), 19 over random
    configurations (|cos(q2 - q1)| in [0.05, 0.95]) and matched parameters."""
    from eigengait.modes import angle_between, linear_modes, modal_dynamics

    system = two_seg.build(gravity=False)
    rng = np.random.default_rng(SEED)
    W12 = two_seg.MODAL_MATRIX_EQ12
    md = modal_dynamics(system, W12)
    out = dict.fromkeys(("eq12", "eq13", "eq18", "eq19"), 0.0)
    done = 0
    while done < 30:
        par = _matched_two_segment(rng)
        q = rng.uniform(-math.pi, math.pi, 2)
        if not 0.05 <= abs(math.cos(q[1] - q[0])) <= 0.95:
            continue
        m = linear_modes(system, q, params=par)
        ang = max(
            min(angle_between(m.eigenvectors[:, i], W12[:, j]) for j in range(2)) for i in range(2)
        )
        ref = np.sort(two_seg.eigenvalues_eq13(*q, m_t=par["m_t"], l=par["l"], k1=par["k1"]))
        z = np.linalg.solve(W12, q)
        scale = 2 * par["m_t"] * par["l"] ** 2
        M18 = np.diag([1 - math.cos(2 * z[0]), 1 + math.cos(2 * z[0])]) * scale
        rest = {"theta1": 0.0, "theta2": 0.0}
        f19 = md.evaluate("elastic_force", z, params=par, inputs=rest)
        out["eq12"] = max(out["eq12"], ang)
        out["eq13"] = max(out["eq13"], float(np.max(np.abs(m.eigenvalues - ref) / ref)))
        out["eq18"] = max(
            out["eq18"], float(np.abs(md.evaluate("inertia", z, params=par) - M18).max() / scale)
        )
        out["eq19"] = max(
            out["eq19"],
            float(np.abs(f19 - 2 * par["k1"] * z).max() / (2 * par["k1"] * np.abs(z).max())),
        )
        done += 1
    return out


def _knee_grid() -> list[dict[str, float]]:
    return [
        {"q1": -a / 2 + b, "q2": a / 2 + b}
        for a in np.radians([40.0, 80.0, 120.0])
        for b in np.radians([-20.0, 0.0, 20.0])
    ]


def _two_segment_design() -> dict[str, float]:
    from eigengait.modes import match_design

    res = match_design(
        two_seg.build(),
        ["m_l", "k2"],
        _knee_grid(),
        start={"m_l": 0.1, "k2": 3.0},
        bounds={"m_l": (0.0, None)},
    )
    k1 = two_seg.PARAMETERS["k1"][0]
    return {"m_l": res.parameters["m_l"], "k2_over_k1": res.parameters["k2"] / k1}


def _pantograph_design() -> dict[str, float]:
    """Eqs. 20-24 from wrong starts with the section V-A parameters (linear springs for
    step 2, as in IV-B 1), and eqs. 22-23 at the result."""
    from eigengait.modes import (
        angle_between,
        linear_modes,
        match_design,
        match_invariance,
        modal_dynamics,
    )

    system = pantograph.build(case=1)
    par = dict(pantograph.section_va_parameters(1), k_cub=0.0)
    res = match_design(
        system, ["I1c", "alpha"], _knee_grid(), params=par, start={"I1c": 5e-4, "alpha": 1.6}
    )
    W = pantograph.modal_matrix_eq22(par["beta"])
    matched = {**par, **res.parameters}
    inv = match_invariance(
        system,
        W[:, 1],
        np.zeros(2),
        ["m3"],
        z=np.linspace(-0.6, 0.6, 7),
        zd=np.linspace(-3.0, 3.0, 5),
        params=matched,
        inputs={"theta1": 0.0, "theta2": 0.0},
        start={"m3": 0.3},
    )
    ang = 0.0
    for q in _knee_grid():
        m = linear_modes(system, q, params=matched)
        ang = max(
            ang,
            max(
                min(angle_between(m.eigenvectors[:, i], W[:, j]) for j in range(2))
                for i in range(2)
            ),
        )
    md = modal_dynamics(system, W)
    err23 = 0.0
    for z in np.random.default_rng(SEED).uniform(-1.0, 1.0, (10, 2)):
        f = md.evaluate("elastic_force", z, params=matched, inputs={"theta1": 0, "theta2": 0})
        ref = pantograph.modal_elastic_force_eq23(z, k_lin=par["k_lin"], beta=par["beta"])
        err23 = max(err23, float(np.abs(f - ref).max() / np.abs(ref).max()))
    return {
        "I13": res.parameters["I1c"] + par["I3c"],
        "alpha": res.parameters["alpha"],
        "m3": inv.parameters["m3"],
        "eq22": ang,
        "eq23": err23,
    }


def _fig4() -> dict[str, float]:
    from eigengait.modes import simulate_on_mode

    W = pantograph.modal_matrix_eq22(1.0)
    q0 = W @ np.array(pantograph.Z_EQ)
    out = {}
    for case in (1, 2):
        _, d = simulate_on_mode(
            pantograph.build(case=case), W[:, 1], q0, math.radians(-15.0), t_final=3.3, W=W
        )
        out[f"z1_{case}"] = float(np.abs(d.z[:, 0]).max())
        out[f"z1d_{case}"] = float(np.abs(d.zd[:, 0]).max())
        out[f"straight_{case}"] = d.straightness
    return out


def jumping_leg_stance_configuration(knee: float = 1.0, lean: float = 0.0) -> dict:
    """A stance configuration of the jumping leg (Stratmann et al. 2017) with the foot at
    the origin: thigh and shank at ``lean -+ knee / 2`` from the vertical (absolute,
    clockwise), the base placed above the foot."""
    from eigengait.robots import jumping_leg

    l1 = l2 = float(jumping_leg.REFERENCE["l_1"]["value"])
    q1, q2 = lean - knee / 2, lean + knee / 2
    foot = np.array(
        [-l1 * math.sin(q1) - l2 * math.sin(q2), -l1 * math.cos(q1) - l2 * math.cos(q2)]
    )
    return {"x_b1": float(-foot[0]), "x_b2": float(-foot[1]), "q1": q1, "q2": q2}


def _matching() -> dict[str, float]:
    """Modal matching (eq. 18 on the pinned two-segment leg of paper A with the task map
    ``hip``; eq. 17 on the stance of the jumping leg of paper C) to a direction 20 deg and
    15 deg off the mode at the start."""
    from eigengait import robots
    from eigengait.modes import linear_modes, match_mode

    out = {}
    tsl = two_seg.build(gravity=False)
    start = {"q1": -0.6, "q2": 0.5}
    w0 = linear_modes(tsl, start, task="hip", target=(0.0, -1.0)).mode()
    out["eq18"] = match_mode(tsl, _turn(w0, 20.0), start, task="hip").residual
    jl = robots.get("jumping_leg")
    start = jumping_leg_stance_configuration()
    w0 = linear_modes(jl, start, stance="foot", target=(0.0, -1.0)).mode()
    out["eq17"] = match_mode(jl, _turn(w0, -15.0), start, stance="foot").residual
    return out


def _turn(w, degrees: float) -> np.ndarray:
    a = math.radians(degrees)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]) @ w


def _derivatives() -> dict[str, float]:
    """Largest scaled disagreement of closed form, AD and finite differences of the
    eigenvector and eigenvalue derivatives on the zoo legs (configuration and
    parameters)."""
    from eigengait import robots
    from eigengait.modes import mode_derivatives

    cases = [
        (two_seg.build(), {"q1": -0.5, "q2": 0.6}, dict(task="polar"), ["m_l", "k2", "l"]),
        (pantograph.build(case=1), {"q1": -0.3, "q2": 0.4}, {}, ["I1c", "alpha", "m3"]),
        (
            robots.get("jumping_leg"),
            jumping_leg_stance_configuration(),
            dict(stance="foot"),
            ["m_1", "k", "l_2"],
        ),
    ]
    worst = 0.0
    for system, q, kw, names in cases:
        for wrt in ("configuration", names):
            res = [
                mode_derivatives(system, q, wrt=wrt, method=m, **kw)
                for m in ("closed_form", "ad", "fd")
            ]
            for other in res[1:]:
                for a, b in (
                    (res[0].d_eigenvectors, other.d_eigenvectors),
                    (res[0].d_eigenvalues, other.d_eigenvalues),
                ):
                    worst = max(worst, float(np.abs(a - b).max() / max(1.0, np.abs(a).max())))
    return {"max": worst}


def _pslip() -> dict[str, float]:
    """The linear swing mode of the P-SLIP quadruped in double support at its
    equilibrium (Calzolari et al. 2023, section III-C): angle to (1, 0, 0)."""
    from eigengait import robots
    from eigengait.modes import angle_between, linear_modes
    from eigengait.robots import pslip_quadruped

    ref = pslip_quadruped.REFERENCE["swing_eigenvector"]["value"]
    m = linear_modes(robots.get("pslip_quadruped"), target=ref)
    return {"swing": angle_between(m.mode(), ref)}


def _ref(model, key) -> float:
    return float(model.REFERENCE[key]["value"])


_A = f"{EIGENMODES}"
_ROWS: list[tuple[ReferenceValue, Callable[[], dict], str]] = [
    (
        ReferenceValue(
            "two_segment.eq12_eigenvector_angle",
            0.0,
            1e-12,
            "rad",
            f"{_A}, eq. 12 (m_l = 0, k1 = k2)",
        ),
        _two_segment_closed_forms,
        "eq12",
    ),
    (
        ReferenceValue("two_segment.eq13_eigenvalue_rel_error", 0.0, 1e-12, "", f"{_A}, eq. 13"),
        _two_segment_closed_forms,
        "eq13",
    ),
    (
        ReferenceValue("two_segment.eq18_modal_inertia_rel_error", 0.0, 1e-12, "", f"{_A}, eq. 18"),
        _two_segment_closed_forms,
        "eq18",
    ),
    (
        ReferenceValue(
            "two_segment.eq19_modal_elastic_force_rel_error", 0.0, 1e-12, "", f"{_A}, eq. 19"
        ),
        _two_segment_closed_forms,
        "eq19",
    ),
    (
        ReferenceValue(
            "two_segment.matched_m_l",
            _ref(two_seg, "matched_m_l"),
            1e-10,
            "kg",
            f"{_A}, IV-A, zeta_1 = (0, 1), matched from (0.1 kg, k2 = 3)",
        ),
        _two_segment_design,
        "m_l",
    ),
    (
        ReferenceValue(
            "two_segment.matched_k2_over_k1",
            _ref(two_seg, "matched_k2_over_k1"),
            1e-10,
            "",
            f"{_A}, IV-A, zeta_1 = (0, 1)",
        ),
        _two_segment_design,
        "k2_over_k1",
    ),
    (
        ReferenceValue(
            "pantograph.I1c_plus_I3c",
            _ref(pantograph, "I1c_plus_I3c"),
            1e-12,
            "kg m^2",
            f"{_A}, eq. 20 with the V-A parameters, matched from I1c = 5e-4, alpha = 1.6",
        ),
        _pantograph_design,
        "I13",
    ),
    (
        ReferenceValue(
            "pantograph.alpha",
            _ref(pantograph, "alpha_case1"),
            1e-10,
            "",
            f"{_A}, eq. 21, beta = 1",
        ),
        _pantograph_design,
        "alpha",
    ),
    (
        ReferenceValue(
            "pantograph.m3",
            _ref(pantograph, "m3"),
            1e-12,
            "kg",
            f"{_A}, eq. 24 (Remark 3), by step 3 from m3 = 0.3 kg",
        ),
        _pantograph_design,
        "m3",
    ),
    (
        ReferenceValue(
            "pantograph.eq22_eigenvector_angle",
            0.0,
            1e-12,
            "rad",
            f"{_A}, eq. 22 at the matched parameters",
        ),
        _pantograph_design,
        "eq22",
    ),
    (
        ReferenceValue(
            "pantograph.eq23_modal_elastic_force_rel_error", 0.0, 1e-12, "", f"{_A}, eq. 23"
        ),
        _pantograph_design,
        "eq23",
    ),
    (
        ReferenceValue(
            "fig4.case1_max_abs_z1",
            0.0,
            1e-8,
            "rad",
            f"{_A}, V-A and Fig. 4a: z1 = 0 for all time (3.3 s)",
        ),
        _fig4,
        "z1_1",
    ),
    (
        ReferenceValue(
            "fig4.case1_max_abs_z1d",
            0.0,
            1e-8,
            "rad/s",
            f"{_A}, V-A and Fig. 4a: zd1 = 0 for all time",
        ),
        _fig4,
        "z1d_1",
    ),
    (
        ReferenceValue(
            "fig4.case1_straightness", 0.0, 1e-8, "", f"{_A}, Fig. 4a: a straight line in (q1, q2)"
        ),
        _fig4,
        "straight_1",
    ),
    (
        ReferenceValue(
            "fig4.case2_max_abs_z1",
            1e-5,
            0.0,
            "rad",
            f"{_A}, Fig. 4b: fully coupled (at least 1000 x the case-1 bound)",
            "at_least",
        ),
        _fig4,
        "z1_2",
    ),
    (
        ReferenceValue(
            "matching.eq18_residual",
            0.0,
            1e-10,
            "",
            f"{MATCHING}, eq. 18: |w - w_des| at the end (two-segment leg)",
        ),
        _matching,
        "eq18",
    ),
    (
        ReferenceValue(
            "matching.eq17_residual",
            0.0,
            1e-10,
            "",
            f"{MATCHING}, eq. 17: |w - w_des| at the end (jumping-leg stance)",
        ),
        _matching,
        "eq17",
    ),
    (
        ReferenceValue(
            "pslip.swing_eigenvector_angle",
            0.0,
            1e-9,
            "rad",
            "Calzolari et al., RA-L 2023, III-C: swing mode tangent to (1, 0, 0)",
        ),
        _pslip,
        "swing",
    ),
    (
        ReferenceValue(
            "derivatives.max_disagreement",
            0.0,
            1e-7,
            "",
            f"{MATCHING}, Appendix B vs CasADi AD vs finite differences",
        ),
        _derivatives,
        "max",
    ),
]
REFERENCE: dict[str, ReferenceValue] = {ref.name: ref for ref, _, _ in _ROWS}


def reproduce(names: list[str] | None = None) -> list[dict]:
    """Compute our value of each entry (all by default) and compare it with the
    published one; returns one row dict per entry."""
    cache: dict[Callable, dict] = {}
    rows = []
    for ref, fn, key in _ROWS:
        if names is not None and ref.name not in names:
            continue
        if fn not in cache:
            cache[fn] = fn()
        ours = float(cache[fn][key])
        rows.append(
            {
                "name": ref.name,
                "ours": ours,
                "published": ref.published,
                "deviation": abs(ours - ref.published),
                "tolerance": ref.tolerance,
                "compare": ref.compare,
                "unit": ref.unit,
                "source": ref.source,
                "ok": ref.ok(ours),
            }
        )
    return rows


def table(rows: list[dict] | None = None) -> str:
    """The rows of :func:`reproduce` as a Markdown table."""
    rows = reproduce() if rows is None else rows
    lines = [
        "| quantity | ours | published | deviation | tolerance | ok |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        tol = f">= {r['published']:.3g}" if r["compare"] == "at_least" else f"{r['tolerance']:.0e}"
        unit = f" [{r['unit']}]" if r["unit"] else ""
        lines.append(
            f"| {r['name']}{unit} | {r['ours']:.10g} | {r['published']:.10g} | "
            f"{r['deviation']:.2e} | {tol} | {'yes' if r['ok'] else 'NO'} |"
        )
    return "\n".join(lines)

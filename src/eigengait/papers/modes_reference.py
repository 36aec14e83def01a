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
    """One published value and how closely we reproduce it: ``published`` is the number
    compared with (the closed form's value, ``0`` for a deviation from it), ``printed``
    what the paper prints (the formula, statement or number: the ledger's published
    column), ``kind``, ``claim`` and ``place`` as in :func:`eigengait.papers.ledger.row`."""

    name: str
    published: float
    tolerance: float
    unit: str
    source: str
    compare: str = "abs"
    kind: str = "published-formula"
    printed: str = ""
    claim: str = ""
    place: str = ""
    tolerance_reason: str = ""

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
_IVA = "Sect. IV-A"
_VA = "Sect. V-A, Fig. 4"
# the paper's closed forms, as printed (the ledger's published column of a formula row)
_EQ12 = "W = [[-1, 1], [1, 1]] (eq. 12)"
_MATCHED = (
    "Choosing as design parameters the mass of the legs m_l and the ratio of stiffness k_2/k_1, "
    "i. e., zeta_1 = (m_l, k_2/k_1), it is found that ideal matching is achieved if m_l = 0 and "
    "k_2 = k_1, i. e., zeta_1 = (0, 1)."
)
_CASE1 = (
    "In case #1, the motion of the joints q_1 vs. q_2 evolves perfectly along a straight line "
    "corresponding to the radial mode ... while z_1 and zd_1 are always zero."
)
_NUM = "numerical: the closed form holds identically; the tolerance is round-off"
_ROWS: list[tuple[ReferenceValue, Callable[[], dict], str]] = [
    (
        ReferenceValue(
            "two_segment.eq12_eigenvector_angle",
            0.0,
            1e-12,
            "rad",
            f"{_A}, eq. 12 (m_l = 0, k1 = k2)",
            kind="published-formula",
            printed=_EQ12,
            claim="Substituting these design parameters in (9) and (10), and using the result to "
            "solve the original eigenvalue problem (5) reveals that the eigenvectors W = "
            "[-1 1; 1 1] (12)",
            place=f"eq. 12, {_IVA}",
        ),
        _two_segment_closed_forms,
        "eq12",
    ),
    (
        ReferenceValue(
            "two_segment.eq13_eigenvalue_rel_error",
            0.0,
            1e-12,
            "",
            f"{_A}, eq. 13",
            kind="published-formula",
            printed="lambda_1/2 = k_1 / (m_t l^2 (1 -+ cos(q_2 - q_1))) (eq. 13)",
            claim="lambda_1/2 = k_1 / (m_t l^2 (1 -+ cos(q_2 - q_1))) (13)",
            place=f"eq. 13, {_IVA}",
        ),
        _two_segment_closed_forms,
        "eq13",
    ),
    (
        ReferenceValue(
            "two_segment.eq18_modal_inertia_rel_error",
            0.0,
            1e-12,
            "",
            f"{_A}, eq. 18",
            kind="published-formula",
            printed="M(z) = diag(1 - cos 2 z_1, 1 + cos 2 z_1) 2 m_t l^2 (eq. 18)",
            claim="Herein it can be directly seen that the modal inertia as well as the "
            "elasticity are decoupled.",
            place=f"eq. 18, {_IVA}, Remark 2",
        ),
        _two_segment_closed_forms,
        "eq18",
    ),
    (
        ReferenceValue(
            "two_segment.eq19_modal_elastic_force_rel_error",
            0.0,
            1e-12,
            "",
            f"{_A}, eq. 19",
            kind="published-formula",
            printed="dU_e/dz = 2 k_1 z (eq. 19)",
            claim="(18), (19) reveal that the modal elastic and inertial force are aligned with "
            "any displacement along the same mode.",
            place=f"eq. 19, {_IVA}",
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
            kind="published-number",
            printed="0",
            claim=_MATCHED,
            place=_IVA,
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
            kind="published-number",
            printed="1",
            claim=_MATCHED,
            place=_IVA,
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
            kind="published-formula",
            printed="I_1c + I_3c = (3 m_1 + m_2)/4 l_1^2 + (2 m_1 + m_2)/2 l_1 l_3 - "
            "(3 m_2 + m_3)/4 l_3^2 + I_2c (eq. 20), at the V-A parameters",
            claim="From inspection ... (20) ... (21) leads to globally matching, constant "
            "eigenvectors.",
            place="eq. 20, Sect. IV-B1, parameters of Sect. V-A",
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
            kind="published-formula",
            printed="alpha = beta / (2 - beta) (eq. 21), beta = 1",
            claim="alpha = beta / (2 - beta) (21) leads to globally matching, constant "
            "eigenvectors.",
            place="eq. 21, Sect. IV-B1",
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
            kind="published-formula",
            printed="m_3 = (m_1 l_1 + m_2 (l_1 - l_3)) / l_3 (eq. 24), at the V-A parameters",
            claim="the parameter family m_3 = (m_1 l_1 + m_2 (l_1 - l_3))/l_3 (24) leads to the "
            "unidirectional invariance property of modal gravity",
            place="eq. 24, Remark 3",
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
            kind="published-formula",
            printed="W = [[1, beta/(beta - 2)], [1, 1]] (eq. 22)",
            claim="it can be seen that also the eigenvectors W = [1 beta/(beta-2); 1 1] (22) of "
            "the globally matched three-segment leg dynamics are constant.",
            place="eq. 22, Sect. IV-B1",
        ),
        _pantograph_design,
        "eq22",
    ),
    (
        ReferenceValue(
            "pantograph.eq23_modal_elastic_force_rel_error",
            0.0,
            1e-12,
            "",
            f"{_A}, eq. 23",
            kind="published-formula",
            printed="dU_e/dz = (2 k_lin z_1 / (2 - beta), 2 beta k_lin z_2 / (2 - beta)^2) "
            "(eq. 23)",
            claim="the generalized elastic force expressed in these modal coordinates (16) ... "
            "(23)",
            place="eq. 23, Sect. IV-B1",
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
            kind="published-statement",
            printed="z_1 and zd_1 are always zero (case #1)",
            claim=_CASE1,
            place=_VA,
            tolerance_reason="integrator tolerance (rtol 1e-10) over 3.3 s of simulation",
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
            kind="published-statement",
            printed="z_1 and zd_1 are always zero (case #1)",
            claim=_CASE1,
            place=_VA,
            tolerance_reason="integrator tolerance (rtol 1e-10) over 3.3 s of simulation",
        ),
        _fig4,
        "z1d_1",
    ),
    (
        ReferenceValue(
            "fig4.case1_straightness",
            0.0,
            1e-8,
            "",
            f"{_A}, Fig. 4a: a straight line in (q1, q2)",
            kind="published-statement",
            printed="evolves perfectly along a straight line (case #1)",
            claim=_CASE1,
            place=_VA,
            tolerance_reason="integrator tolerance (rtol 1e-10) over 3.3 s of simulation",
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
            f"{_A}, Fig. 4b: fully coupled (bound ours: 1000 x the case-1 bound)",
            "at_least",
            kind="published-statement",
            printed="a fully coupled motion of the joints q_1 vs. q_2 results (case #2)",
            claim="For the case #2, where the elastic parameter alpha violates the condition "
            "(21) ..., a fully coupled motion of the joints q_1 vs. q_2 results (see, Fig. 4(b)).",
            place="Sect. V-A, Fig. 4b",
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
            kind="published-formula",
            printed="w = w_des (Sect. IV-B), by the recursion below eq. 18",
            claim="The process of finding a joint configuration q_j such that w = w_des is what "
            "we call modal matching.",
            place="modal matching paper, Sect. IV-B and eq. 18",
            tolerance_reason=_NUM,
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
            kind="published-formula",
            printed="w = w_des (Sect. IV-B), by the recursion eq. 17",
            claim="the recursion (14) converges to a z_inf which minimizes the error "
            "w_des - w; ... the mode matching algorithm ... (17)",
            place="modal matching paper, Sect. IV-C, eq. 17",
            tolerance_reason=_NUM,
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
            kind="published-number",
            printed="v = [1, 0, 0]^T",
            claim="At the equilibrium configuration, this manifold is tangent to the "
            "eigenvector v = [1, 0, 0]^T.",
            place="Calzolari et al. 2023, Sect. III-C",
            tolerance_reason=_NUM,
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
            kind="published-formula",
            printed="dlambda/dz_i and dw/dz_i of eqs. 25-26 (Appendix B)",
            claim="the closed-form differentiation of the eigenvector w w.r.t. the variables z "
            "... can be achieved using the procedure given in the Appendix B.",
            place="modal matching paper, Remark 1, Appendix B, eqs. 24-26",
            tolerance_reason="the finite differences of the check: truncation error about 1e-8",
        ),
        _derivatives,
        "max",
    ),
]
REFERENCE: dict[str, ReferenceValue] = {ref.name: ref for ref, _, _ in _ROWS}


def ledger_row(ref: ReferenceValue, ours: float, *, quantity: str | None = None, note: str = ""):
    """The ledger row (:func:`eigengait.papers.ledger.row`) of ``ref`` with our value."""
    from eigengait.papers.ledger import row

    return row(
        quantity or ref.name,
        ours,
        ref.printed,
        kind=ref.kind,
        claim=ref.claim,
        place=ref.place,
        target=ref.published,
        tolerance=None if ref.compare == "at_least" else ref.tolerance,
        tolerance_reason=ref.tolerance_reason,
        compare="at_least" if ref.compare == "at_least" else "abs",
        unit=ref.unit,
        source=ref.source,
        note=note,
    )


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

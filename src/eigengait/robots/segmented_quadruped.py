"""Planar quadruped with segmented legs: the full robot of the trotting paper, Section VI.

Calzolari, Della Santina, Giordano, Albu-Schaeffer (RA-L 2023), Section VI, Table II and
Fig. 9: a trunk (1.25 kg, 7e-3 kg m^2) with a shoulder link rigidly fixed at each of the
four hips (0.636 kg, 1.5e-3 kg m^2) at the shoulder distance ``a = 16.5 cm`` fore and aft
of the trunk centre, and four legs of a thigh (0.124 kg, 5e-4) and a shank (0.060 kg,
1e-4), links of length ``l = 12 cm``. In the sagittal plane the left and right legs of a
pair overlap. Coordinates ``(x, z, phi)`` of the trunk centre and pitch, and per leg
``hl, hr, fl, fr`` (hind/front, left/right) a hip angle ``q_<leg>_h`` (from the trunk's
downward normal) and a knee angle ``q_<leg>_k`` (thigh to shank): ``nq = 11``.

The springs (Section VI-A): the reduced model's potential, eq. (10), with Table I's
``k_alpha = 10 Nm/rad``, ``k_r = 650 N/m``, ``r_0 = 21 cm``, written in the joint angles
through each leg's polar coordinates relative to its shoulder,
``alpha = q_h + q_k/2`` and ``r = 2 l cos(q_k/2)``, and then approximated by a polynomial
in ``q`` "of 5th to 7th degree" as the paper says: the radial part ``(r(q_k) - r_0)^2`` by a
least-squares polynomial of degree :data:`DEGREE` in ``q_k`` over ``|q_k| <= 2.2 rad``
(:func:`radial_fit`; the torsional part is exactly quadratic). Viscous joint friction
0.025 N m s/rad on every joint; joint torques ``tau_<leg>_<h|k>`` are inputs.

The model has one mode, ``flight`` (no contact): the ground is MuJoCo's
(:func:`eigengait.sim.mujoco_export.export_mujoco` with the paper's contact ``k_p = 1e6``,
``k_d = 10``, ``mu = 1`` and 1 cm feet).

ASSUMPTIONS (the paper is silent):

* link centres of mass at mid-length, shoulder links' at the hip;
* ``alpha`` measured from the trunk's normal (a joint-space potential cannot see the
  ground's vertical); it equals the paper's ground-referenced angle at ``phi = 0``;
* the hind knees bend one way and the front knees the other, as the signs of the paper's
  ``q_fix = [+1.2, -1.4, -1.0, +1.6]`` (hind hip, hind knee, front hip, front knee) say.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from eigengait.model.builder import HybridSystemBuilder
from eigengait.model.hybrid import HybridSystem
from eigengait.model.mechanics import Mechanics
from eigengait.model.multibody import PlanarMultibody

CITATION = (
    "R. Calzolari, C. Della Santina, A. M. Giordano, A. Albu-Schaeffer, Embedding "
    "nonlinear modes for trotting and pronking in quadrupeds, IEEE RA-L 2023, Section VI"
)
_T2 = "Calzolari et al. 2023, Table II"
REFERENCE = {
    "m_trunk": {"value": 1.25, "unit": "kg", "source": _T2, "tolerance": 0.0},
    "I_trunk": {"value": 7e-3, "unit": "kg m^2", "source": _T2, "tolerance": 0.0},
    "m_shoulder": {"value": 0.636, "unit": "kg", "source": _T2, "tolerance": 0.0},
    "I_shoulder": {"value": 1.5e-3, "unit": "kg m^2", "source": _T2, "tolerance": 0.0},
    "m_thigh": {"value": 0.124, "unit": "kg", "source": _T2, "tolerance": 0.0},
    "I_thigh": {"value": 5e-4, "unit": "kg m^2", "source": _T2, "tolerance": 0.0},
    "m_shank": {"value": 0.060, "unit": "kg", "source": _T2, "tolerance": 0.0},
    "I_shank": {"value": 1e-4, "unit": "kg m^2", "source": _T2, "tolerance": 0.0},
    "a": {"value": 0.165, "unit": "m", "source": _T2, "tolerance": 0.0},
    "l": {"value": 0.12, "unit": "m", "source": _T2, "tolerance": 0.0},
}
OPTIONS: dict = {}
LEGS = ("hl", "hr", "fl", "fr")
DRAWING = [[f"shoulder_{g}", f"knee_{g}", f"foot_{g}"] for g in LEGS] + [
    ["shoulder_hl", "shoulder_fl"]
]
DEGREE = 6  # "5th to 7th degree polynomials" (Section VI-A)
K_ALPHA, K_R, R0 = 10.0, 650.0, 0.21  # Table I
FRICTION = 0.025  # N m s/rad, Section VI
#: The paper's retraction configuration (hind hip, hind knee, front hip, front knee) [rad]
Q_FIX = (1.2, -1.4, -1.0, 1.6)
_KNEE_SIGN = {"hl": -1.0, "hr": -1.0, "fl": 1.0, "fr": 1.0}
_REST_KNEE = 2 * np.arccos(R0 / 0.24)
SCENARIOS = {
    # dropped from the paper's start height z = 0.25 m at rest, legs at the springs' rest
    "drop": dict(
        init={"z": 0.25, **{f"q_{g}_k": _KNEE_SIGN[g] * _REST_KNEE for g in LEGS}},
        params={},
        inputs={},
        mode="flight",
        t_final=0.1,
        conservative=False,
        min_events=0,
        # inertias as small as 1e-4: finite differences perturb parameters relatively
        fd_param_floor=1e-7,
    ),
}


@functools.cache
def radial_fit(l: float = 0.12, r0: float = R0, degree: int = DEGREE) -> np.ndarray:
    """Coefficients (lowest first) of the least-squares polynomial in ``q_k`` of
    ``(2 l cos(q_k/2) - r0)^2`` over ``|q_k| <= 2.2 rad`` (Section VI-A)."""
    qk = np.linspace(-2.2, 2.2, 401)
    return np.polynomial.polynomial.polyfit(qk, (2 * l * np.cos(qk / 2) - r0) ** 2, degree)


def build() -> HybridSystem:
    b = HybridSystemBuilder("segmented_quadruped", description=__doc__, citation=CITATION)
    names = ["x", "z", "phi"] + [f"q_{g}_{j}" for g in LEGS for j in "hk"]
    q = ca.vertcat(*b.states(names, defaults=[0.0, 0.25, 0.0] + [0.0] * 8))
    qd = ca.vertcat(*b.states([n + "d" for n in names]))
    ref = {k: v["value"] for k, v in REFERENCE.items()}
    par = {k: b.parameter(k, v, unit=REFERENCE[k]["unit"]) for k, v in ref.items()}
    g = b.parameter("g", 9.81, unit="m/s^2")
    tau = ca.vertcat(*(b.input(f"tau_{leg}_{j}", unit="N m") for leg in LEGS for j in "hk"))
    mb = PlanarMultibody(q, qd, gravity=g)
    trunk = mb.floating_base(x=q[0], z=q[1], pitch=q[2])
    mb.add_body("trunk", trunk, mass=par["m_trunk"], inertia=par["I_trunk"])
    coef = radial_fit(ref["l"])
    U = 0
    for i, leg in enumerate(LEGS):
        qh, qk = q[3 + 2 * i], q[4 + 2 * i]
        side = -1.0 if leg[0] == "h" else 1.0
        shoulder = trunk.translate((side * par["a"], 0.0))
        mb.add_body(f"shoulder_{leg}", shoulder, mass=par["m_shoulder"], inertia=par["I_shoulder"])
        thigh = shoulder.revolute(qh - np.pi / 2)  # q_h = 0: thigh along the trunk's -normal
        mb.add_body(
            f"thigh_{leg}",
            thigh,
            mass=par["m_thigh"],
            com=(par["l"] / 2, 0.0),
            inertia=par["I_thigh"],
        )
        knee = thigh.translate((par["l"], 0.0))
        shank = knee.revolute(qk)
        mb.add_body(
            f"shank_{leg}",
            shank,
            mass=par["m_shank"],
            com=(par["l"] / 2, 0.0),
            inertia=par["I_shank"],
        )
        mb.add_point(f"shoulder_{leg}", shoulder)
        mb.add_point(f"knee_{leg}", knee)
        mb.add_point(f"foot_{leg}", shank, (par["l"], 0.0))
        alpha = qh + qk / 2
        U += 0.5 * K_ALPHA * alpha**2 + 0.5 * K_R * sum(c * qk**n for n, c in enumerate(coef))
    M = mb.mass_matrix()
    h = mb.bias(U)
    joints_qd = qd[3:]
    Q = ca.vertcat(ca.SX.zeros(3), tau - FRICTION * joints_qd)
    b.mode("flight", flow=[qd, ca.solve(M, Q - h)])
    b.mechanics(
        Mechanics(q, qd, M, U, mb.gravity_potential(), points=dict(mb.points), multibody=mb)
    )
    b.output("energy", mb.kinetic_energy() + mb.gravity_potential() + U)
    b.output("spring_potential", U)
    return b.build()

"""Vertical hip oscillation on a knee with an extensor and a flexor muscle (Giesl and
Wagner, Fast Motions in Biomechanics and Robotics 2006, Sect. 1.2, eq. 11, and Sect. 3.6).

The foot is fixed, the body mass is in the hip, which moves on a vertical line at height
``x`` [m] with velocity ``v``. Eq. 11, as printed::

    x' = v
    v' = E_ext(t) H_ext(h_ext(x) v) h_ext(x) + E_flex(t) f_iso h_flex(x) - m g

with the effective moment arms ``h_ext = a_ext + c_ext / (b_ext - x)``, ``h_flex =
-a_flex - c_flex / (b_flex - x)`` and the extensor's Hill function ``H_ext(u) = tanh(-(5.6
+ 4.5 tanh(-u - 0.4)) u) f_iso (0.25 tanh(10 u) + 0.75) + f_iso``. The flexor activation is
``E_flex(t) = -d1 sin(t + d2 cos t) + d3`` (Sect. 3.6) and the extensor activation is eq.
24, chosen so that ``x~(t) = x0 + dx sin t`` is a solution (period ``2 pi``). With ``d1 =
dx = 0`` the activations are constant and ``(x0, 0)`` is a stationary point (the standing
posture): the autonomous case of Sect. 2.

Parameters printed in Sect. 1.2 and 3.6: ``a_ext = 0.08``, ``b_ext = 0.88``, ``c_ext =
0.035``, ``a_flex = 0.01``, ``b_flex = 0.87``, ``c_flex = 0.04``, ``f_iso = 21012``, ``x0 =
0.77``, ``dx = 0.07``; example (i) ``d1 = 0.35, d2 = 0, d3 = 0.6`` (the default), example
(ii) ``d1 = 0.3, d2 = 1.2, d3 = 0.6``. NOT PRINTED: the mass ``m``. ASSUMPTION: ``m = 80
kg`` and ``g = 9.81``; eq. 11 is taken literally (no division by ``m``; eq. 24 is
consistent with that reading). Units follow the chapter (it gives none for eq. 11).
"""

from __future__ import annotations

import casadi as ca

from eigengait.model.builder import HybridSystemBuilder
from eigengait.model.hybrid import HybridSystem

CITATION = (
    "P. Giesl, H. Wagner: On the Determination of the Basin of Attraction for Stationary "
    "and Periodic Movements, Fast Motions in Biomechanics and Robotics (LNCIS 340, 2006), "
    "Sect. 1.2 and 3.6"
)
#: Table 1 of the chapter: the largest real part of the Floquet exponents.
REFERENCE = {
    "floquet_uniform": {"value": "-3.43", "source": "Table 1, example (i), column B"},
    "floquet_nonuniform": {"value": "-1.60", "source": "Table 1, example (ii), column B"},
    "borg_uniform": {"value": "-0.95", "source": "Table 1, example (i), column A"},
    "borg_nonuniform": {"value": "-0.12", "source": "Table 1, example (ii), column A"},
}
EXAMPLES = {
    "uniform": {"d1": 0.35, "d2": 0.0, "d3": 0.6},
    "nonuniform": {"d1": 0.3, "d2": 1.2, "d3": 0.6},
    "standing": {"d1": 0.0, "d2": 0.0, "d3": 0.6, "dx": 0.0},
}
OPTIONS: dict = {}
SCENARIOS = {
    # the periodic movement of example (i) from its own initial point
    # (0.5 s: the fast eigenvalue, about -8000 /s, makes explicit reference runs long)
    "uniform": dict(init={"x": 0.77, "v": 0.07}, t_final=0.5, method="rosenbrock"),
}


def hill_extensor(u, f_iso):
    """The extensor's Hill function ``H_ext(u)`` of Sect. 1.2 (``u``: contraction speed)."""
    return (
        ca.tanh(-(5.6 + 4.5 * ca.tanh(-u - 0.4)) * u) * f_iso * (0.25 * ca.tanh(10 * u) + 0.75)
        + f_iso
    )


DRAWING = [["foot", "hip"]]


def build() -> HybridSystem:
    """Build the knee model (module docstring)."""
    b = HybridSystemBuilder(
        "knee_muscle", citation=CITATION, description=(__doc__ or "").strip().splitlines()[0]
    )
    x, v = b.states("x v", defaults=(0.77, 0.07), units=("m", "m/s"))
    t = b.t
    m = b.parameter("m", 80.0, unit="kg", doc="body mass (ASSUMPTION: not printed)")
    g = b.parameter("g", 9.81, unit="m/s^2", doc="gravity")
    a_e = b.parameter("a_ext", 0.08, doc="extensor moment arm constant (Sect. 1.2)")
    b_e = b.parameter("b_ext", 0.88, unit="m", doc="extensor moment arm pole (Sect. 1.2)")
    c_e = b.parameter("c_ext", 0.035, doc="extensor moment arm constant (Sect. 1.2)")
    a_f = b.parameter("a_flex", 0.01, doc="flexor moment arm constant (Sect. 1.2)")
    b_f = b.parameter("b_flex", 0.87, unit="m", doc="flexor moment arm pole (Sect. 1.2)")
    c_f = b.parameter("c_flex", 0.04, doc="flexor moment arm constant (Sect. 1.2)")
    f_iso = b.parameter("f_iso", 21012.0, doc="isometric force of both muscles (Sect. 1.2)")
    x0 = b.parameter("x0", 0.77, unit="m", doc="mean hip height (Sect. 3.6)")
    dx = b.parameter("dx", 0.07, unit="m", doc="amplitude of the hip movement (Sect. 3.6)")
    d1 = b.parameter("d1", 0.35, doc="flexor activation amplitude (Sect. 3.6)")
    d2 = b.parameter("d2", 0.0, doc="flexor activation phase modulation (Sect. 3.6)")
    d3 = b.parameter("d3", 0.6, doc="flexor activation mean (Sect. 3.6)")

    def h_ext(z):
        return a_e + c_e / (b_e - z)

    def h_flex(z):
        return -a_f - c_f / (b_f - z)

    e_flex = -d1 * ca.sin(t + d2 * ca.cos(t)) + d3
    xt, vt, at = x0 + dx * ca.sin(t), dx * ca.cos(t), -dx * ca.sin(t)
    e_ext = (m * g + at - e_flex * f_iso * h_flex(xt)) / (
        hill_extensor(h_ext(xt) * vt, f_iso) * h_ext(xt)
    )  # eq. 24
    acc = e_ext * hill_extensor(h_ext(x) * v, f_iso) * h_ext(x) + e_flex * f_iso * h_flex(x)
    b.mode("stance", flow=[v, acc - m * g])
    b.output("E_ext", e_ext)
    b.output("E_flex", e_flex)
    b.output("x_ref", xt)
    # drawing: the foot on the ground and the hip at height x (the knee model's line)
    b.output("foot_x", 0 * x)
    b.output("foot_z", 0 * x)
    b.output("hip_x", 0 * x)
    b.output("hip_z", x)
    return b.build(initial_mode="stance")


__all__ = ["CITATION", "EXAMPLES", "OPTIONS", "REFERENCE", "SCENARIOS", "build", "hill_extensor"]

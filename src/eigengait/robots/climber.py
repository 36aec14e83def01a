"""One-degree-of-freedom vertical climber with a geared DC motor and optional springs
(Clark and Koditschek, "A Spring Assisted One Degree of Freedom Climbing Model", Fast
Motions in Biomechanics and Robotics 2006, Sect. 2-3, eqs. 1-6).

The body (point mass ``m``) climbs on the stance tripod's ``p`` motors, each driving the
foot through a gear ``G`` along a stroke of ``X_F = 2 R``; stance runs from ``x = 0`` to
the ``stance_end`` event at ``x = X_F``. The motor force is the torque-speed line capped at
the continuous limit (eq. 2), summed over the ``p`` motors (eq. 6 counts them)::

    m x'' = p min((G^2 x' - G x'_nl) / (-k_e), G F_max) + S(x) - m g       (eqs. 3, 5)

with ``F_max = tau_max / R``, ``x'_nl = R omega_nl``, ``k_e = R^2 k_m``, ``k_m = omega_nl /
tau_stall`` (the slope of the speed-torque line). The spring term ``S`` (build option
``spring``): ``"none"``; ``"body"`` (eq. 5, rest length at the middle of stance: ``k (R -
x)``); ``"leg"`` (loaded at touchdown, unloaded at the end of stance: ``k (X_F - x)``);
``"softening"`` (the leg spring with ``F = k sqrt(X_F - x)``); ``"body+softening"`` (both,
``k`` and ``k2``). A ``fall`` event ends the run when the body drops below ``x = -R``.

Parameters from the chapter's Table 2 (RiSE): ``tau_stall = 0.0288 Nm``, ``tau_max =
0.00498 Nm``, ``omega_nl = 13900 rpm``, ``R = 0.0762 m``, ``G = 126``, ``p = 6``, ``m = 3
kg``. ASSUMPTIONS: ``g = 9.81``; ``k_m`` from the stall torque and the no-load speed (the
straight speed-torque line of Fig. 2).
"""

from __future__ import annotations

import math

import casadi as ca

from eigengait.errors import ModelError
from eigengait.model.builder import HybridSystemBuilder
from eigengait.model.hybrid import HybridSystem

CITATION = (
    "J. E. Clark, D. E. Koditschek: A Spring Assisted One Degree of Freedom Climbing "
    "Model, Fast Motions in Biomechanics and Robotics (LNCIS 340, 2006), Sect. 2-3"
)
#: Table 1 of the chapter: maximum stride frequency [Hz] and velocity [m/s] per case.
REFERENCE = {
    "A trajectory refinement": {"frequency": "3.05", "velocity": "0.46"},
    "B body momentum": {"frequency": "3.66", "velocity": "0.55"},
    "C body spring": {"frequency": "3.55", "velocity": "0.53"},
    "D foot spring linear": {"frequency": "4.15", "velocity": "0.62"},
    "E foot spring softening": {"frequency": "5.59", "velocity": "0.84"},
    "F body + foot springs": {"frequency": "5.78", "velocity": "0.87"},
    "G combination": {"frequency": "8.85", "velocity": "1.33"},
}
SPRINGS = ("none", "body", "leg", "softening", "body+softening")
OPTIONS = {"spring": SPRINGS}
# Heavier than RiSE so that the motor stays on its torque limit for the whole stance: the
# min() of eq. 2 is a kink in the flow that the zoo's sensitivity check (exact against
# central differences to 1e-6) cannot pass through (errors of about 5e-6 at the kink)
SCENARIOS = {
    "stance": dict(
        init={"x": 0.0, "xd": 0.0},
        params={"m": 4.5},
        until="stance_end",
        t_max=2.0,
        fd_param_floor=1e-7,
        fd_step=1e-6,
    ),
    "leg_spring": dict(
        options={"spring": "leg"},
        init={"x": 0.0, "xd": 0.0},
        params={"k": 100.0, "m": 5.5},
        until="stance_end",
        t_max=2.0,
        fd_param_floor=1e-7,
        fd_step=1e-6,
    ),
}
RPM = 2 * math.pi / 60


DRAWING = [["wall", "body"]]


def build(spring: str = "none") -> HybridSystem:
    """Build the climber's stance phase with the spring law ``spring`` (module
    docstring)."""
    if spring not in SPRINGS:
        raise ModelError(f"climber: spring must be one of {', '.join(SPRINGS)}, got {spring!r}")
    b = HybridSystemBuilder(
        "climber", citation=CITATION, description=(__doc__ or "").strip().splitlines()[0]
    )
    x, xd = b.states("x xd", defaults=(0.0, 0.0), units=("m", "m/s"))
    m = b.parameter("m", 3.0, unit="kg", doc="robot mass (Table 2)")
    g = b.parameter("g", 9.81, unit="m/s^2", doc="gravity")
    R = b.parameter("R", 0.0762, unit="m", doc="radius of the foot trajectory (Table 2)")
    G = b.parameter("G", 126.0, doc="gear ratio (Table 2: base 126)")
    p = b.parameter("p", 6.0, doc="motors per tripod (Table 2)")
    t_stall = b.parameter("tau_stall", 0.0288, unit="N m", doc="stall torque (Table 2)")
    t_max = b.parameter("tau_max", 0.00498, unit="N m", doc="continuous torque (Table 2)")
    w_nl = b.parameter("omega_nl", 13900 * RPM, unit="rad/s", doc="no-load speed (Table 2)")
    k = b.parameter("k", 0.0, unit="N/m", doc="spring constant (softening: N/m^0.5)")
    k2 = b.parameter("k2", 0.0, unit="N/m^0.5", doc="softening leg spring with the body one")
    f_max, xd_nl = t_max / R, R * w_nl
    k_e = R**2 * w_nl / t_stall
    motor = p * ca.fmin((G**2 * xd - G * xd_nl) / (-k_e), G * f_max)  # eq. 2 per motor
    stroke = 2 * R
    # sqrt(d) regularised as sqrt(d + 1e-10) - 1e-5 (a force error below k 1e-5): the
    # infinite slope at d = 0 (the end of the stroke, where the event is located) breaks
    # the integrator's derivatives
    rest = ca.fmax(stroke - x, 0)
    root = ca.sqrt(rest + 1e-10) - 1e-5
    spring_force = {
        "none": ca.SX(0),
        "body": k * (R - x),
        "leg": k * (stroke - x),
        "softening": k * root,
        "body+softening": k * (R - x) + k2 * root,
    }[spring]
    b.mode("stance", flow=[xd, (motor + spring_force - m * g) / m])
    b.transition("stance_end", "stance", None, guard=x - stroke, direction="rising")
    b.transition("fall", "stance", None, guard=x + R, direction="falling")
    b.output("motor_force", motor)
    b.output("spring_force", spring_force)
    # drawing: the body climbing the wall (x up), beside the wall line at 0
    b.output("wall_x", 0 * x - 0.05)
    b.output("wall_z", x)
    b.output("body_x", 0 * x)
    b.output("body_z", x)
    return b.build(initial_mode="stance")


__all__ = ["CITATION", "OPTIONS", "REFERENCE", "SCENARIOS", "SPRINGS", "build"]

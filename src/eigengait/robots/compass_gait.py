"""Compass-gait walker on a shallow slope with a prescribed swing leg (swing-leg retraction).

The walker of Wisse, Atkeson and Kloimwieder's chapter: a point hip mass (1 kg) on
massless legs of length 1 m, gravity 1 m/s^2, slope ``gamma``. The stance leg angle
``theta`` (from the slope normal) obeys ``thetadd = sin(theta - gamma)``. The swing leg
angle ``phi`` (between the legs) is prescribed: a straight line in the time ``tau`` since
the last heel strike through ``(T_lc, phi_lc)`` with slope ``phid`` (``phid < 0`` is
swing-leg retraction), ``phi(tau) = phi_lc + phid (tau - T_lc)``. Heel strike happens when
``phi = -2 theta`` with the foot moving down (the guard ``phi + 2 theta`` falls through
zero); the impact gives ``thetad+ = thetad- cos(phi)``, then the legs swap, so ``theta``
changes sign, and the clock restarts.

States ``theta, thetad`` and the clock ``tau``; event ``heelstrike``. Energy
``thetad^2/2 + cos(theta - gamma)`` (unit mass, length and gravity) is conserved within a
step and lost at heel strike.

Nominal (passive "long period") gait of the chapter: ``theta = 0.1534 rad``,
``thetad = -0.1561 rad/s`` at the start of a step, ``phi = 0.3068 rad``, step time
3.853 s. ``(T_lc, phi_lc)`` default to the nominal gait *as computed* from the model:
``phi_lc = 0.3068 = 2 x 0.1534`` and ``T_lc =`` :data:`NOMINAL_STEP_TIME` ``= 3.8550425 s``,
the step time of the fixed point that starts at ``theta = phi_lc / 2`` (it does not depend
on ``phid``: with ``phi(T_lc) = phi_lc`` heel strike happens at ``T_lc`` for every swing
speed, so retraction leaves the nominal gait unchanged, as the chapter uses it). The
chapter's rounded 3.853 s would put heel strike 2 ms off the line's reference point and
move the gait with ``phid``. The difference 3.8550 - 3.853 is within the rounding of the
printed ``theta = 0.1534`` (``dT/dtheta0 = 232 s/rad``, so +-5e-5 rad is +-0.012 s).
"""

from __future__ import annotations

import casadi as ca

from eigengait.model.builder import HybridSystemBuilder
from eigengait.model.hybrid import HybridSystem

CITATION = (
    "M. Wisse, C. G. Atkeson, D. K. Kloimwieder, Dynamic stability of a simple "
    "biped walking system with swing leg retraction, in M. Diehl, K. Mombaur "
    "(eds.), Fast Motions in Biomechanics and Robotics, Springer 2006"
)
REFERENCE = {
    "nominal_theta0": {
        "value": 0.1534,
        "unit": "rad",
        "source": "chapter, nominal gait",
        "tolerance": 5e-4,
    },
    "nominal_thetad0": {
        "value": -0.1561,
        "unit": "rad/s",
        "source": "chapter, nominal gait",
        "tolerance": 5e-4,
    },
    "nominal_step_time": {
        "value": 3.853,
        "unit": "s",
        "source": "chapter, nominal gait",
        "tolerance": 5e-3,
    },
}
#: Step time of the computed nominal gait (module docstring; re-derived by
#: :func:`eigengait.papers.book.compass_gait.nominal_gait` and checked in the tests).
NOMINAL_STEP_TIME = 3.855042519228
OPTIONS: dict = {}
DRAWING = [["stance_foot", "hip", "swing_foot"]]
SCENARIOS = {
    "step": dict(
        init={"theta": 0.1534, "thetad": -0.1561},
        until="heelstrike",
        t_max=10.0,
        min_events=1,
        conservative=False,
    ),
    "three_steps": dict(
        init={"theta": 0.1534, "thetad": -0.1561}, t_final=11.0, min_events=2, conservative=False
    ),
}


def build() -> HybridSystem:
    b = HybridSystemBuilder("compass_gait", description=__doc__.splitlines()[0], citation=CITATION)
    theta, thetad, tau = b.states(
        "theta thetad tau", defaults=(0.1534, -0.1561, 0.0), units=("rad", "rad/s", "s")
    )
    gamma = b.parameter("gamma", 0.004, unit="rad", doc="slope angle")
    phid = b.parameter(
        "phid", 0.0, unit="rad/s", doc="swing-leg angular velocity (negative: retraction)"
    )
    T_lc = b.parameter(
        "T_lc", NOMINAL_STEP_TIME, unit="s", doc="time of the line's reference point"
    )
    phi_lc = b.parameter("phi_lc", 0.3068, unit="rad", doc="swing angle at T_lc")
    phi = phi_lc + phid * (tau - T_lc)
    b.mode("step", flow=[thetad, ca.sin(theta - gamma), 1])
    b.transition(
        "heelstrike",
        "step",
        "step",
        guard=phi + 2 * theta,
        direction="falling",
        reset={"theta": -theta, "thetad": thetad * ca.cos(phi), "tau": 0},
    )
    b.output("energy", 0.5 * thetad**2 + ca.cos(theta - gamma))
    b.output("phi", phi)
    # drawing in slope coordinates, stance foot at the origin
    b.output("stance_foot_x", ca.SX(0))
    b.output("stance_foot_z", ca.SX(0))
    b.output("hip_x", -ca.sin(theta))
    b.output("hip_z", ca.cos(theta))
    b.output("swing_foot_x", -ca.sin(theta) + ca.sin(theta + phi))
    b.output("swing_foot_z", ca.cos(theta) - ca.cos(theta + phi))
    return b.build(conservative_modes=("step",))

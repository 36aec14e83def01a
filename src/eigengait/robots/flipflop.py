"""Flip-flop robot: a planar trunk with one telescopic leg and one telescopic arm (spec B5).

The substitute model of Mombaur's chapter "Performing open-loop stable flip-flops" (spec
B5): a trunk (mass ``m_b``, inertia ``Theta_b``) and two identical limbs, the *leg* and the
*arm*, hinged to it. Each limb is a rigid upper part (mass ``m_l``, central inertia
``Theta_l``, centre of mass a distance ``d`` from the hinge) and a massless telescopic
lower part whose length ``s`` is set by a series-elastic spring ``k``, a damper ``b`` and
an actuator length ``u_SEA``; the hinge carries a torque ``u_tors`` and a parallel
torsional spring-damper (``k_tors``, ``b_tors``, rest offset ``dphi``). One period is a
*contact* of the leg (no-slip point contact, the stance) followed by a *flight*, which ends
when the arm touches down; then arm and leg swap roles (the trunk has turned by half a
revolution), so the touchdown reset relabels the limbs and the period is a fixed point of
the touchdown-to-touchdown map.

Coordinates (with ``x`` forward, ``z`` up), ``q = (x_b, y_b, phi_b, phi_l, phi_a)``:

* ``(x_b, y_b)`` is the hinge point of both limbs, which is also the trunk's centre of
  mass; ``phi_b`` is the trunk angle, ``phi_l`` and ``phi_a`` the *absolute* limb angles,
  all counter-clockwise from the downward vertical: a limb points along
  ``e(phi) = (sin phi, -cos phi)``, its tip is ``(x_b, y_b) + s e(phi)``.
* The torsional springs act on the relative angles ``phi_l - phi_b - dphi`` and
  ``phi_a - phi_b - pi - dphi`` (the arm is hinged opposite the leg: at rest the limbs
  form one straight line through the hinge), so the model is invariant under the swap.
* States ``s_l``, ``s_a`` are the limb lengths (hinge to tip). In flight a massless lower
  part obeys ``0 = k (l0 + u - s) - b sd``: it relaxes to ``l0 + u`` with time constant
  ``b/k`` (``u = u_SEA`` for the leg, 0 for the arm). In stance the leg length is the
  distance to the contact point ``(x_foot, 0)`` along the leg and the axial force is
  ``F_s = k (l0 + u_SEA - s) - b sd``.
* ``tau`` is the time since the last touchdown (the clock of the feed-forward controls).

Why these readings: at the spec's initial values the leg tip is on the ground exactly
when ``y_b`` is the hinge height and ``phi_l`` is measured from the downward vertical
(``0.5 cos 0.5 = 0.4388`` for ``y_b = 0.439``), and the tip's velocity perpendicular to
the leg, ``(xd_b, yd_b) . (cos phi_l, sin phi_l) + l0 phid_l``, is ``0.003 m/s``: the
initial values are the state just *after* a touchdown impact (the leg tip has lost its
transverse velocity, it still compresses along the leg at 4.1 m/s). So a period starts
with the contact; the spec lists "flight 0.15 s, contact 0.15 s". With absolute limb
angles the limbs turn with the trunk (relative rates 1.06 and 0.86 rad/s; relative
readings would give 8.6 rad/s against ``b_tors = 7.41``); the arm's relative angle is
then ``4.073 - pi = 0.93``, close to the spring's rest ``dphi = 0.969``. ``d = 0.24`` is
read as the limb's centre of mass (a uniform rod of length ``l0 = 0.5`` has its centre at
0.25 and ``m l0^2 / 12 = 0.0177`` against ``Theta_l = 0.0174``). The half-rotation
symmetry needs the trunk's centre of mass on the hinge.

Modes and events:

* ``stance``: the leg tip is pinned at ``(x_foot, 0)``; the telescopic part slides, so the
  constraint is the alignment ``n(phi_l) . (p_c - hinge) = 0`` with
  ``n = (cos phi_l, sin phi_l)``: one holonomic constraint, an index-1 DAE solved for the
  accelerations and the transverse contact force (``constrained_dynamics``). Ground force
  on the robot ``-F_s e - lam n`` (outputs ``F_t``, ``F_n``). ``liftoff`` when ``F_s``
  falls through zero (smooth: the tip velocity is zero on both sides, since the flight
  length rate ``k (l0 + u_SEA - s)/b`` equals the stance rate at ``F_s = 0``).
* ``flight``: free floating. ``touchdown`` when the arm tip falls through the ground: a
  perfectly plastic impact of the arm tip in the transverse direction
  (``impact_map`` on the arm's alignment constraint; the spring-damper takes the axial
  motion without an impulse), then the relabelling ``phi_b += pi``, ``phi_l <- phi_a``,
  ``phi_a <- phi_l + 2 pi`` (velocities and lengths swap alike), ``x_foot`` the arm tip,
  ``tau = 0``. The impact conserves the angular momentum about the contact point and the
  momentum along the arm.
* Terminal ``fall`` (hinge reaches the ground) and ``stumble`` (the non-contact limb tip
  strikes the ground: the arm in stance, the leg in flight deeper than ``scuff = 2 mm``,
  so that the tip, which leaves the ground with zero velocity, may graze it).

Controls: the inputs ``u_tors_l``, ``u_tors_a`` [Nm] (on the limb, reaction on the trunk)
and ``u_SEA`` [m] (the leg's SEA; the arm's stays at zero) plus feed-forward polynomials in
the time since touchdown (parameters, default 0), quintics over the period written in
Legendre polynomials ``P_j(2 tau / T_ff - 1)`` (so each coefficient is the amplitude of one
shape on ``0 <= tau <= T_ff``): ``u_tors_l += sum_j ul_j P_j``, likewise ``ua_j`` for the
arm and ``us_j`` for ``u_SEA``,
which is how the periodic OCP of :mod:`eigengait.ocp.flipflop` and the stability
optimisation write the open-loop controls.

ASSUMPTIONS (the spec is silent; see also REFERENCE): the readings above; the arm is
identical to the leg (the swap needs it); the trunk's centre of mass is the hinge; the
arm's SEA is passive (one ``u_SEA``, on the current leg); liftoff at zero axial leg
force (the transverse force need not vanish); ``g = 9.81 m/s^2``; ground at ``z = 0``.
"""

from __future__ import annotations

import math

import casadi as ca

from eigengait.model.builder import HybridSystemBuilder
from eigengait.model.contact import constrained_dynamics, constraint_velocity_term, impact_map
from eigengait.model.hybrid import HybridSystem
from eigengait.model.mechanics import Mechanics
from eigengait.model.multibody import PlanarMultibody

CITATION = (
    "K. Mombaur, Performing open-loop stable flip-flops - an example for stability "
    "optimization and robustness analysis of fast periodic motions, in M. Diehl, "
    "K. Mombaur (eds.), Fast Motions in Biomechanics and Robotics, Springer 2006"
)
_SPEC = "spec B5 (Mombaur's chapter, substitute model)"
_ASSUMED = "ASSUMED (spec silent), see the module docstring"
REFERENCE = {
    **{
        name: {"value": value, "unit": unit, "source": _SPEC, "tolerance": 0.0}
        for name, value, unit in (
            ("m_b", 2.0, "kg"),
            ("Theta_b", 1.0, "kg m^2"),
            ("m_l", 0.848, "kg"),
            ("Theta_l", 0.0174, "kg m^2"),
            ("d", 0.24, "m"),
            ("l0", 0.5, "m"),
            ("k_tors", 10.07, "Nm/rad"),
            ("dphi", 0.969, "rad"),
            ("b_tors", 7.41, "Nms/rad"),
            ("k", 701.1, "N/m"),
            ("b", 23.16, "Ns/m"),
        )
    },
    "period": {"value": 0.3, "unit": "s", "source": _SPEC, "tolerance": 0.0},
    "contact_time": {"value": 0.15, "unit": "s", "source": _SPEC, "tolerance": 0.0},
    "flight_time": {"value": 0.15, "unit": "s", "source": _SPEC, "tolerance": 0.0},
    "coordinates": {
        "value": "hinge = trunk CoM; absolute angles from the downward vertical",
        "unit": "",
        "source": _ASSUMED,
        "tolerance": None,
    },
    "d_meaning": {
        "value": "hinge to limb centre of mass",
        "unit": "",
        "source": _ASSUMED,
        "tolerance": None,
    },
}
OPTIONS: dict = {}
DRAWING = [["leg_tip", "hinge", "arm_tip"], ["hinge", "trunk_end"]]
FEEDFORWARD = ("ul", "ua", "us")  # coefficient prefixes: leg torque, arm torque, SEA length
DEGREE = 5

# the spec's initial values (the state just after a touchdown of the leg)
SPEC_STATE = {
    "x_b": 0.0,
    "y_b": 0.439,
    "phi_b": 0.2,
    "phi_l": 0.5,
    "phi_a": 4.273,
    "xd_b": 5.745,
    "yd_b": -1.549,
    "phid_b": -9.659,
    "phid_l": -8.598,
    "phid_a": -8.804,
    "x_foot": 0.5 * math.sin(0.5),
    "s_l": 0.5,
    "s_a": 0.5,
    "tau": 0.0,
}
SCENARIOS = {
    # the spec's contact phase with the controls off: the leg compresses, rebounds and
    # lifts off (liftoff at zero axial force) at 0.107 s, then 93 ms of flight
    "contact_from_spec": dict(
        init=dict(SPEC_STATE),
        mode="stance",
        t_final=0.2,
        min_events=1,
        conservative=False,
    ),
    # a passive tumble in the air without gravity or damping: energy is conserved
    "flight_conservative": dict(
        init=dict(SPEC_STATE, y_b=3.0, x_foot=0.0, phid_l=-6.0),
        params={"g": 0.0, "b_tors": 0.0},
        mode="flight",
        t_final=0.5,
        min_events=0,
        conservative=True,
    ),
}


def _legendre(x, degree: int) -> list:
    """Legendre polynomials ``P_0..P_degree`` at ``x`` (Bonnet's recursion)."""
    out = [ca.SX(1.0), x]
    for n in range(1, degree):
        out.append(((2 * n + 1) * x * out[n] - n * out[n - 1]) / (n + 1))
    return out[: degree + 1]


def _e(phi) -> ca.SX:
    """Unit vector of a limb at absolute angle ``phi`` (from the downward vertical)."""
    return ca.vertcat(ca.sin(phi), -ca.cos(phi))


def _n(phi) -> ca.SX:
    """``de/dphi``, perpendicular to the limb."""
    return ca.vertcat(ca.cos(phi), ca.sin(phi))


def build() -> HybridSystem:
    """Build the flip-flop robot of spec B5 (module docstring)."""
    b = HybridSystemBuilder("flipflop", description=__doc__.splitlines()[0], citation=CITATION)
    q_syms = b.states(
        "x_b y_b phi_b phi_l phi_a",
        defaults=[SPEC_STATE[n] for n in ("x_b", "y_b", "phi_b", "phi_l", "phi_a")],
        units=("m", "m", "rad", "rad", "rad"),
    )
    qd_syms = b.states(
        "xd_b yd_b phid_b phid_l phid_a",
        defaults=[SPEC_STATE[n] for n in ("xd_b", "yd_b", "phid_b", "phid_l", "phid_a")],
        units=("m/s", "m/s", "rad/s", "rad/s", "rad/s"),
    )
    x_foot, s_l, s_a, tau = b.states(
        "x_foot s_l s_a tau",
        defaults=(SPEC_STATE["x_foot"], 0.5, 0.5, 0.0),
        units=("m", "m", "m", "s"),
    )
    x_b, y_b, phi_b, phi_l, phi_a = q_syms
    q, qd = ca.vertcat(*q_syms), ca.vertcat(*qd_syms)
    m_b = b.parameter("m_b", 2.0, unit="kg", doc="trunk mass", domain="positive")
    Th_b = b.parameter("Theta_b", 1.0, unit="kg m^2", doc="trunk inertia", domain="positive")
    m_l = b.parameter(
        "m_l", 0.848, unit="kg", doc="limb mass (leg = arm, ASSUMED)", domain="nonnegative"
    )
    Th_l = b.parameter(
        "Theta_l", 0.0174, unit="kg m^2", doc="limb central inertia", domain="nonnegative"
    )
    d = b.parameter(
        "d", 0.24, unit="m", doc="hinge to limb centre of mass (ASSUMED)", domain="nonnegative"
    )
    l0 = b.parameter("l0", 0.5, unit="m", doc="limb rest length (hinge to tip)", domain="positive")
    k_t = b.parameter(
        "k_tors", 10.07, unit="Nm/rad", doc="torsional hinge spring", domain="nonnegative"
    )
    dphi = b.parameter("dphi", 0.969, unit="rad", doc="torsional spring rest offset")
    b_t = b.parameter(
        "b_tors", 7.41, unit="Nms/rad", doc="torsional hinge damper", domain="nonnegative"
    )
    k = b.parameter("k", 701.1, unit="N/m", doc="series-elastic leg spring", domain="nonnegative")
    c = b.parameter("b", 23.16, unit="Ns/m", doc="leg damper", domain="nonnegative")
    g = b.parameter("g", 9.81, unit="m/s^2", doc="gravitational acceleration", domain="nonnegative")
    T_ff = b.parameter(
        "T_ff", 0.3, unit="s", doc="time unit of the feed-forward polynomials", domain="positive"
    )
    coef = {
        pre: [
            b.parameter(
                f"{pre}{j}",
                0.0,
                unit="m" if pre == "us" else "Nm",
                doc=f"{pre}: coefficient of P_{j}",
            )
            for j in range(DEGREE + 1)
        ]
        for pre in FEEDFORWARD
    }
    u_l = b.input("u_tors_l", 0.0, unit="Nm")
    u_a = b.input("u_tors_a", 0.0, unit="Nm")
    u_s = b.input("u_SEA", 0.0, unit="m")
    basis = _legendre(2 * tau / T_ff - 1, DEGREE)
    ff = {pre: sum(cj * pj for cj, pj in zip(cs, basis, strict=True)) for pre, cs in coef.items()}
    torque_l, torque_a, sea = u_l + ff["ul"], u_a + ff["ua"], u_s + ff["us"]

    mb = PlanarMultibody(q, qd, gravity=g)
    base = mb.floating_base(x=x_b, z=y_b, pitch=phi_b)
    leg = base.revolute(phi_l, absolute=True)
    arm = base.revolute(phi_a, absolute=True)
    mb.add_body("trunk", base, mass=m_b, inertia=Th_b)
    mb.add_body("leg", leg, mass=m_l, com=(0, -d), inertia=Th_l)
    mb.add_body("arm", arm, mass=m_l, com=(0, -d), inertia=Th_l)
    hinge = ca.vertcat(x_b, y_b)
    points = {
        "hinge": hinge,
        "leg_tip": hinge + s_l * _e(phi_l),
        "arm_tip": hinge + s_a * _e(phi_a),
        "trunk_end": hinge + 0.15 * _e(phi_b + dphi + math.pi / 2),
    }
    rel_l, rel_a = phi_l - phi_b - dphi, phi_a - phi_b - math.pi - dphi
    U_e = 0.5 * k_t * (rel_l**2 + rel_a**2)
    M = mb.mass_matrix()
    h = mb.bias(U_e)
    e_lb = ca.DM([0, 0, -1, 1, 0])  # d(phi_l - phi_b)/dq
    e_ab = ca.DM([0, 0, -1, 0, 1])
    Q = e_lb * (torque_l - b_t * (e_lb.T @ qd)) + e_ab * (torque_a - b_t * (e_ab.T @ qd))
    b.mechanics(
        Mechanics(
            q=q,
            qd=qd,
            mass_matrix=M,
            elastic_potential=U_e,
            gravity_potential=mb.gravity_potential(),
            points={n: p for n, p in points.items() if n != "trunk_end"},
        )
    )
    kinetic = 0.5 * qd.T @ M @ qd
    energy = kinetic + mb.gravity_potential() + U_e
    # massless flight limbs: 0 = k (rest - s) - b sd; the leg's SEA keeps acting
    relax_l, relax_a = k * (l0 + sea - s_l) / c, k * (l0 - s_a) / c

    # stance: leg tip pinned at (x_foot, 0), telescopic part sliding along the leg
    p_c = ca.vertcat(x_foot, 0)
    L = _e(phi_l).T @ (p_c - hinge)  # leg length on the constraint
    dL = ca.jacobian(L, q)
    Ld = dL @ qd
    F_s = k * (l0 + sea - L) - c * Ld  # axial force, pushing the hinge away from the tip
    align = _n(phi_l).T @ (p_c - hinge)
    J = ca.jacobian(align, q)
    qdd_st, lam = constrained_dynamics(M, h, Q + dL.T * F_s, J, constraint_velocity_term(J, q, qd))
    ground = -F_s * _e(phi_l) - lam * _n(phi_l)
    b.mode(
        "stance",
        flow=[qd, qdd_st, 0, Ld, relax_a, 1],
        outputs={
            "F_s": F_s,
            "F_t": ground[0],
            "F_n": ground[1],
            "energy": energy + 0.5 * k * (l0 + sea - L) ** 2,
            "slip": (hinge + s_l * _e(phi_l))[0] - x_foot,
        },
    )
    zero = ca.SX(0)
    b.mode(
        "flight",
        flow=[qd, ca.solve(M, Q - h), 0, relax_l, relax_a, 1],
        outputs={"F_s": zero, "F_t": zero, "F_n": zero, "energy": energy, "slip": zero},
    )
    b.transition("liftoff", "stance", "flight", guard=F_s, direction="falling")
    # touchdown of the arm: transverse plastic impact, then the arm becomes the leg
    arm_tip = points["arm_tip"]
    # d/dq of the arm's alignment n(phi_a) . (p - hinge) with the contact point p fixed
    J_a = ca.horzcat(-ca.cos(phi_a), -ca.sin(phi_a), 0, 0, -s_a)
    v = impact_map(M, J_a, qd)
    reset = [x_b, y_b - arm_tip[1], phi_b + math.pi, phi_a, phi_l + 2 * math.pi]
    reset += [v[0], v[1], v[2], v[4], v[3], arm_tip[0], s_a, s_l, 0]
    b.transition(
        "touchdown", "flight", "stance", guard=arm_tip[1], direction="falling", reset=reset
    )
    b.transition("fall", "stance", None, guard=y_b, direction="falling")
    b.transition("fall", "flight", None, guard=y_b, direction="falling")
    b.transition("stumble", "stance", None, guard=arm_tip[1], direction="falling")
    # the leg tip scuffing the ground by less than ``scuff`` right after liftoff is ignored
    scuff = b.parameter(
        "scuff",
        0.002,
        unit="m",
        doc="ignored leg-tip dip in flight (ASSUMED)",
        domain="nonnegative",
    )
    b.transition("stumble", "flight", None, guard=points["leg_tip"][1] + scuff, direction="falling")
    for name, pt in points.items():
        b.output(f"{name}_x", pt[0])
        b.output(f"{name}_z", pt[1])
    b.output("torque_l", torque_l)
    b.output("torque_a", torque_a)
    b.output("u_SEA_total", sea)
    b.output("rel_l", phi_l - phi_b)
    b.output("rel_a", phi_a - phi_b - math.pi)
    b.check_positive_definite("mass", M)
    return b.build(initial_mode="stance")

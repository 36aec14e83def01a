"""Natural jumping control by modal matching, composed into the leg model as a hybrid
system (Lakatos and Albu-Schaeffer, "Modal matching: an approach to natural compliant
jumping control", RA-L 2016, section V).

The plant is a two-segment leg on a trunk that translates freely in the sagittal plane
(the paper's Fig. 2 and section V: "a single two segment leg for which the base is free to
translate"): :mod:`eigengait.robots.jumping_leg` on rigid ground (the leg of Stratmann et
al. 2017, which spec B allows), with the motor positions ``theta`` as inputs. The
controller sets ``theta`` in every phase (singular perturbation limit of section III-B:
the motor follows ``theta_des`` exactly) and adds the phases of the finite state machine
(Fig. 3) as modes of the closed loop:

* ``flight_placement`` (flight): the leg is moved to the touchdown configuration ``q_td``
  by a joint PD law ``tau = k_f (q_td - q) - d_f qd`` realised through the inverse elastic
  map of Remark 3, ``theta = q + tau / k`` (ASSUMPTION: the paper does not say how the
  motors move the leg in flight);
* ``stance_shaping`` (stance): potential shaping eq. 22,
  ``tau_des = J_aug^T (-k_y (y - y_des), tau_n)`` with ``(tau_y, tau_n) = J_aug^-T
  k (theta_0 - q)`` (eqs. 19-20), ``theta_0 = q(TD)``, again ``theta = q + tau_des / k``;
* ``stance_pushoff`` (stance): the motors jump along the instantaneous mode at the switch
  (eq. 23), ``theta = theta(PO) + theta_hat d / |d|``, ``d = (dq_b/dq_j)^-1 w(q(PO))``.

Events: ``touchdown`` (foot height falls through zero; plant impact; stores
``theta_0 = q``), ``pushoff`` (``tau_n - eps_tau_n`` rises through zero, a controller
switch), ``liftoff`` (the plant's normal contact force falls through zero, TO). At
liftoff the controller measures the takeoff angle ``alpha_to = atan2(xd, zd)`` of the hip
velocity (from the vertical, positive forward), applies the repetitive law
``beta+ = beta + k_alpha (alpha_to - alpha_to_des)``, predicts the touchdown velocity
angle of the ballistic flight ``alpha_td = atan2(xd, sqrt(zd^2 + 2 g (h_to - h_td)))``
and matches the mode to ``y(q_td) = alpha_td + beta`` (eq. 18 recursion, unrolled,
:func:`~eigengait.control.modal_jumping_model.match_touchdown_configuration`).

SIGN CONVENTION (departure in notation only): both angles are measured from the vertical
and positive forward, so a symmetric flight has ``alpha_td = alpha_to``; the paper's
``angle(qd_b)`` gives ``alpha_TD = -alpha_TO`` and writes the law with ``-k_alpha``. A
larger angle of attack places the foot further ahead, brakes more and lowers the takeoff
angle, so ``+k_alpha`` with ``k_alpha > 0`` is the stabilising sign here.

The controller's model of the plant (matching, ``y``, ``J_aug``, the inverse elastic map)
uses the stiffness ``k_scale * k`` and trunk mass ``m_t_scale * m_t``; ``1`` is a perfect
model, ``(1.1, 0.9)`` the paper's +-10 % test of Fig. 9 (the trunk only translates, so its
inertia is its mass).

ASSUMPTIONS (the paper is silent): every gain and threshold (defaults below, tuned here
for a stable forward hop of the jumping leg), the knee angle kept in the nullspace of the
matching (``knee_td``), the flight PD, the touchdown height used in the prediction (the
leg with knee ``knee_td`` along the takeoff line), ``y_des = 0`` (symmetric stance, as the
paper assumes).
"""

from __future__ import annotations

import math

import casadi as ca

from eigengait.control.closed_loop import Controller, ControllerBuilder, close_loop
from eigengait.control.modal_jumping_model import (
    match_touchdown_configuration,
    stance_leg_model,
)
from eigengait.control.registry import register_controller
from eigengait.errors import ModelError, unknown_name
from eigengait.model.hybrid import HybridSystem

CITATION = (
    "D. Lakatos, A. Albu-Schaeffer, Modal matching: an approach to natural compliant "
    "jumping control, IEEE Robotics and Automation Letters 1(1), 2016, section V"
)

# name: (default, unit, meaning, minimum, strict)
GAINS = {
    "alpha_to_des": (
        0.3,
        "rad",
        "desired takeoff angle (from the vertical, forward +)",
        None,
        False,
    ),
    "k_alpha": (0.5, "", "gain of the repetitive takeoff-angle law", 0.0, False),
    "beta0": (0.0, "rad", "angle of attack before the first takeoff", None, False),
    "k_y": (1.0, "Nm/rad", "stiffness of the mode-angle potential (eq. 21)", 0.0, False),
    "y_des": (0.0, "rad", "equilibrium mode angle in stance (eq. 21)", None, False),
    "eps_tau_n": (0.15, "Nm", "push-off threshold of the nullspace force tau_n", 0.0, True),
    "theta_hat": (0.5, "rad", "push-off switching amplitude (eq. 23)", 0.0, True),
    "knee_td": (1.0, "rad", "knee angle q2 - q1 kept by the matching at touchdown", None, False),
    "k_f": (1.46, "Nm/rad", "flight PD stiffness (leg placement)", 0.0, True),
    "d_f": (0.05, "Nms/rad", "flight PD damping (leg placement)", 0.0, False),
    "k_scale": (1.0, "", "controller's model stiffness / true stiffness", 0.0, True),
    "m_t_scale": (1.0, "", "controller's model trunk mass / true trunk mass", 0.0, True),
}
# the drop used by the runs: leg vertical, knee bent by 1 rad, foot 2.5 cm above the
# ground, 0.3 m/s forward
DROP = {"x_b2": 0.16 * math.cos(0.5) + 0.025, "q1": -0.5, "q2": 0.5, "x_b1d": 0.3}
_STATES = ("theta_01", "theta_02", "q_td1", "q_td2", "beta", "alpha_to")


def _default_plant() -> HybridSystem:
    from eigengait.robots import jumping_leg

    return jumping_leg.build(ground="rigid")


def modal_jumping_controller(
    plant: HybridSystem | None = None, *, iterations: int = 4, **gains: float
) -> Controller:
    """The modal matching jumping controller for ``plant`` (default: the rigid-ground
    :mod:`~eigengait.robots.jumping_leg`) as a
    :class:`~eigengait.control.closed_loop.Controller`.

    ``gains`` override the defaults of :data:`GAINS` (validated: negative gains, zero
    thresholds or amplitudes, and a threshold above the spring torque of a fully folded
    leg raise :class:`~eigengait.errors.ModelError`). ``iterations``: Newton steps of the
    unrolled modal matching at takeoff.
    """
    plant = plant or _default_plant()
    for key in gains:
        if key not in GAINS:
            raise unknown_name("gain", key, GAINS)
    if not (isinstance(iterations, int) and iterations >= 1):
        raise ModelError(f"iterations must be a positive integer, got {iterations!r}")
    needed = {"k", "m_t", "g"}
    if not needed <= set(plant.parameter_names) or set(plant.input_names) != {
        "theta1",
        "theta2",
    }:
        raise ModelError(
            f"{plant.name}: modal jumping needs a leg with parameters {sorted(needed)} and "
            f"motor inputs theta1, theta2 (jumping_leg with ground='rigid')"
        )
    if {"flight", "stance"} - set(plant.modes):
        raise ModelError(
            f"{plant.name}: modal jumping needs the modes flight and stance "
            f"(jumping_leg with ground='rigid')"
        )
    cb = ControllerBuilder("modal_jumping", plant, description="modal matching jumping control")
    values = {n: float(gains.get(n, spec[0])) for n, spec in GAINS.items()}
    par = {
        n: cb.parameter(n, values[n], unit=u, doc=doc, minimum=lo, strict=strict)
        for n, (_, u, doc, lo, strict) in GAINS.items()
    }
    k = cb.parameter_of_plant("k")
    k_max = plant.parameter_vector()[plant.parameter_names.index("k")] * (
        math.pi - abs(values["knee_td"])
    )
    if not 0.0 < abs(values["knee_td"]) < math.pi:
        raise ModelError(
            f"knee_td must be a bent knee, 0 < |knee_td| < pi (negative: the knee behind the "
            f"leg axis), got {values['knee_td']}"
        )
    if values["eps_tau_n"] >= k_max:
        raise ModelError(
            f"eps_tau_n = {values['eps_tau_n']:g} Nm cannot be reached: the springs give at "
            f"most k (pi - |knee_td|) = {k_max:.3g} Nm when the leg folds completely"
        )
    th0_1, th0_2, qtd1, qtd2, beta, _ = cb.states(
        _STATES,
        defaults=(-0.5, 0.5, -0.5, 0.5, values["beta0"], values["alpha_to_des"]),
        units=("rad",) * 6,
    )
    k_hat = par["k_scale"] * k
    model = stance_leg_model(
        plant, model_params={"k": k_hat, "m_t": par["m_t_scale"] * cb.parameter_of_plant("m_t")}
    )
    q = model.q_j
    qd = ca.vertcat(cb.state("q1d"), cb.state("q2d"))
    theta_0 = ca.vertcat(th0_1, th0_2)
    q_td = ca.vertcat(qtd1, qtd2)

    # flight: leg placement by a PD through the inverse elastic map (Remark 3)
    tau_flight = par["k_f"] * (q_td - q) - par["d_f"] * qd
    theta_flight = q + tau_flight / k_hat
    # stance: potential shaping eq. 22 in the coordinates (y, n) of J_aug (eq. 18)
    y, g, Z = model.augmented_jacobian()
    J_aug = ca.vertcat(g, Z)
    tau_spring = k_hat * (theta_0 - q)  # tau_j(theta_0, q_j), eq. 2
    tau_yn = ca.solve(J_aug.T, tau_spring)  # eq. 19
    tau_n = tau_yn[1]  # = Z tau_j, eq. 20
    tau_des = J_aug.T @ ca.vertcat(-par["k_y"] * (y - par["y_des"]), tau_n)
    theta_stance = q + tau_des / k_hat
    # push-off: switch along the instantaneous mode (eq. 23)
    _, w = model.radial_mode()
    d = ca.solve(model.base_jacobian, w)
    d = d / ca.norm_2(d) * ca.sign(Z @ d)  # the direction that loads the springs
    theta_po = theta_stance + par["theta_hat"] * d

    cb.phase(
        "placement",
        law={"theta1": theta_flight[0], "theta2": theta_flight[1]},
        modes=("flight",),
    )
    cb.phase(
        "shaping",
        law={"theta1": theta_stance[0], "theta2": theta_stance[1]},
        modes=("stance",),
        outputs={"tau_n": tau_n, "mode_angle": y},
    )
    cb.phase(
        "pushoff",
        law={"theta1": th0_1, "theta2": th0_2},
        modes=("stance",),
        outputs={"tau_n": tau_n, "mode_angle": y},
    )
    cb.switch(
        "pushoff",
        "shaping",
        "pushoff",
        guard=tau_n - par["eps_tau_n"],
        direction="rising",
        reset={"theta_01": theta_po[0], "theta_02": theta_po[1]},
    )
    cb.at_event("touchdown", reset={"theta_01": q[0], "theta_02": q[1]}, phase="shaping")
    # takeoff: repetitive law, ballistic prediction, modal matching of the next touchdown
    xd, zd = cb.state("x_b1d"), cb.state("x_b2d")
    a_to = ca.atan2(xd, zd)
    beta_next = beta + par["k_alpha"] * (a_to - par["alpha_to_des"])
    h_to = -model.leg[1]
    q_guess = ca.vertcat(-a_to - par["knee_td"] / 2, -a_to + par["knee_td"] / 2)
    h_td = ca.substitute(-model.leg[1], q, q_guess)
    g_grav = cb.parameter_of_plant("g")
    drop = ca.fmax(h_to - h_td, -(zd**2) / (4 * g_grav))  # keeps the root real
    a_td = ca.atan2(xd, ca.sqrt(zd**2 + 2 * g_grav * drop))
    q_next = match_touchdown_configuration(
        model, a_td + beta_next, par["knee_td"], iterations=iterations
    )
    cb.at_event(
        "liftoff",
        reset={"q_td1": q_next[0], "q_td2": q_next[1], "beta": beta_next, "alpha_to": a_to},
        phase="placement",
    )
    cb.output("hip_velocity_angle", ca.atan2(xd, zd))
    return cb.build(initial_phase="placement")


def modal_jumping(
    plant: HybridSystem | None = None, *, iterations: int = 4, **gains: float
) -> HybridSystem:
    """The closed loop of :func:`modal_jumping_controller` and its plant: a
    :class:`~eigengait.model.hybrid.HybridSystem` with modes ``flight_placement``,
    ``stance_shaping``, ``stance_pushoff`` and events ``touchdown``, ``pushoff``,
    ``liftoff``. Extra outputs: ``tau_n`` (eq. 20; in push-off relative to the switched
    motor positions), ``mode_angle`` (``y``), ``hip_velocity_angle``."""
    plant = plant or _default_plant()
    return close_loop(plant, modal_jumping_controller(plant, iterations=iterations, **gains))


register_controller(
    "modal_jumping",
    modal_jumping,
    models={"jumping_leg": {"ground": "rigid"}},
    settings={n: (d, u, doc) for n, (d, u, doc, _, _) in GAINS.items()},
    init=lambda closed: dict(DROP),
    summary="modal matching jumping control: flight/stance/push-off (Lakatos 2016, V)",
    citation=CITATION,
    t_final=4.0,
)

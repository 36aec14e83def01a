"""Modal hopping of the planar quadruped with two modal legs (eigenmodes paper, Lakatos,
Friedl, Albu-Schaeffer, RA-L 2017, section V-B), composed into the model as a hybrid
system.

"Our previously presented jumping control approach has been applied simultaneously to
each of the legs. Thereby, a limit cycle excitation is achieved by our previously proposed
switching based controller which is used to inject energy along the radial mode. To
control the forward hopping speed, a repetitive low-gain method ..., which acts along the
polar mode, has been considered." The paper gives no equations for either; this module
implements them in the modal coordinates of eq. 12 (``q = W z``, ``W = [[-1, 1], [1, 1]]``,
``z1`` radial, ``z2`` polar) of each leg:

* motors: the motor positions are servo states ``theta_m`` following their command with
  a first-order lag, ``theta_m' = (cmd - theta_m) / T_servo`` (ASSUMPTION: the servo units
  of the robot; the lag keeps the motor power finite, so ``eta`` of eq. 25 is defined);
* phases (the state machine of the modal matching controller, section V-A of that paper,
  applied to both legs at once, i.e. a pronking gait): ``flight`` -> ``stance`` when the
  mean foot height falls through zero (TD); ``stance`` -> ``push`` at the largest
  compression, when the mean radial velocity ``(q2d - q1d)/2`` falls through zero with the
  mean radial spring deflection ``z1 - zeta1_m`` beyond ``eps_on``; ``stance``/``push``
  -> ``flight`` when the mean foot height rises through ``h_off`` (TO; the clearance keeps
  a bouncing foot on the compliant floor from chattering). DEPARTURE: one phase for both
  legs; independent leg state machines fire simultaneous events in the symmetric pronk
  (the legs are identical), which an event-driven simulator resolves one at a time;
* radial energy injection (switching, after Lakatos et al. T-RO 2014 and eq. 23 of the
  modal matching paper): the radial command is ``z1_rest`` in flight and stance and
  ``z1_rest - theta_hat`` in push (the legs extend);
* flight leg placement (the modal matching controller's flight phase): the command is
  ``q + (k (W zeta - q) - d_f qd) / k`` (inverse elastic map of Remark 3), a damped swing
  to the commanded modal configuration ``zeta = (z1_rest, psi)``;
* forward speed along the polar mode (repetitive, low gain): the polar command of both
  legs is ``psi``, updated at every takeoff, ``psi+ = psi + k_v (xd - v_des)`` (a larger
  ``psi`` places the feet further ahead and brakes);
* trunk pitch (ADDITION: the eigenmodes paper prints no pitch control; the modal matching
  paper's multi-leg extension, section V-E, splits the task coordinates into trunk
  translation ``x_t``, trunk rotation ``x_r`` and internal tension, and asks that the
  rotation be "regulated to zero" in stance): in ``stance`` and ``push`` a low-gain
  potential and damper on the trunk rotation acts through the radial modes of the two
  legs in opposite senses, the radial command of the front (hind) leg being raised
  (lowered) by ``k_phi phi + d_phi phid`` (nose up: the rest length of the front leg's
  radial spring shrinks, that of the hind leg grows, and their force difference pitches
  the trunk down); in
  ``flight`` the polar command is taken relative to the vertical,
  ``psi - c_world phi``, so the touchdown leg angle does not follow the trunk pitch
  (Raibert's foot placement in the world frame);
* efficiency, eq. 25: the states ``W_joint`` and ``W_motor`` integrate the positive parts
  of ``P_j = qd^T tau`` and ``P_m = theta_m'^T tau`` (all four joints, ``tau`` the spring
  torques), so ``eta`` over a period is the ratio of their increments
  (:func:`eigengait.control.modal_hopping_study.efficiency`).

Closed-loop modes: ``compliant_flight``, ``compliant_stance``, ``compliant_push``; events
``touchdown``, ``push``, ``takeoff``.

Tested on the quadruped with the trunk pitch locked (``modal_quadruped`` with
``pitch=False``: the "very high trunk inertia" of the eigenmodes paper's leg design,
section IV; the pitch terms vanish there) and with the pitching trunk (``pitch=True``).
Without the pitch terms (``k_phi = d_phi = c_world = 0``) the pitching trunk tips over
within a few hops. With them the gait is periodic and stable but not a clean pronk: the
trunk rocks between about -0.08 and +0.26 rad in every period and the hind foot lands
first.

ASSUMPTIONS (the paper is silent): every gain and threshold in :data:`GAINS`, the servo
lag, the switching signals, the moment of the speed update, the pitch terms.
"""

from __future__ import annotations

import math

import casadi as ca

from eigengait.control.closed_loop import Controller, ControllerBuilder, close_loop
from eigengait.control.registry import register_controller
from eigengait.errors import ModelError, unknown_name
from eigengait.model.hybrid import HybridSystem

CITATION = (
    "D. Lakatos, W. Friedl, A. Albu-Schaeffer, Eigenmodes of nonlinear dynamics, IEEE "
    "Robotics and Automation Letters 2(2), 2017, section V-B"
)
LEGS = ("h", "f")
# name: (default, unit, meaning, minimum, strict)
GAINS = {
    "theta_hat": (0.3, "rad", "radial switching amplitude (push)", 0.0, True),
    "eps_on": (0.15, "rad", "radial deflection that arms the push", 0.0, True),
    "h_off": (0.01, "m", "foot height above the ground that ends a push", 0.0, True),
    "z1_rest": (0.5235987755982988, "rad", "radial command while loading (30 deg)", 0.0, True),
    "v_des": (0.1, "m/s", "desired forward speed", None, False),
    "k_v": (0.5, "rad s/m", "gain of the repetitive forward-speed law", 0.0, False),
    "psi0": (0.0, "rad", "polar command before the first update", None, False),
    "d_f": (0.03, "Nms/rad", "joint damping of the flight leg placement", 0.0, False),
    "T_servo": (0.01, "s", "time constant of the motor servo (ASSUMED)", 0.0, True),
    "k_phi": (0.5, "rad/rad", "stance: differential radial command per rad of pitch", 0.0, False),
    "d_phi": (0.1, "rad s/rad", "stance: differential radial command per rad/s", 0.0, False),
    "c_world": (1.0, "", "flight: share of the pitch taken out of the polar command", 0.0, False),
}
_PHASES = ("flight", "stance", "push")
_ARMING = 1e3  # [1/s] lifts the push guard by 1 rad/s per mrad the deflection is short of eps_on


def _default_plant() -> HybridSystem:
    from eigengait.robots import modal_quadruped

    return modal_quadruped.build()


def modal_hopping_controller(plant: HybridSystem | None = None, **gains: float) -> Controller:
    """The modal hopping controller for the quadruped ``plant`` (default
    :mod:`~eigengait.robots.modal_quadruped`) as a
    :class:`~eigengait.control.closed_loop.Controller`; ``gains`` override :data:`GAINS`
    (validated: negative gains or amplitudes, an ``eps_on`` beyond the folded knee, a
    ``theta_hat`` at or above ``z1_rest`` and ``c_world`` outside ``[0, 1]`` raise
    :class:`~eigengait.errors.ModelError`). The pitch gains ``k_phi``, ``d_phi``,
    ``c_world`` act only on a plant with the trunk pitch ``phi``."""
    plant = plant or _default_plant()
    for key in gains:
        if key not in GAINS:
            raise unknown_name("gain", key, GAINS)
    inputs = {f"theta{i}_{leg}" for leg in LEGS for i in (1, 2)}
    if set(plant.input_names) != inputs:
        raise ModelError(
            f"{plant.name}: modal hopping needs a quadruped with motor inputs {sorted(inputs)} "
            f"(modal_quadruped)"
        )
    values = {n: float(gains.get(n, spec[0])) for n, spec in GAINS.items()}
    if values["c_world"] > 1.0:
        raise ModelError(
            f"c_world ({values['c_world']:g}) must lie in [0, 1]: 0 places the legs relative "
            f"to the trunk, 1 relative to the vertical"
        )
    if values["eps_on"] >= math.pi / 2 - values["z1_rest"]:
        raise ModelError(
            f"eps_on ({values['eps_on']:g} rad) cannot be reached: the radial deflection "
            f"ends at pi/2 - z1_rest = {math.pi / 2 - values['z1_rest']:.3g} rad (folded knee)"
        )
    if values["theta_hat"] >= values["z1_rest"]:
        raise ModelError(
            f"theta_hat ({values['theta_hat']:g}) must be below z1_rest "
            f"({values['z1_rest']:g}): the push would command a knee bent backwards"
        )
    cb = ControllerBuilder("modal_hopping", plant, description="modal hopping (radial/polar)")
    par = {
        n: cb.parameter(n, values[n], unit=u, doc=doc, minimum=lo, strict=strict)
        for n, (_, u, doc, lo, strict) in GAINS.items()
    }
    rest = plant.input_vector()
    names = [f"thm{i}_{leg}" for leg in LEGS for i in (1, 2)]
    th_m = cb.states(
        names,
        defaults=[rest[plant.input_names.index(f"theta{n[3]}_{n[5]}")] for n in names],
        units=("rad",) * 4,
    )
    psi, _, _ = cb.states(
        "psi W_joint W_motor", defaults=(values["psi0"], 0.0, 0.0), units=("rad", "J", "J")
    )
    th = {leg: ca.vertcat(th_m[2 * i], th_m[2 * i + 1]) for i, leg in enumerate(LEGS)}
    W = ca.DM([[-1.0, 1.0], [1.0, 1.0]])
    k = ca.vertcat(cb.parameter_of_plant("k1"), cb.parameter_of_plant("k2"))
    law, deflection, tau, q, qd = {}, {}, {}, {}, {}
    for leg in LEGS:
        q[leg] = ca.vertcat(cb.state(f"q1_{leg}"), cb.state(f"q2_{leg}"))
        qd[leg] = ca.vertcat(cb.state(f"q1_{leg}d"), cb.state(f"q2_{leg}d"))
        law[f"theta1_{leg}"], law[f"theta2_{leg}"] = th[leg][0], th[leg][1]
        zeta_m = ca.solve(W, th[leg])
        deflection[leg] = (q[leg][1] - q[leg][0]) / 2 - zeta_m[0]
        tau[leg] = k * (th[leg] - q[leg])
    # trunk rotation (pitch-locked plant: zero, and the pitch terms vanish)
    phi, phid = (cb.state(n) if n in plant.state_names else ca.SX(0) for n in ("phi", "phid"))
    rotation = par["k_phi"] * phi + par["d_phi"] * phid
    for phase in _PHASES:
        flows, p_motor, p_joint = [], 0, 0
        for leg, side in zip(LEGS, (-1, 1), strict=True):
            radial = par["z1_rest"] - (par["theta_hat"] if phase == "push" else 0)
            if phase == "flight":  # leg angle w.r.t. the vertical: psi (c_world = 1)
                cmd = W @ ca.vertcat(radial, psi - par["c_world"] * phi)
            else:  # nose up (phi > 0): front leg shorter (z1 up), hind leg longer
                cmd = W @ ca.vertcat(radial + side * rotation, psi)
            if phase == "flight":  # damped leg placement through the inverse elastic map
                cmd = q[leg] + (k * (cmd - q[leg]) - par["d_f"] * qd[leg]) / k
            rate = (cmd - th[leg]) / par["T_servo"]
            flows += [rate[0], rate[1]]
            p_motor += ca.dot(rate, tau[leg])
            p_joint += ca.dot(qd[leg], tau[leg])
        cb.phase(
            phase,
            law=law,
            flow=[*flows, 0, ca.fmax(p_joint, 0), ca.fmax(p_motor, 0)],
            outputs={"P_joint": p_joint, "P_motor": p_motor},
        )
    foot_z = sum(cb.plant_output(f"foot_{leg}_z") for leg in LEGS) / len(LEGS)
    mean_deflection = sum(deflection.values()) / len(LEGS)
    speed_law = {"psi": psi + par["k_v"] * (cb.state("xd") - par["v_des"])}
    cb.switch("touchdown", "flight", "stance", guard=foot_z, direction="falling")
    # push at the largest compression of the loaded leg: the mean radial velocity falls
    # through zero, armed only beyond the deflection eps_on (below it the guard is lifted)
    mean_rate = sum((qd[leg][1] - qd[leg][0]) / 2 for leg in LEGS) / len(LEGS)
    armed = ca.fmax(par["eps_on"] - mean_deflection, 0) * _ARMING
    cb.switch("push", "stance", "push", guard=mean_rate + armed, direction="falling")
    for src in ("stance", "push"):
        cb.switch(
            "takeoff",
            src,
            "flight",
            guard=foot_z - par["h_off"],
            direction="rising",
            reset=speed_law,
        )
    for leg in LEGS:
        cb.output(f"deflection_{leg}", deflection[leg])
    return cb.build(initial_phase="flight")


def modal_hopping(plant: HybridSystem | None = None, **gains: float) -> HybridSystem:
    """The closed loop of :func:`modal_hopping_controller` and the quadruped."""
    plant = plant or _default_plant()
    return close_loop(plant, modal_hopping_controller(plant, **gains))


def _drop(closed: HybridSystem) -> dict[str, float]:
    """The quadruped 3 cm above the ground at rest (:data:`modal_quadruped.DROP`)."""
    from eigengait.robots import modal_quadruped

    return {k: v for k, v in modal_quadruped.DROP.items() if k in closed.state_names}


register_controller(
    "modal_hopping",
    modal_hopping,
    models={"modal_quadruped": {"pitch": False}},
    settings={n: (d, u, doc) for n, (d, u, doc, _, _) in GAINS.items()},
    init=_drop,
    summary="modal hopping: radial switching, polar speed law, trunk pitch law "
    "(--option pitch=true), eta (Lakatos 2017, V-B)",
    citation=CITATION,
    sim_options={"max_events": 5000},
    t_final=6.0,
)

"""scipy baselines of the modal jumping and modal hopping closed loops (Python callbacks).

Used by ``benchmarks/control_speed.py`` (the table) and ``tests/test_benchmarks_control.py``
(agreement with :func:`eigengait.sim.simulate`). Each loop is the controller written as a
scipy user would write it around the open-loop plant: a Python phase variable for the
state machine, one ``solve_ivp`` per phase with the switch conditions as terminal events,
the plant's own CasADi flow (and, for the rigid leg, its contact guards and impact reset)
evaluated per call with the motor positions the Python controller computes, the
controller's laws and updates in numpy.

* :class:`ModalJumpingLoop`: :mod:`eigengait.control.modal_jumping` on the rigid-ground
  jumping leg: flight placement PD through the inverse elastic map, stance potential
  shaping (eqs. 19-22), push-off switch along the instantaneous mode (eq. 23), the
  repetitive takeoff-angle law, the ballistic touchdown prediction and the unrolled modal
  matching (Newton steps of eq. 18) at liftoff. The controller's leg model (mode angle
  ``y(q)``, its gradient ``dy/dq`` by AD of the closed-form eigenvector, the nullspace row
  ``Z``, the radial mode ``w`` and ``dq_b/dq_j``) is impractical in numpy (``dy/dq`` is an
  AD derivative of an eigenvector); it is evaluated from the callback as ONE small CasADi
  Function of ``q_j`` (:func:`~eigengait.control.modal_jumping_model.stance_leg_model`),
  and everything built from it (eqs. 19-23, the matching iteration, the prediction) is
  numpy.
* :class:`ModalHoppingLoop`: :mod:`eigengait.control.modal_hopping` on the pitch-locked
  modal quadruped: servo states of the motors, radial switching, flight placement, the
  polar speed law at takeoff and the work integrals of eq. 25, all numpy; the foot
  heights of the guards are the leg kinematics in numpy.
"""

from __future__ import annotations

import math
from typing import ClassVar

import casadi as ca
import numpy as np

from callback_loop import CallbackLoop, Guard
from eigengait.control.modal_hopping import modal_hopping
from eigengait.control.modal_jumping import DROP, modal_jumping
from eigengait.control.modal_jumping_model import stance_leg_model
from eigengait.robots import jumping_leg, modal_quadruped


def _params(closed) -> dict[str, float]:
    return dict(zip(closed.parameter_names, map(float, closed.parameter_vector()), strict=True))


class ModalJumpingLoop(CallbackLoop):
    """Modal matching jumping control (Lakatos 2016, V) around the rigid jumping leg."""

    method = "DOP853"
    phases: ClassVar[dict[str, str]] = {
        "placement": "flight",
        "shaping": "stance",
        "pushoff": "stance",
    }

    def __init__(self, iterations: int = 4, **gains: float) -> None:
        self.plant = jumping_leg.build(ground="rigid")
        self.closed = modal_jumping(self.plant, iterations=iterations, **gains)
        self.iterations = iterations
        c = self.c = _params(self.closed)
        self.pp = self.plant.parameter_vector()
        self.nx = self.plant.nx
        self.k_hat = c["k_scale"] * c["k"]
        model = stance_leg_model(
            self.plant,
            model_params={"k": ca.SX(self.k_hat), "m_t": ca.SX(c["m_t_scale"] * c["m_t"])},
        )
        y, g, Z = model.augmented_jacobian()
        _, w = model.radial_mode()
        self._model = ca.Function(
            "leg_model", [self.plant.x, self.plant.p], [y, g, Z, w, model.base_jacobian, model.leg]
        )  # of q_j only (the trunk position cancels in the leg vector)
        self._x = np.zeros(self.plant.nx)
        self.flow = {m: self.plant.flow_function(m) for m in ("flight", "stance")}
        names = [tr.name for tr in self.plant.transitions]
        self.guard = {n: self.plant.guard_function(names.index(n)) for n in names}
        self.reset = {n: self.plant.reset_function(names.index(n)) for n in names}

    def start(self) -> tuple[str, np.ndarray]:
        return "placement", self.closed.state_vector(DROP)

    # -- the controller's leg model and laws ---------------------------------------------
    def model(self, q: np.ndarray):
        """``y, dy/dq, Z, w, dq_b/dq_j, leg vector`` at the joint angles ``q``."""
        self._x[2:4] = q
        y, g, Z, w, B, leg = self._model(self._x, self.pp)
        return (
            float(y),
            np.array(g).ravel(),
            np.array(Z).ravel(),
            np.array(w).ravel(),
            np.array(B),
            np.array(leg).ravel(),
        )

    def shaping(self, s: np.ndarray):
        """Stance potential shaping, eqs. 19-22: motor positions, ``tau_n`` and the model
        at ``q``."""
        q, theta_0 = s[2:4], s[self.nx : self.nx + 2]
        y, g, Z, *_ = m = self.model(q)
        J_aug = np.vstack([g, Z])
        tau_n = np.linalg.solve(J_aug.T, self.k_hat * (theta_0 - q))[1]
        tau_des = J_aug.T @ np.array([-self.c["k_y"] * (y - self.c["y_des"]), tau_n])
        return q + tau_des / self.k_hat, tau_n, m

    def theta(self, phase: str, s: np.ndarray) -> np.ndarray:
        nx, c = self.nx, self.c
        if phase == "placement":  # flight PD through the inverse elastic map
            q, qd, q_td = s[2:4], s[6:8], s[nx + 2 : nx + 4]
            return q + (c["k_f"] * (q_td - q) - c["d_f"] * qd) / self.k_hat
        if phase == "shaping":
            return self.shaping(s)[0]
        return s[nx : nx + 2]  # push-off: the switched motor positions

    def match(self, target: float) -> np.ndarray:
        """Unrolled modal matching of eq. 18 (as ``match_touchdown_configuration``)."""
        knee = self.c["knee_td"]
        q_des = np.array([-target - knee / 2, -target + knee / 2])
        q = q_des.copy()
        for _ in range(self.iterations):
            y, g, Z, *_ = self.model(q)
            q = q + np.linalg.solve(np.vstack([g, Z]), [target - y, Z @ (q_des - q)])
        return q

    # -- the loop ------------------------------------------------------------------------
    def rhs(self, phase: str):
        flow, pp, nz = self.flow[self.phases[phase]], self.pp, self.closed.nx - self.nx

        def f(t, s):
            xd = np.array(flow(t, s[: self.nx], pp, self.theta(phase, s))).ravel()
            return np.concatenate([xd, np.zeros(nz)])

        return f

    def _plant_guard(self, name: str, phase: str) -> Guard:
        fn, pp, nx = self.guard[name], self.pp, self.nx
        return Guard(name, lambda t, s: float(fn(t, s[:nx], pp, self.theta(phase, s))), "falling")

    def guards(self, phase: str):
        if phase == "placement":
            return [self._plant_guard("touchdown", phase)]
        out = [self._plant_guard("liftoff", phase)]
        if phase == "shaping":
            eps = self.c["eps_tau_n"]
            out.append(Guard("pushoff", lambda t, s: self.shaping(s)[1] - eps, "rising"))
        return out

    def jump(self, phase: str, name: str, t: float, s: np.ndarray):
        nx, c = self.nx, self.c
        x, z = s[:nx], s[nx:].copy()
        if name == "pushoff":  # eq. 23: jump along the instantaneous mode
            theta, _, (_, _, Z, w, B, _) = self.shaping(s)
            d = np.linalg.solve(B, w)
            d = d / np.linalg.norm(d) * np.sign(Z @ d)
            z[0:2] = theta + c["theta_hat"] * d
            return "pushoff", np.concatenate([x, z])
        x_new = np.array(self.reset[name](t, x, self.pp, self.theta(phase, s))).ravel()
        if name == "touchdown":
            z[0:2] = x[2:4]  # theta_0 = q(TD)
            return "shaping", np.concatenate([x_new, z])
        # liftoff: repetitive takeoff-angle law, ballistic prediction, modal matching
        xd, zd, grav = x[4], x[5], c["g"]
        a_to = math.atan2(xd, zd)
        beta = z[4] + c["k_alpha"] * (a_to - c["alpha_to_des"])
        h_to = -self.model(x[2:4])[5][1]
        knee = c["knee_td"]
        h_td = -self.model(np.array([-a_to - knee / 2, -a_to + knee / 2]))[5][1]
        drop = max(h_to - h_td, -(zd**2) / (4 * grav))
        a_td = math.atan2(xd, math.sqrt(zd**2 + 2 * grav * drop))
        z[2:4], z[4], z[5] = self.match(a_td + beta), beta, a_to
        return "placement", np.concatenate([x_new, z])


class ModalHoppingLoop(CallbackLoop):
    """Modal hopping of the pitch-locked quadruped (Lakatos 2017, V-B)."""

    method = "DOP853"
    W = np.array([[-1.0, 1.0], [1.0, 1.0]])
    ARMING = 1e3  # as modal_hopping._ARMING

    def __init__(self, **gains: float) -> None:
        self.plant = modal_quadruped.build(pitch=False)
        self.closed = modal_hopping(self.plant, **gains)
        self.c = _params(self.closed)
        self.pp = self.plant.parameter_vector()
        self.nx = self.plant.nx
        self.flow = self.plant.flow_function("compliant")
        n = self.plant.state_names
        self.iq = {leg: [n.index(f"q1_{leg}"), n.index(f"q2_{leg}")] for leg in "hf"}
        self.iqd = {leg: [n.index(f"q1_{leg}d"), n.index(f"q2_{leg}d")] for leg in "hf"}
        self.k = np.array([self.c["k1"], self.c["k2"]])

    def start(self) -> tuple[str, np.ndarray]:
        from eigengait.control.modal_hopping import _drop

        return "flight", self.closed.state_vector(_drop(self.closed))

    def foot_z(self, s: np.ndarray) -> float:
        """Mean foot height (pitch locked: ``z - l (cos q1 + cos q2)`` per leg)."""
        l, z = self.c["l"], s[1]
        return float(np.mean([z - l * (np.cos(s[i]) + np.cos(s[j])) for i, j in self.iq.values()]))

    def rhs(self, phase: str):
        c, nx, W, k = self.c, self.nx, self.W, self.k
        radial = c["z1_rest"] - (c["theta_hat"] if phase == "push" else 0.0)

        def f(t, s):
            th = s[nx : nx + 4]
            xd = np.array(self.flow(t, s[:nx], self.pp, th)).ravel()
            cmd0 = W @ np.array([radial, s[nx + 4]])
            rates, p_motor, p_joint = [], 0.0, 0.0
            for n, leg in enumerate("hf"):
                q, qd, th_leg = s[self.iq[leg]], s[self.iqd[leg]], th[2 * n : 2 * n + 2]
                cmd = cmd0 if phase != "flight" else q + (k * (cmd0 - q) - c["d_f"] * qd) / k
                rate = (cmd - th_leg) / c["T_servo"]
                tau = k * (th_leg - q)
                rates.append(rate)
                p_motor += rate @ tau
                p_joint += qd @ tau
            return np.concatenate([xd, *rates, [0.0, max(p_joint, 0.0), max(p_motor, 0.0)]])

        return f

    def guards(self, phase: str):
        c, nx = self.c, self.nx
        if phase == "flight":
            return [Guard("touchdown", lambda t, s: self.foot_z(s), "falling")]
        takeoff = Guard("takeoff", lambda t, s: self.foot_z(s) - c["h_off"], "rising")
        if phase == "push":
            return [takeoff]

        def push(t, s):
            rate = deflection = 0.0
            for n, leg in enumerate("hf"):
                q, qd = s[self.iq[leg]], s[self.iqd[leg]]
                zeta = np.linalg.solve(self.W, s[nx + 2 * n : nx + 2 * n + 2])
                deflection += ((q[1] - q[0]) / 2 - zeta[0]) / 2
                rate += (qd[1] - qd[0]) / 4
            return rate + max(c["eps_on"] - deflection, 0.0) * self.ARMING

        return [Guard("push", push, "falling"), takeoff]

    def jump(self, phase: str, name: str, t: float, s: np.ndarray):
        s = s.copy()
        if name == "touchdown":
            return "stance", s
        if name == "push":
            return "push", s
        s[self.nx + 4] += self.c["k_v"] * (s[self.plant.state_names.index("xd")] - self.c["v_des"])
        return "flight", s

"""scipy baseline of modal bang-bang control with Oja's rule (Python callbacks).

Used by ``benchmarks/control_speed.py`` and ``tests/test_benchmarks_control.py``. The
closed loop of :func:`eigengait.control.bangbang.modal_bang_bang` (Stratmann et al. 2017,
eqs. 1-5) on the compliant jumping leg, as a scipy user writes it: the plant's CasADi
right-hand side called per evaluation with the motor positions the Python controller
computes (eq. 4, ``theta = theta_0 + w / |w| level theta_hat``), the three-level switch as
the Python phase with terminal events on ``tau_z -+ eps_tau`` (eqs. 2-3), Oja's rule
(eq. 5) for the weights in numpy, one ``solve_ivp`` per phase. The ground is stiff
(``k_g = 1e6 N/m``), so the methods are the implicit ones (scipy's finite-difference
Jacobian of the Python right-hand side, as a user without the closed-loop Jacobian has).
"""

from __future__ import annotations

import numpy as np

from callback_loop import CallbackLoop, Guard
from eigengait import robots
from eigengait.control import oja
from eigengait.control.bangbang import modal_bang_bang


class BangBangLoop(CallbackLoop):
    """Phases ``"0"``, ``"1"``, ``"-1"``: the switch level of eq. 3."""

    method = "Radau"

    def __init__(self, energy: float = 0.3, gamma: float = 1.0) -> None:
        self.plant = robots.get("jumping_leg", ground="compliant")
        self.closed = modal_bang_bang(self.plant, energy=energy, gamma=gamma)
        c = dict(zip(self.closed.parameter_names, self.closed.parameter_vector(), strict=True))
        self.eps, self.amp, self.gamma, self.k = c["eps_tau"], c["theta_hat"], c["gamma"], c["k"]
        self.th0 = np.array([c["theta0_1"], c["theta0_2"]])
        self.iq = [self.plant.state_names.index("q1"), self.plant.state_names.index("q2")]
        self.nx = self.plant.nx
        self.pp = self.plant.parameter_vector()
        self.flow = self.plant.flow_function("compliant")

    def start(self) -> tuple[str, np.ndarray]:
        return "0", self.closed.state_vector(oja.drop_state(self.closed))

    def theta(self, w: np.ndarray, level: int) -> np.ndarray:
        return self.th0 + w / np.linalg.norm(w) * level * self.amp

    def tau_z(self, s: np.ndarray, level: int) -> float:
        w = s[self.nx :]
        tau = self.k * (self.theta(w, level) - s[self.iq])
        return float(w @ tau / np.linalg.norm(w))

    def rhs(self, phase: str):
        level, nx = int(phase), self.nx

        def f(t, s):
            w = s[nx:]
            xd = np.array(self.flow(t, s[:nx], self.pp, self.theta(w, level))).ravel()
            q = s[self.iq] - self.th0
            y = w @ q
            return np.concatenate([xd, self.gamma * y * (q - y * w)])

        return f

    def guards(self, phase: str):
        level, eps = int(phase), self.eps
        if level == 0:
            return [
                Guard("switch_on", lambda t, s: self.tau_z(s, 0) - eps, "rising"),
                Guard("switch_on", lambda t, s: self.tau_z(s, 0) + eps, "falling"),
            ]
        return [
            Guard(
                "switch_off",
                lambda t, s: self.tau_z(s, level) - level * eps,
                "falling" if level > 0 else "rising",
            )
        ]

    def jump(self, phase: str, name: str, t: float, s: np.ndarray):
        if phase != "0":
            return "0", s
        return ("1" if self.tau_z(s, 0) > 0 else "-1"), s

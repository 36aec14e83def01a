"""scipy baseline of eigenmanifold stabilisation on the P-SLIP quadruped (Python callbacks).

Used by ``benchmarks/control_speed.py`` and ``tests/test_benchmarks_control.py``. The loop
is :mod:`eigengait.control.eigenmanifold_control` written as a scipy user would write it
around the open-loop plant :mod:`eigengait.robots.pslip_quadruped`:

* the plant's CasADi flow of its current mode, its touchdown / liftoff / apex / fall
  guards and its resets, evaluated per call with the attack configuration set to the
  controller's leg states (the plant's parameters ``alpha_atk_*``, ``r_atk_*``);
* the controller in numpy: the mode controller of eqs. 16-18 (chart target from the
  manifold's polynomial chart evaluated in numpy, ``u_st = -M_b (K e + D ed)``,
  ``u_in = gamma M_b Xd (E^d - E_st)``, the weighted pseudoinverse
  ``W^-1 H (H^T W^-1 H)^-1`` with ``H = dh/dx_b`` of eq. 5 differentiated by hand), added
  to the plant's trunk acceleration as ``M_b^-1 H^T u_p``; the first-order leg placement
  toward ``p_atk(E^d)`` of the attack plan (eq. 19, massless legs); the contact-force
  state machine of Fig. 5 as the Python phase (the plant mode, and ``double_on`` when
  the stance controller is on) with its switches (both spring normal forces above
  ``delta_z``; a total normal force below it; a leg stretched to ``r_atk`` past the feet
  midpoint) as terminal events, and the take-off updates (``stance_on``, the trotting
  pair, pronking's retracted legs) in Python.

The closed loop keeps ``stance_on`` and ``pair`` as states; the Python loop writes the
same values into its state vector so the two final states can be compared entry by entry.
"""

from __future__ import annotations

import numpy as np

from callback_loop import CallbackLoop, Guard
from eigengait.control.eigenmanifold_control import ModeControllerGains
from eigengait.control.eigenmanifold_gaits import gait_controller, off_mode_start
from eigengait.robots.pslip_quadruped import EPS_LENGTH

SIDES = (("h", -1), ("f", 1))


class EigenmanifoldLoop(CallbackLoop):
    """Eigenmanifold stabilisation with energy regulation (Calzolari 2023, V)."""

    method = "DOP853"

    def __init__(self, gait: str = "trot", energy: float = 14.0) -> None:
        span = (9.5, 20.0) if gait == "trot" else (10.0, 20.0)
        self.closed, self.plan, self.manifold = gait_controller(
            gait, energy=energy, manifold_energy=span
        )
        self.gait, self.gains = gait, ModeControllerGains()
        self.plant = plant = self.manifold.problem.system
        self.nx = plant.nx
        c = self.c = dict(
            zip(self.closed.parameter_names, self.closed.parameter_vector(), strict=True)
        )
        self.p = np.array([c.get(n, np.nan) for n in plant.parameter_names], dtype=float)
        self.i_atk = [
            plant.parameter_names.index(n)
            for n in ("alpha_atk_h", "r_atk_h", "alpha_atk_f", "r_atk_f")
        ]
        a_atk, r_atk = self.plan.attack(c["E_d"])
        self.alpha_atk, self.r_atk = float(a_atk), float(r_atk)
        self.M = np.array([c["m"], c["m"], c["I_b"]])
        self.K = np.array([c["K_x"], c["K_z"], c["K_phi"]])
        self.D = np.array([c["D_x"], c["D_z"], c["D_phi"]])
        self.A_inv = 1 / np.array(self.gains.A)
        self.flow = {m: plant.flow_function(m) for m in plant.mode_names}
        self.trans = {}  # (mode, name) -> (guard, reset, target)
        for i, tr in enumerate(plant.transitions):
            self.trans[(tr.source, tr.name)] = (
                plant.guard_function(i),
                plant.reset_function(i),
                tr.target,
            )
        self.u0 = plant.input_vector()
        self.chart = self.manifold.chart

    def start(self, **state: float) -> tuple[str, np.ndarray]:
        init = off_mode_start(self.plan, float(self.c["E_d"]), **state)
        s = self.closed.state_vector(init)
        return ("double_on" if s[self.nx + 4] > 0.5 else "double"), s

    # -- plant and controller pieces -----------------------------------------------------
    def plant_p(self, s: np.ndarray) -> np.ndarray:
        p = self.p.copy()
        p[self.i_atk] = s[self.nx : self.nx + 4]  # the leg states drive the touchdowns
        return p

    def legs(self, s: np.ndarray):
        """Per leg: polar coordinates, ``d(alpha, r)/dx_b``, ``J_xp`` block and the spring
        ground force (eqs. 5, 8)."""
        x, z, phi = s[0:3]
        a, k_a, k_r, r0 = (self.c[n] for n in ("a", "k_alpha", "k_r", "r0"))
        out = {}
        for j, side in SIDES:
            sx = x + side * a * np.cos(phi) - s[6 if j == "h" else 7]
            sz = z + side * a * np.sin(phi)
            alpha, r = np.arctan2(-sx, sz), np.hypot(sx, sz)
            dhip = np.array(
                [[1.0, 0.0, -side * a * np.sin(phi)], [0.0, 1.0, side * a * np.cos(phi)]]
            )
            H = np.vstack([np.array([-sz, sx]) / r**2 @ dhip, np.array([sx, sz]) / r @ dhip])
            ca_, sa = np.cos(alpha), np.sin(alpha)
            J = np.array([[r * ca_, sa], [r * sa, -ca_]])
            tau_k, f_k = -k_a * alpha, -k_r * (r - r0)
            F = np.array([-ca_ * tau_k / r - sa * f_k, ca_ * f_k - sa * tau_k / r])
            out[j] = dict(alpha=alpha, r=r, H=H, J=J, F=F)
        return out

    def mode_input(self, s: np.ndarray, legs) -> np.ndarray:
        """``u_p`` of eqs. 16-18 (weighted pseudoinverse of the trunk wrench)."""
        c, M = self.c, self.M
        mid = 0.5 * (s[6] + s[7])
        target = self.chart(s[0] - mid, s[3])
        X, Xd = target[:3] + np.array([mid, 0.0, 0.0]), target[3:]
        U_k = sum(
            0.5 * c["k_alpha"] * L["alpha"] ** 2 + 0.5 * c["k_r"] * (L["r"] - c["r0"]) ** 2
            for L in legs.values()
        )
        E_st = 0.5 * M @ s[3:6] ** 2 + c["m"] * c["g"] * s[1] + U_k  # eq. 18
        u_st = -M * (self.K * (s[0:3] - X) + self.D * (s[3:6] - Xd))
        u_in = c["gamma"] * M * Xd * (c["E_d"] - E_st)
        H = np.vstack([legs["h"]["H"], legs["f"]["H"]])
        J = np.zeros((4, 4))
        J[:2, :2], J[2:, 2:] = legs["h"]["J"], legs["f"]["J"]
        W_inv = J.T @ (self.A_inv[:, None] * J)
        return W_inv @ H @ np.linalg.solve(H.T @ W_inv @ H, u_st + u_in)

    def total_normal_forces(self, s: np.ndarray) -> tuple[float, float]:
        legs = self.legs(s)
        u_p = self.mode_input(s, legs)
        return tuple(
            float(legs[j]["F"][1] - np.linalg.solve(legs[j]["J"].T, u_p[2 * k : 2 * k + 2])[1])
            for k, (j, _) in enumerate(SIDES)
        )

    # -- the loop ------------------------------------------------------------------------
    def rhs(self, phase: str):
        mode, on = phase.removesuffix("_on"), phase.endswith("_on")
        flow, nx = self.flow[mode], self.nx
        target = np.array(2 * [self.alpha_atk, self.r_atk])
        tau = self.c["tau_leg"]

        def f(t, s):
            xd = np.array(flow(t, s[:nx], self.plant_p(s), self.u0)).ravel()
            if on:
                legs = self.legs(s)
                u_p = self.mode_input(s, legs)
                H = np.vstack([legs["h"]["H"], legs["f"]["H"]])
                xd[3:6] += (H.T @ u_p) / self.M
            return np.concatenate([xd, (target - s[nx : nx + 4]) / tau, [0.0, 0.0]])

        return f

    def _plant_guard(self, mode: str, name: str) -> Guard:
        guard, nx = self.trans[(mode, name)][0], self.nx
        return Guard(name, lambda t, s: float(guard(t, s[:nx], self.plant_p(s), self.u0)))

    def guards(self, phase: str):
        mode, on = phase.removesuffix("_on"), phase.endswith("_on")
        dz, r_atk = self.c["delta_z"], self.r_atk
        names = [n for (m, n) in self.trans if m == mode]
        out = []
        for name in names:
            if mode == "double" and name.startswith("liftoff") and on:
                k = 0 if name.endswith("h") else 1
                out.append(Guard(name, lambda t, s, k=k: self.total_normal_forces(s)[k]))
            else:
                out.append(self._plant_guard(mode, name))
        if mode in ("single_hind", "single_front"):
            j = mode[7]
            out.append(
                Guard(f"retract_{j}", lambda t, s, j=j: r_atk - self.legs(s)[j]["r"] + EPS_LENGTH)
            )
        if mode == "double":
            ahead = self.plan.direction

            def retract(t, s, j):
                mid = 0.5 * (s[6] + s[7])
                return max(r_atk - self.legs(s)[j]["r"], -ahead * (s[0] - mid))

            out += [Guard(f"retract_{j}", lambda t, s, j=j: retract(t, s, j)) for j in "hf"]
            out.append(
                Guard(
                    "stance_on",
                    lambda t, s: min(L["F"][1] for L in self.legs(s).values()) - dz,
                    "rising",
                )
            )
            if on:
                out.append(Guard("takeoff", lambda t, s: min(self.total_normal_forces(s)) - dz))
        return out

    def _takeoff(self, s: np.ndarray, stance: str, full: bool) -> np.ndarray:
        s, nx = s.copy(), self.nx
        s[nx + 4] = 0.0
        if self.gait == "pronk":
            legs = self.legs(s)
            for j in stance:
                k = nx + (0 if j == "h" else 2)
                s[k], s[k + 1] = legs[j]["alpha"], self.c["r_swing"]
        if full and self.gait == "trot":
            s[nx + 5] = 1 - s[nx + 5]
        return s

    def jump(self, phase: str, name: str, t: float, s: np.ndarray):
        mode, nx = phase.removesuffix("_on"), self.nx
        if name == "stance_on":
            s = s.copy()
            s[nx + 4] = 1.0
            return "double_on", s
        if name == "takeoff" or name.startswith("retract"):
            stance = "hf" if mode == "double" else mode[7]
            return "flight", self._takeoff(s, stance, True)
        _, reset, target = self.trans[(mode, name)]
        x = np.array(reset(t, s[:nx], self.plant_p(s), self.u0)).ravel()
        s = np.concatenate([x, s[nx:]])
        if target is None:  # fall
            return None, s
        if name.startswith("touchdown") and target == "double":
            on = min(L["F"][1] for L in self.legs(s).values()) > self.c["delta_z"]
            s[nx + 4] = float(on)
            return ("double_on" if on else "double"), s
        if name.startswith("liftoff"):
            s = self._takeoff(s, name[-1], target == "flight")
        return target, s

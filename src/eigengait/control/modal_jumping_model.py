"""The controller's internal model of a two-segment leg in stance, as SX expressions
(modal matching paper, Lakatos and Albu-Schaeffer, RA-L 2016, sections IV and V).

With the foot pinned, the joint angles ``q_j = (q1, q2)`` are a minimal set of
coordinates and the base (hip) position follows from them, ``q_b = foot - r(q_j)`` with
the leg vector ``r = foot - hip``, so ``dq_b/dq_j = -dr/dq_j``. The stance inertia in
joint coordinates is ``M_j = T^T M T`` with ``T = dq/dq_j = (-dr/dq_j ; I)`` (the
Appendix A transformation for a fully actuated single leg without artificial coordinates
``d``) and the stiffness is ``K_j = d2 U_e / dq_j2``. Its modes in base (hip) coordinates
are ``w = (dq_b/dq_j) w_j`` (eqs. 10-12).

The *mode angle* ``y(q_j)`` is the direction coordinate of the radial mode (the larger
eigenvalue of the 2x2 pencil, solved in closed form): the angle from the downward vertical
of the hip displacement line of the mode, positive when it leans forward (``+x``), i.e.
``y = atan(w_x / -w_z)``. For a massless leg it is the leg angle (foot ahead of the hip
positive). ``Z(q_j)`` is the unit row orthogonal to ``dy/dq_j`` (eq. 18), signed so that the
nullspace force ``tau_n = Z tau_j`` (eq. 20) is positive when the springs push the leg
longer (weight bearing), for a knee bent either way (``q2 > q1``: in front of the leg
axis; ``q2 < q1``: behind it, the leg of the modal matching paper's chi*).

Everything is symbolic, so the closed loop built from it is an ordinary hybrid system and
its return maps are differentiated exactly. The derivative ``dy/dq_j`` is CasADi AD of
the closed-form eigenvector, which is the Appendix B derivative (the tests compare it
with :func:`eigengait.modes.mode_derivatives`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from eigengait.errors import ModelError
from eigengait.model.hybrid import HybridSystem


@dataclass(frozen=True, eq=False)
class StanceLegModel:
    """Symbolic stance model of a two-segment leg (all SX in the plant's ``x, p`` and the
    controller's model parameters).

    Attributes
    ----------
    q_j:
        The two joint coordinates (SX entries of the plant state).
    leg:
        The leg vector ``r(q_j) = foot - hip`` (2,).
    base_jacobian:
        ``dq_b/dq_j = -dr/dq_j`` (2, 2).
    mass, stiffness:
        ``M_j(q_j)`` and ``K_j`` (2, 2) with the controller's model parameters.
    """

    q_j: ca.SX
    leg: ca.SX
    base_jacobian: ca.SX
    mass: ca.SX
    stiffness: ca.SX

    def radial_mode(self, q_j: ca.SX | None = None) -> tuple[ca.SX, ca.SX]:
        """``(lambda, w)``: the larger eigenvalue of ``lambda M_j w_j = K_j w_j`` and its
        mode in base coordinates ``w = (dq_b/dq_j) w_j`` (not normalised), at ``q_j``
        (default: the plant's joint coordinates)."""
        K, M, B = self.stiffness, self.mass, self.base_jacobian
        if q_j is not None:
            K, M, B = (ca.substitute(e, self.q_j, q_j) for e in (K, M, B))
        a = M[0, 0] * M[1, 1] - M[0, 1] ** 2
        b = -(K[0, 0] * M[1, 1] + K[1, 1] * M[0, 0] - 2 * K[0, 1] * M[0, 1])
        c = K[0, 0] * K[1, 1] - K[0, 1] ** 2
        lam = (-b + ca.sqrt(ca.fmax(b**2 - 4 * a * c, 0))) / (2 * a)
        r = K - lam * M
        w1 = ca.vertcat(-r[0, 1], r[0, 0])  # orthogonal to the first row of K - lam M
        w2 = ca.vertcat(r[1, 1], -r[1, 0])  # orthogonal to the second row
        w_j = ca.if_else(ca.sumsqr(w1) >= ca.sumsqr(w2), w1, w2)
        return lam, B @ w_j

    def mode_angle(self, q_j: ca.SX | None = None) -> ca.SX:
        """``y(q_j)``: angle of the radial mode from the downward vertical [rad]."""
        _, w = self.radial_mode(q_j)
        return ca.atan(w[0] / -w[1])

    def augmented_jacobian(self, q_j: ca.SX | None = None) -> tuple[ca.SX, ca.SX, ca.SX]:
        """``(y, dy/dq_j, Z)`` at ``q_j``: the rows of ``J_aug`` of eq. 18."""
        q = self.q_j if q_j is None else q_j
        y_sym = self.mode_angle()
        g_sym = ca.jacobian(y_sym, self.q_j)
        y, g = (ca.substitute(e, self.q_j, q) for e in (y_sym, g_sym))
        Z = ca.horzcat(-g[1], g[0]) / ca.norm_2(g)
        # a compression bends the knee further, dq ~ sign(q2 - q1) (-1, 1): tau_n > 0 then
        # for either knee direction (in front of the leg axis, q2 > q1, or behind it)
        Z = Z * ca.sign((Z[0] - Z[1]) * (q[1] - q[0]))
        return y, g, Z


def stance_leg_model(
    system: HybridSystem,
    joints: tuple[str, str] = ("q1", "q2"),
    *,
    model_params: dict[str, ca.SX] | None = None,
) -> StanceLegModel:
    """The :class:`StanceLegModel` of a free-floating leg model (such as
    :mod:`eigengait.robots.jumping_leg`) with points ``hip`` and ``foot`` in its mechanics.

    ``model_params`` maps plant parameter names to the expressions the controller uses
    instead (its model of the plant, e.g. ``{"k": k_scale * k}``).
    """
    mech = system.mechanics
    if mech is None or not {"hip", "foot"} <= set(mech.points):
        raise ModelError(
            f"{system.name}: modal jumping control needs a model with mechanics and the "
            f"points 'hip' and 'foot' (e.g. jumping_leg)"
        )
    names = [mech.q[i].name() for i in range(mech.nq)]
    for j in joints:
        if j not in names:
            raise ModelError(f"{system.name}: no coordinate {j!r} (coordinates: {names})")
    idx = [names.index(j) for j in joints]
    q_j = ca.vertcat(*(mech.q[i] for i in idx))
    leg = mech.points["foot"] - mech.points["hip"]
    dr = ca.jacobian(leg, q_j)
    B = -dr
    T = ca.SX.zeros(mech.nq, 2)
    base = [i for i in range(mech.nq) if i not in idx]
    if len(base) != 2:
        raise ModelError(
            f"{system.name}: expected two base coordinates besides {joints}, got {len(base)}"
        )
    for row, i in enumerate(base):
        T[i, :] = B[row, :]
    for col, i in enumerate(idx):
        T[i, col] = 1
    M_j = T.T @ mech.mass_matrix @ T
    K_j = ca.hessian(mech.elastic_potential, q_j)[0]
    if model_params:
        old = ca.vertcat(*(system.p[system.parameter_names.index(n)] for n in model_params))
        new = ca.vertcat(*model_params.values())
        M_j, K_j = ca.substitute(M_j, old, new), ca.substitute(K_j, old, new)
    return StanceLegModel(q_j=q_j, leg=leg, base_jacobian=B, mass=M_j, stiffness=K_j)


def match_touchdown_configuration(
    model: StanceLegModel, target_angle: ca.SX, knee_angle: ca.SX, *, iterations: int = 4
) -> ca.SX:
    """Modal matching of the touchdown configuration (eq. 18 and the recursion below it),
    unrolled for a fixed number of Newton steps with ``gamma = 1``.

    Finds ``q_j`` with ``y(q_j) = target_angle`` (the direction coordinate, so
    ``dy/dw (w_des - w)`` of eq. 17 is ``target_angle - y``) while the nullspace row keeps
    ``Z (q_des - q_j) = 0`` with ``q_des`` the leg along the target line with the knee
    bent by ``knee_angle`` (for this leg ``q2 - q1`` is the knee angle and the leg angle
    is ``-(q1 + q2)/2``). The start is ``q_des`` itself, so the result depends on the
    target only (no memory of the previous stride). Returns ``q_j`` (2,).
    DEPARTURE: a fixed iteration count instead of a tolerance, so the map stays one
    smooth expression; the tests check the residual ``|y - target|``.
    """
    if iterations < 1:
        raise ModelError(f"iterations must be at least 1, got {iterations}")
    q_des = ca.vertcat(-target_angle - knee_angle / 2, -target_angle + knee_angle / 2)
    q = q_des
    for _ in range(iterations):
        y, g, Z = model.augmented_jacobian(q)
        J_aug = ca.vertcat(g, Z)
        rhs = ca.vertcat(target_angle - y, Z @ (q_des - q))
        q = q + ca.solve(J_aug, rhs)
    return q

"""Contacts: rigid point constraints, impact maps and compliant ground.

Rigid stance (modal matching paper, eqs. 3-9; trotting paper eq. 1-3): with contact
Jacobian ``J = d phi / dq`` of the constrained foot coordinates,

    [ M   J^T ] [ qdd    ]   [ Q - h       ]
    [ J   0   ] [ -lam   ] = [ -Jd qd      ]

so ``lam`` is the contact force acting on the robot (positive normal component pushes
it up). Lift-off happens when the normal component of ``lam`` reaches zero.

A perfectly plastic impact (trotting paper eq. 2) maps ``qd-`` to
``qd+ = (I - M^-1 J^T (J M^-1 J^T)^-1 J) qd-``.

Compliant ground: a spring-damper normal force active while the point is below the
ground, ``Fz = max(0, -k z - d zd)`` for ``z < 0``, and a smooth Coulomb friction
``Fx = -mu Fz tanh(xd / v_eps)``.
"""

from __future__ import annotations

import casadi as ca


def constrained_dynamics(M, h, Q, J, Jd_qd) -> tuple[ca.SX, ca.SX]:
    """Accelerations ``qdd`` and constraint forces ``lam`` of a rigidly constrained tree."""
    nq, nc = M.shape[0], J.shape[0]
    kkt = ca.vertcat(ca.horzcat(M, J.T), ca.horzcat(J, ca.SX.zeros(nc, nc)))
    rhs = ca.vertcat(Q - h, -Jd_qd)
    sol = ca.solve(kkt, rhs)
    return sol[:nq], -sol[nq:]


def constraint_velocity_term(J, q, qd) -> ca.SX:
    """``Jd qd`` for a Jacobian expression ``J(q)``."""
    return ca.jtimes(J @ qd, q, qd)


def impact_map(M, J, qd) -> ca.SX:
    """Post-impact velocities of a perfectly plastic impact on the constraint ``J``."""
    Minv_Jt = ca.solve(M, J.T)
    return qd - Minv_Jt @ ca.solve(J @ Minv_Jt, J @ qd)


def compliant_ground_force(z, xd, zd, *, k, d, mu, v_eps=1e-3) -> ca.SX:
    """Force ``(Fx, Fz)`` of a spring-damper ground with smooth friction on a point at
    height ``z`` moving with ``(xd, zd)``; zero above the ground and never pulling."""
    fz = ca.if_else(z < 0, ca.fmax(0, -k * z - d * zd), 0)
    fx = -mu * fz * ca.tanh(xd / v_eps)
    return ca.vertcat(fx, fz)

"""Constrained stance dynamics with artificial coordinates ``d`` (modal matching paper,
section III-C, eqs. 3-9 and Appendix A).

A free-floating model with coordinates ``q = (q_b, q_j)`` (base and joints) is put in
stance by pinning contact points. The ``n_j`` constraints ``phi(q_b, d, q_j) = 0`` (eq. 3)
are solved for the joints, so the task coordinates ``x = (q_b, d)`` (``dim q_b + dim d =
dim q_j``) parametrise the stance. With the constrained Jacobians (Appendix A)

    Phi_jb = (dphi/dq_j)^-1 dphi/dq_b,    Phi_jd = (dphi/dq_j)^-1 dphi/dd,

a displacement of ``x`` moves the joints by ``dq_j = -(Phi_jb dq_b + Phi_jd dd)``, so with
``T = dq/dx = [[I, 0], [-Phi_jb, -Phi_jd]]`` the stance inertia and stiffness are
``Mbar = T^T M T`` and ``Kbar = T^T K T``. Written in blocks these are the formulas of
Appendix A (``Mbar_bb = M_bb - M_bj Phi_jb - Phi_jb^T M_bj^T + Phi_jb^T M_jj Phi_jb``,
..., ``Kbar_bb = Phi_jb^T K Phi_jb``, ...); :func:`appendix_a_blocks` evaluates them
literally and the tests check the two forms against each other.

Contacts are planar points (two constraints each). :meth:`ConstrainedStance.from_contacts`
pins the first contact and, for every further contact ``k``, constrains the displacement
``p_k - p_1`` relative to its value at the anchor; its first ``n_d`` components (``x``
then ``z`` of contact 2, then of contact 3, ...) are relaxed by the artificial
coordinates ``d``: ``p_k - p_1 - (a_k - a_1) - S_k d = 0``. DEPARTURE: the paper leaves
the choice of ``d`` to the user ("relaxes n_j - n_b constraints"); any other choice can be
given as ``ConstrainedStance(q, base, joints, d, phi, anchor)`` directly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from eigengait.errors import ModelError, unknown_name
from eigengait.model.hybrid import HybridSystem


@dataclass(frozen=True)
class Stance:
    """Which contact points are pinned in stance and which coordinates form the base.

    ``contacts``: names of ``system.mechanics.points``; ``base``: names of the base
    coordinates ``q_b`` (default: the first ``nq - 2 len(contacts)`` coordinates).
    """

    contacts: tuple[str, ...] = ("foot",)
    base: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if isinstance(self.contacts, str) or not self.contacts:
            raise TypeError(
                f"Stance.contacts must be a non-empty tuple of point names, got {self.contacts!r}"
            )
        if isinstance(self.base, str):
            raise TypeError(f"Stance.base must be a tuple of coordinate names, got {self.base!r}")
        object.__setattr__(self, "contacts", tuple(self.contacts))
        if self.base is not None:
            object.__setattr__(self, "base", tuple(self.base))

    @property
    def label(self) -> str:
        return "stance:" + "+".join(self.contacts)


@dataclass(frozen=True, eq=False)
class ConstrainedStance:
    """The constraint ``phi(q, d; anchor) = 0`` of a stance (eq. 3) and its Appendix A
    transformation.

    Attributes
    ----------
    q:
        Generalized coordinates of the free-floating model (``nq`` SX symbols).
    base, joints:
        Indices of ``q_b`` and ``q_j`` in ``q`` (``len(joints) = n_j`` constraints).
    d:
        Artificial coordinates (``n_d = n_j - n_b`` SX symbols, possibly empty).
    phi:
        Constraint expression (``n_j``), zero at the anchor.
    anchor:
        Symbols of the contact anchor positions (the value of the contact points at the
        start of the stance); derivatives of ``phi`` do not depend on them.
    """

    q: ca.SX
    base: tuple[int, ...]
    joints: tuple[int, ...]
    d: ca.SX
    phi: ca.SX
    anchor: ca.SX
    contact_points: ca.SX | None = None
    label: str = "stance"

    def __post_init__(self) -> None:
        nq, nb, nj, nd = self.q.numel(), len(self.base), len(self.joints), self.d.numel()
        if sorted(self.base + self.joints) != list(range(nq)):
            raise ModelError(
                f"stance: base {self.base} and joints {self.joints} must split the {nq} coordinates"
            )
        if self.phi.numel() != nj or nb + nd != nj:
            raise ModelError(
                f"stance: need n_j = {nj} constraints and dim(q_b) + dim(d) = "
                f"n_j, got {self.phi.numel()} constraints, n_b = {nb}, n_d = {nd}"
            )

    @classmethod
    def from_contacts(cls, system: HybridSystem, stance: Stance) -> ConstrainedStance:
        """Pin ``stance.contacts`` of ``system.mechanics`` (see the module docstring)."""
        mech = system.mechanics
        if mech is None:
            raise ModelError(f"{system.name} has no Mechanics; a stance needs its points")
        names = [mech.q[i].name() for i in range(mech.nq)]
        for c in stance.contacts:
            if c not in mech.points:
                raise unknown_name("contact point", c, mech.points)
        nc, nq = len(stance.contacts), mech.nq
        nj = 2 * nc
        if stance.base is None:
            base = tuple(range(nq - nj))
        else:
            for b in stance.base:
                if b not in names:
                    raise unknown_name("base coordinate", b, names)
            base = tuple(names.index(b) for b in stance.base)
        joints = tuple(i for i in range(nq) if i not in base)
        if len(joints) != nj:
            raise ModelError(
                f"{system.name}: {nc} pinned contact(s) give {nj} constraints, so the stance "
                f"needs {nj} joint coordinates, but {len(joints)} remain after the base "
                f"{[names[i] for i in base]}; choose Stance(base=...) or other contacts"
            )
        nd = nj - len(base)
        if nd < 0 or nd > 2 * (nc - 1):
            raise ModelError(
                f"{system.name}: {len(base)} base coordinates and {nc} contact(s) need "
                f"{nd} artificial coordinates d, but only {2 * (nc - 1)} relative contact "
                f"components can be relaxed"
            )
        d = ca.SX.sym("d", nd)
        anchor = ca.SX.sym("anchor", nj)
        pts = [ca.SX(mech.points[c]) for c in stance.contacts]
        rows = [pts[0] - anchor[0:2]]
        k = 0
        for i, p in enumerate(pts[1:], start=1):
            rel = p - pts[0] - (anchor[2 * i : 2 * i + 2] - anchor[0:2])
            comps = []
            for c in range(2):
                comps.append(rel[c] - d[k] if k < nd else rel[c])
                k += 1
            rows.append(ca.vertcat(*comps))
        return cls(
            ca.SX(mech.q),
            base,
            joints,
            d,
            ca.vertcat(*rows),
            anchor,
            ca.vertcat(*pts),
            stance.label,
        )

    # -- Appendix A ------------------------------------------------------------------------
    @property
    def n_x(self) -> int:
        return len(self.base) + self.d.numel()

    def constrained_jacobians(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        """``(dphi/dq_j, Phi_jb, Phi_jd)`` (Appendix A), SX in ``q`` and ``d``."""
        dphi = ca.jacobian(self.phi, self.q)
        A_j = dphi[:, list(self.joints)]
        A_b = dphi[:, list(self.base)] if self.base else ca.SX(len(self.joints), 0)
        A_d = ca.jacobian(self.phi, self.d) if self.d.numel() else ca.SX(len(self.joints), 0)
        inv = ca.inv(A_j) if A_j.shape[0] <= 3 else ca.solve(A_j, ca.SX.eye(A_j.shape[0]))
        return A_j, inv @ A_b, inv @ A_d

    def transform(self) -> ca.SX:
        """``T = dq/dx`` (``nq x n_x``, rows in the order of ``q``, columns ``(q_b, d)``)."""
        _, P_b, P_d = self.constrained_jacobians()
        nq, nb, nd = self.q.numel(), len(self.base), self.d.numel()
        T = ca.SX.zeros(nq, nb + nd)
        for col, i in enumerate(self.base):
            T[i, col] = 1
        for row, i in enumerate(self.joints):
            for col in range(nb):
                T[i, col] = -P_b[row, col]
            for col in range(nd):
                T[i, nb + col] = -P_d[row, col]
        return T

    def pencil(self, M: ca.SX, K: ca.SX) -> tuple[ca.SX, ca.SX]:
        """``(Mbar, Kbar) = (T^T M T, T^T K T)`` for full-coordinate ``M``, ``K``."""
        T = self.transform()
        return T.T @ M @ T, T.T @ K @ T

    def variables(self) -> ca.SX:
        """The modal matching variables ``z = (x, q_j) = (q_b, d, q_j)`` (eq. 17)."""
        q = self.q
        return ca.vertcat(*(q[i] for i in self.base), self.d, *(q[i] for i in self.joints))


def appendix_a_blocks(
    M: ca.SX, K_jj: ca.SX, P_b: ca.SX, P_d: ca.SX, base: Sequence[int], joints: Sequence[int]
) -> tuple[ca.SX, ca.SX]:
    """``(Mbar, Kbar)`` from the block formulas of Appendix A as printed.

    ``M`` is the free-floating inertia (nq x nq), ``K_jj`` the joint stiffness
    (n_j x n_j), ``P_b = Phi_jb``, ``P_d = Phi_jd``.
    """
    b, j = list(base), list(joints)
    M_bb, M_bj, M_jj = M[b, b], M[b, j], M[j, j]
    Mbb = M_bb - M_bj @ P_b - P_b.T @ M_bj.T + P_b.T @ M_jj @ P_b
    Mbd = -M_bj @ P_d + P_b.T @ M_jj @ P_d
    Mdd = P_d.T @ M_jj @ P_d
    Kbb, Kbd, Kdd = P_b.T @ K_jj @ P_b, P_b.T @ K_jj @ P_d, P_d.T @ K_jj @ P_d
    Mbar = ca.vertcat(ca.horzcat(Mbb, Mbd), ca.horzcat(Mbd.T, Mdd))
    Kbar = ca.vertcat(ca.horzcat(Kbb, Kbd), ca.horzcat(Kbd.T, Kdd))
    return Mbar, Kbar

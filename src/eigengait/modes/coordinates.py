"""Modal coordinates ``q = q0 + W z`` and the dynamics in them (eigenmodes paper, Remark 2,
eqs. 14-17).

With a constant modal matrix ``W`` (eq. 12 or 22) the dynamics (1) become

    Mhat(z) zdd + dU_e/dz^T = -bhat(z, zd)                                   (14)
    Mhat(z)     = W^T M(q) W                                                  (15)
    dU_e/dz^T   = W^T dU_e/dq^T |_(q = q0 + W z)                              (16)
    bhat(z, zd) = W^T (C(q, qd) W zd + dU_g/dq^T),   qd = W zd                (17)

All terms are returned symbolically (CasADi SX in ``z``, ``zd``, the parameters ``p``, the
inputs ``u`` and the remaining states) and as compiled Functions. ``W`` may be a numeric
matrix or an SX expression in the model's parameters (e.g. eq. 22 in ``beta``). The paper
writes ``z = W^-1 q`` (``q0 = 0``); ``q0`` shifts the origin, e.g. to an equilibrium.

``C(q, qd) qd`` is the Coriolis/centrifugal force of ``M(q)``:
``(dM/dq qd) qd - d(qd^T M qd / 2)/dq`` (:func:`coriolis_force`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from eigengait.errors import ModelError
from eigengait.model.hybrid import HybridSystem
from eigengait.model.mechanics import Mechanics


def coriolis_force(mech: Mechanics) -> ca.SX:
    """``C(q, qd) qd`` (nq) of the mechanics' mass matrix (Lagrangian velocity terms)."""
    M, q, qd = mech.mass_matrix, mech.q, mech.qd
    return ca.jacobian(M @ qd, q) @ qd - ca.gradient(0.5 * qd.T @ M @ qd, q)


def bias_force(mech: Mechanics) -> ca.SX:
    """``b(q, qd) = C(q, qd) qd + dU_g/dq^T`` (eigenmodes paper eq. 2)."""
    return coriolis_force(mech) + ca.gradient(mech.gravity_potential, mech.q)


def _rest_states(system: HybridSystem) -> tuple[tuple[int, ...], ca.SX]:
    mech = system.mechanics
    used = {mech.q[i].name() for i in range(mech.nq)} | {mech.qd[i].name() for i in range(mech.nq)}
    idx = tuple(i for i, n in enumerate(system.state_names) if n not in used)
    return idx, (ca.vertcat(*(system.x[i] for i in idx)) if idx else ca.SX(0, 1))


@dataclass(frozen=True, eq=False)
class ModalDynamics:
    """The terms of eqs. 14-17 in the modal coordinates ``z`` (see the module docstring).

    Attributes
    ----------
    W, q0:
        Modal matrix (``nq x nq``, numeric or SX in ``p``) and origin (``nq``).
    z, zd:
        Modal coordinates and velocities (SX symbols).
    inertia:
        ``Mhat(z)`` (eq. 15).
    elastic_force:
        ``W^T dU_e/dq`` at ``q0 + W z`` (eq. 16).
    coriolis_force, gravity_force:
        The two parts of ``bhat`` (eq. 17): ``W^T C W zd`` and ``W^T dU_g/dq``.
    """

    system: HybridSystem
    W: np.ndarray | ca.SX
    q0: np.ndarray
    z: ca.SX
    zd: ca.SX
    rest: ca.SX
    rest_index: tuple[int, ...]
    inertia: ca.SX
    elastic_force: ca.SX
    coriolis_force: ca.SX
    gravity_force: ca.SX

    @property
    def bias(self) -> ca.SX:
        """``bhat(z, zd)`` of eq. 17."""
        return self.coriolis_force + self.gravity_force

    @property
    def acceleration(self) -> ca.SX:
        """``zdd`` solving eq. 14."""
        return ca.solve(self.inertia, -self.elastic_force - self.bias)

    @functools.cache  # noqa: B019 - immutable; the cache lives as long as the object
    def function(self, name: str) -> ca.Function:
        """Compiled ``(z, zd, rest, p, u) -> term`` for ``name`` in ``"inertia"``,
        ``"elastic_force"``, ``"coriolis_force"``, ``"gravity_force"``, ``"bias"``,
        ``"acceleration"``."""
        valid = (
            "inertia",
            "elastic_force",
            "coriolis_force",
            "gravity_force",
            "bias",
            "acceleration",
        )
        if name not in valid:
            raise ModelError(f"unknown modal term {name!r}; valid: {', '.join(valid)}")
        sys_ = self.system
        return ca.Function(
            f"modal_{name}",
            [self.z, self.zd, self.rest, sys_.p, sys_.u],
            [getattr(self, name)],
            ["z", "zd", "rest", "p", "u"],
            [name],
        )

    def evaluate(
        self, name: str, z, zd=None, *, params=None, inputs=None, state=None
    ) -> np.ndarray:
        """Numeric value of a term at ``(z, zd)`` (``zd`` default zero)."""
        sys_ = self.system
        n = self.z.numel()
        zd = np.zeros(n) if zd is None else zd
        x = sys_.state_vector(state)
        out = self.function(name)(
            z,
            zd,
            x[list(self.rest_index)],
            sys_.parameter_vector(params),
            sys_.input_vector(inputs),
        )
        val = np.array(out)
        return val.ravel() if val.shape[1] == 1 else val


def modal_dynamics(system: HybridSystem, W, *, q0=None) -> ModalDynamics:
    """The dynamics of ``system`` in modal coordinates ``q = q0 + W z`` (eqs. 14-17).

    ``W``: ``(nq, nq)`` invertible modal matrix (numpy, or SX in the model's parameters);
    ``q0``: origin (default zeros).
    """
    mech = system.mechanics
    if mech is None:
        raise ModelError(
            f"{system.name} has no Mechanics; modal coordinates need M(q) and the potentials"
        )
    n = mech.nq
    if isinstance(W, ca.SX | ca.DM):
        Wsx = ca.SX(W)
        free = {s.name() for s in ca.symvar(Wsx)} - set(system.parameter_names)
        if free:
            raise ModelError(f"W may only use the model's parameters, it uses {sorted(free)}")
        W_out = Wsx
    else:
        W_np = np.asarray(W, dtype=float)
        if W_np.shape != (n, n) or not np.all(np.isfinite(W_np)):
            raise ModelError(f"W must be a finite ({n}, {n}) matrix, got shape {W_np.shape}")
        if abs(np.linalg.det(W_np)) < 1e-12 * max(np.abs(W_np).max(), 1.0) ** n:
            raise ModelError("W is singular: its columns must be linearly independent")
        Wsx, W_out = ca.SX(ca.DM(W_np)), W_np
    if Wsx.shape != (n, n):
        raise ModelError(f"W must be ({n}, {n}), got {Wsx.shape}")
    q0 = np.zeros(n) if q0 is None else np.asarray(q0, dtype=float).ravel()
    if q0.size != n:
        raise ModelError(f"q0 must have {n} entries, got {q0.size}")
    z, zd = ca.SX.sym("z", n), ca.SX.sym("zd", n)
    q_of_z, qd_of_z = ca.DM(q0) + Wsx @ z, Wsx @ zd
    old = ca.vertcat(mech.q, mech.qd)
    new = ca.vertcat(q_of_z, qd_of_z)
    terms = [
        mech.mass_matrix,
        ca.gradient(mech.elastic_potential, mech.q),
        coriolis_force(mech),
        ca.gradient(mech.gravity_potential, mech.q),
    ]
    M, dUe, c, dUg = ca.substitute(terms, [old], [new])
    rest_index, rest = _rest_states(system)
    return ModalDynamics(
        system=system,
        W=W_out,
        q0=q0,
        z=z,
        zd=zd,
        rest=rest,
        rest_index=rest_index,
        inertia=Wsx.T @ M @ Wsx,
        elastic_force=Wsx.T @ dUe,
        coriolis_force=Wsx.T @ c,
        gravity_force=Wsx.T @ dUg,
    )

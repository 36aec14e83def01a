"""Eigenvectors of nonlinear dynamics: the test of Definition 1 and the invariance of the
set W of Definition 2 (eigenmodes paper, section III-C).

Definition 1 (eq. 7): a constant ``w`` is an eigenvector of ``M(q) qdd + b(q, qd) =
-dU_e/dq`` at the equilibrium ``q0`` if for every ``(z, zd)`` some acceleration amplitude
``zdd`` satisfies

    -M(q0 + w z) w zdd = b(q0 + w z, w zd) + dU_e/dq |_(q0 + w z).

:func:`eigenvector_residual` measures how far this is from true on a grid of ``(z, zd)``:
with ``a = M w`` and ``c = b + dU_e/dq^T`` the least-squares ``zdd = -a^T c / a^T a``
leaves the residual ``|c + a zdd|`` (zero for an eigenvector). ``q0`` may be any point of
the candidate line ``q0 + w z`` (the definition takes it at an equilibrium; the residual
at ``z = zd = 0`` is then zero and ``equilibrium_residual = |dU_e/dq + dU_g/dq|(q0)``
says how close ``q0`` is to one).

Definition 2: ``W = {(q, qd) | Wbar^T (q - q0) = 0, Wbar^T qd = 0}`` with ``Wbar`` a basis
of ``ker(w^T)``. :func:`mode_distance` gives the distance of a simulated motion from W
over time and :func:`simulate_on_mode` starts a motion in W and measures it (Fig. 4).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence

import casadi as ca
import numpy as np
import scipy.linalg

from eigengait.errors import ModelError
from eigengait.model.hybrid import HybridSystem
from eigengait.modes.coordinates import _rest_states, bias_force
from eigengait.modes.results import InvarianceResult, ModeDistance
from eigengait.sim import SimOptions, Trajectory, simulate


@functools.lru_cache(maxsize=32)
def _residual_function(system: HybridSystem) -> ca.Function:
    """``(z, zd, w, q0, rest, p, u) -> (r, |c|, zdd)`` of Definition 1 (``r``: the
    residual force vector, ``n``)."""
    mech = system.mechanics
    n = mech.nq
    z, zd = ca.SX.sym("z"), ca.SX.sym("zd")
    w, q0 = ca.SX.sym("w", n), ca.SX.sym("q0", n)
    terms = [mech.mass_matrix, bias_force(mech), ca.gradient(mech.elastic_potential, mech.q)]
    M, b, dUe = ca.substitute(
        terms, [ca.vertcat(mech.q, mech.qd)], [ca.vertcat(q0 + w * z, w * zd)]
    )
    a, c = M @ w, b + dUe
    zdd = -(a.T @ c) / (a.T @ a)
    r = c + a * zdd
    _, rest = _rest_states(system)
    return ca.Function(
        "definition1_residual", [z, zd, w, q0, rest, system.p, system.u], [r, ca.norm_2(c), zdd]
    )


@functools.lru_cache(maxsize=32)
def _equilibrium_function(system: HybridSystem) -> ca.Function:
    mech = system.mechanics
    _, rest = _rest_states(system)
    U = mech.elastic_potential + mech.gravity_potential
    x_q = ca.vertcat(mech.q)
    return ca.Function("static_force", [x_q, rest, system.p, system.u], [ca.gradient(U, mech.q)])


def _check(system: HybridSystem, w, q0) -> tuple[np.ndarray, np.ndarray, int]:
    if system.mechanics is None:
        raise ModelError(f"{system.name} has no Mechanics; Definition 1 needs M(q), b, U_e")
    n = system.mechanics.nq
    w = np.asarray(w, dtype=float).ravel()
    q0 = np.asarray(q0, dtype=float).ravel()
    if w.size != n or q0.size != n:
        raise ModelError(
            f"w and q0 must have {n} entries (the coordinates of "
            f"{system.name}), got {w.size} and {q0.size}"
        )
    if not np.all(np.isfinite(w)) or np.linalg.norm(w) == 0:
        raise ModelError(f"w must be a finite nonzero vector, got {w}")
    return w, q0, n


def _q_index(system: HybridSystem) -> tuple[list[int], list[int]]:
    mech = system.mechanics
    names = system.state_names
    return (
        [names.index(mech.q[i].name()) for i in range(mech.nq)],
        [names.index(mech.qd[i].name()) for i in range(mech.nq)],
    )


def eigenvector_residual(
    system: HybridSystem,
    w: Sequence[float],
    q0: Sequence[float],
    *,
    z: Sequence[float],
    zd: Sequence[float],
    params: Mapping[str, float] | None = None,
    inputs: Mapping[str, float] | None = None,
    state: Mapping[str, float] | None = None,
) -> InvarianceResult:
    """The residual of Definition 1 (eq. 7) for the direction ``w`` through ``q0`` on the
    grid ``z x zd`` (see the module docstring); arrays ``(len(z), len(zd))``."""
    w, q0, _ = _check(system, w, q0)
    z, zd = np.asarray(z, float).ravel(), np.asarray(zd, float).ravel()
    Z, ZD = np.meshgrid(z, zd, indexing="ij")
    x = system.state_vector(state)
    rest_index, _ = _rest_states(system)
    rest = x[list(rest_index)]
    p, u = system.parameter_vector(params), system.input_vector(inputs)
    fn = _residual_function(system).map(Z.size)
    rv, c, zdd = fn(Z.ravel()[None, :], ZD.ravel()[None, :], w, q0, rest, p, u)
    r = np.linalg.norm(np.array(rv), axis=0).reshape(Z.shape)
    c, zdd = (np.array(o).ravel().reshape(Z.shape) for o in (c, zdd))
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.where(c > 0, r / np.where(c > 0, c, 1.0), 0.0)
    eq = float(np.linalg.norm(np.array(_equilibrium_function(system)(q0, rest, p, u))))
    return InvarianceResult(
        model=system.name,
        w=w,
        q0=q0,
        z=z,
        zd=zd,
        residual=r,
        relative=rel,
        zdd=zdd,
        equilibrium_residual=eq,
    )


def mode_distance(
    traj: Trajectory,
    w: Sequence[float],
    q0: Sequence[float],
    *,
    W: np.ndarray | None = None,
    label: str = "",
) -> ModeDistance:
    """Distance of the trajectory ``traj`` from the set W of Definition 2 for the
    direction ``w`` through ``q0``; with a modal matrix ``W`` also ``z = W^-1 q``."""
    system = traj.system
    w, q0, n = _check(system, w, q0)
    iq, iqd = _q_index(system)
    q, qd = traj.x[:, iq], traj.x[:, iqd]
    Wbar = scipy.linalg.null_space(w[None, :])  # orthonormal basis of ker(w^T)
    dist_q = np.linalg.norm((q - q0) @ Wbar, axis=1)
    dist_qd = np.linalg.norm(qd @ Wbar, axis=1)
    sv = np.linalg.svd(q - q.mean(axis=0), compute_uv=False)
    straight = float(np.sqrt(np.sum(sv[1:] ** 2)) / sv[0]) if sv[0] > 0 else 0.0
    z = zdot = None
    if W is not None:
        W = np.asarray(W, dtype=float)
        if W.shape != (n, n):
            raise ModelError(f"W must be ({n}, {n}), got {W.shape}")
        z, zdot = np.linalg.solve(W, q.T).T, np.linalg.solve(W, qd.T).T
    return ModeDistance(
        model=system.name,
        w=w,
        q0=q0,
        t=traj.t.copy(),
        q=q,
        qd=qd,
        distance_q=dist_q,
        distance_qd=dist_qd,
        amplitude=(q - q0) @ w / (w @ w),
        straightness=straight,
        W=W,
        z=z,
        zd=zdot,
        label=label,
    )


def simulate_on_mode(
    system: HybridSystem,
    w: Sequence[float],
    q0: Sequence[float],
    z0: float,
    zd0: float = 0.0,
    *,
    t_final: float,
    params: Mapping[str, float] | None = None,
    inputs: Mapping[str, float] | None = None,
    state: Mapping[str, float] | None = None,
    mode: str | None = None,
    W: np.ndarray | None = None,
    options: SimOptions | None = None,
    label: str = "",
) -> tuple[Trajectory, ModeDistance]:
    """Simulate from ``q = q0 + w z0``, ``qd = w zd0`` (a point of W) for ``t_final`` and
    measure the distance from W (:func:`mode_distance`). Returns ``(trajectory,
    distance)``."""
    w, q0, _ = _check(system, w, q0)
    iq, iqd = _q_index(system)
    init = dict(state or {})
    for i, j, qi, qdi in zip(iq, iqd, q0 + w * z0, w * zd0, strict=True):
        init[system.state_names[i]] = float(qi)
        init[system.state_names[j]] = float(qdi)
    traj = simulate(
        system,
        init,
        params=params,
        inputs=inputs,
        mode=mode,
        t_final=t_final,
        options=options or SimOptions(rtol=1e-11, atol=1e-11),
    )
    return traj, mode_distance(traj, w, q0, W=W, label=label)

"""Derivatives of generalized eigenvalues and eigenvectors (modal matching paper,
Appendix B, eqs. 24-26), and the direction coordinates ``y(w)``.

For ``lambda M w = K w`` with ``w^T w = 1`` and all matrices functions of ``z``,
differentiating gives (eq. 24) ``(K - lambda M) dw = dlambda M w - (dK - lambda dM) w``;
``w^T`` from the left gives (eq. 25) ``dlambda = w^T (dK - lambda dM) w / (w^T M w)`` and
substituting back (eq. 26) ``(K - lambda M) dw = (M w w^T / (w^T M w) - I)(dK - lambda
dM) w``. ``K - lambda M`` is singular (its null vector is ``w``), so one equation is
replaced by the derivative of the normalisation, ``w^T dw = 0`` (``w^T M dw = -w^T dM w /
2`` for mass normalisation). The replaced row is the one of the largest ``|w_r|``: the
removed row is then a combination of the others and the system is regular.

Three independent ways to the same numbers, all behind :func:`mode_derivatives`:

* ``"closed_form"``: the equations above, with ``dM/dz``, ``dK/dz`` from CasADi AD of the
  pencil;
* ``"ad"``: CasADi AD of the eigen-solve itself, a Newton ``rootfinder`` on ``((K - lambda
  M) w, (w^T w - 1)/2) = 0`` differentiated by CasADi (implicit function theorem);
* ``"fd"``: fourth-order central differences of :func:`scipy.linalg.eigh` solutions.

Direction coordinates (eigenmodes paper Appendix, modal matching paper eq. 15): the
normalisation makes ``dw/dz`` rank deficient; ``y(w)`` in ``R^(n-1)`` describes only the
direction. For ``n = 2`` ``y`` is the signed angle from a reference direction, otherwise
the gnomonic chart ``y = B^T w / (r^T w)`` (``B`` an orthonormal basis of ``r``'s
complement); both vanish exactly when ``w`` is along ``r``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import casadi as ca
import numpy as np
import scipy.linalg

from eigengait.errors import ModelError, unknown_name
from eigengait.model.hybrid import HybridSystem
from eigengait.modes.linear import ModeOptions, generalized_modes, select_mode, unit
from eigengait.modes.pencil import ModalPencil, modal_pencil
from eigengait.modes.results import ModeDerivatives

GAP_TOL = 1e-8  # relative eigenvalue gap below which an eigenvalue counts as repeated


def check_simple(lam: np.ndarray, k: int, gap_tol: float = GAP_TOL) -> None:
    """Raise :class:`ModelError` if eigenvalue ``k`` of ``lam`` is repeated."""
    others = np.delete(lam, k)
    if others.size == 0:
        return
    gap = np.min(np.abs(others - lam[k]))
    if gap <= gap_tol * max(np.abs(lam).max(), 1e-300):
        raise ModelError(
            f"eigenvalue {k} ({lam[k]:.12g}) is repeated (gap {gap:.3g} to the nearest "
            f"other eigenvalue): its eigenvector is not unique and has no derivative; "
            f"choose another configuration or mode"
        )


def eigenpair_derivative(
    K, M, dK, dM, lam: float, w, *, normalize: str = "unit"
) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form derivatives of one eigenpair (Appendix B, eqs. 25-26).

    ``K``, ``M`` ``(n, n)``; ``dK``, ``dM`` ``(nz, n, n)`` with ``dK[i] = dK/dz_i``;
    ``(lam, w)`` the eigenpair (``w`` normalised as ``normalize`` says). Returns
    ``(dlam (nz,), dw (n, nz))``.
    """
    K, M, w = np.asarray(K, float), np.asarray(M, float), np.asarray(w, float)
    dK, dM = np.asarray(dK, float), np.asarray(dM, float)
    n, nz = w.size, dK.shape[0]
    Mw = M @ w
    wMw = w @ Mw
    A = K - lam * M
    r = int(np.argmax(np.abs(w)))
    A[r] = w if normalize == "unit" else Mw
    P = np.outer(Mw, w) / wMw - np.eye(n)
    dlam, dw = np.empty(nz), np.empty((n, nz))
    for i in range(nz):
        G = dK[i] - lam * dM[i]
        dlam[i] = w @ G @ w / wMw  # eq. 25
        rhs = P @ G @ w  # eq. 26
        rhs[r] = 0.0 if normalize == "unit" else -0.5 * w @ dM[i] @ w
        dw[:, i] = np.linalg.solve(A, rhs)
    return dlam, dw


def eigenpair_derivative_ad(
    pencil_fn: ca.Function, z0, lam0: float, w0, *, normalize: str = "unit"
) -> tuple[np.ndarray, np.ndarray]:
    """Derivatives by CasADi AD of the eigen-solve: a Newton ``rootfinder`` on
    ``((K(z) - lambda M(z)) w, normalisation) = 0`` started at ``(w0, lam0)``, its
    solution differentiated by CasADi. ``pencil_fn`` maps ``z -> (M, K)``. Returns
    ``(dlam (nz,), dw (n, nz))``."""
    n, z0 = len(w0), np.asarray(z0, float).ravel()
    v, z = ca.MX.sym("v", n + 1), ca.MX.sym("z", z0.size)
    M, K = pencil_fn(z)
    w, lam = v[:n], v[n]
    norm = w.T @ w if normalize == "unit" else w.T @ M @ w
    F = ca.Function("eig_residual", [v, z], [ca.vertcat((K - lam * M) @ w, 0.5 * (norm - 1))])
    solver = ca.rootfinder(
        "eig_solve", "newton", F, {"abstol": 1e-15, "max_iter": 50, "error_on_fail": True}
    )
    v0, zs = ca.MX.sym("v0", n + 1), ca.MX.sym("zs", z0.size)
    sol = solver(v0, zs)
    jac = ca.Function("eig_jac", [v0, zs], [ca.jacobian(sol, zs)])
    J = np.array(jac(np.concatenate([w0, [lam0]]), z0))
    return J[n], J[:n]


def eigenpair_derivative_fd(
    pencil_fn, z0, lam0: float, w0, *, normalize: str = "unit", h: float = 1e-4
) -> tuple[np.ndarray, np.ndarray]:
    """Fourth-order central differences of numeric eigen-solves. ``pencil_fn`` maps a
    numpy ``z`` to ``(M, K)``; the mode is followed by closeness to ``w0`` and its sign
    aligned. Step ``e_i = h max(|z_i|, 1e-3)`` (relative for parameters such as small
    inertias). Returns ``(dlam (nz,), dw (n, nz))``."""
    z0, w0 = np.asarray(z0, float).ravel(), np.asarray(w0, float)
    opts = ModeOptions(normalize=normalize, stiffness="any")

    def solve(z):
        M, K = (np.asarray(a, float) for a in pencil_fn(z))
        lam, W = generalized_modes(K, M, options=opts)
        k, w = select_mode(W, w0)
        return lam[k], w

    dlam, dw = np.empty(z0.size), np.empty((w0.size, z0.size))
    for i in range(z0.size):
        e = np.zeros_like(z0)
        e[i] = h * max(abs(z0[i]), 1e-3)
        vals = [solve(z0 + s * e) for s in (2, 1, -1, -2)]
        coef = np.array([-1.0, 8.0, -8.0, 1.0]) / (12 * e[i])
        dlam[i] = sum(c * v[0] for c, v in zip(coef, vals, strict=True))
        dw[:, i] = sum(c * v[1] for c, v in zip(coef, vals, strict=True))
    return dlam, dw


def direction_coordinates(w, reference) -> tuple[np.ndarray, np.ndarray]:
    """``(y, H)``: the direction coordinates ``y(w)`` (``n - 1``) relative to
    ``reference`` and their Jacobian ``H = dy/dw`` (``(n - 1, n)``); ``H w = 0``."""
    w = np.asarray(w, float).ravel()
    r = unit(reference, w.size, "reference direction")
    if w.size < 2:
        raise ModelError("direction coordinates need at least two components")
    if w.size == 2:
        b = np.array([-r[1], r[0]])
        s, c = b @ w, r @ w
        return np.array([np.arctan2(s, c)]), ((c * b - s * r) / (w @ w))[None, :]
    B = scipy.linalg.null_space(r[None, :])
    c = r @ w
    if abs(c) < 1e-12 * np.linalg.norm(w):
        raise ModelError("direction coordinates: w is perpendicular to the reference")
    return B.T @ w / c, B.T / c - np.outer(B.T @ w, r) / c**2


def mode_derivatives(
    system: HybridSystem,
    q=None,
    *,
    wrt: str | Sequence[str] = "configuration",
    params: Mapping[str, float] | None = None,
    inputs=None,
    state=None,
    d=None,
    task: str | None = None,
    stance=None,
    indices: Sequence[int] | None = None,
    method: str = "closed_form",
    options: ModeOptions | None = None,
    fd_step: float = 1e-4,
) -> ModeDerivatives:
    """Derivatives of the linear modes of ``system`` at ``q`` with respect to the
    configuration variables (``wrt="configuration"``) or to parameters (a list of names).

    ``method`` is ``"closed_form"`` (Appendix B), ``"ad"`` (CasADi AD of the eigen-solve)
    or ``"fd"`` (finite differences); ``indices`` selects modes (default all). A repeated
    eigenvalue of a requested mode raises :class:`ModelError`.
    """
    options = options or ModeOptions()
    if method not in ("closed_form", "ad", "fd"):
        raise ModelError(f"method must be 'closed_form', 'ad' or 'fd', got {method!r}")
    pencil = modal_pencil(system, task=task, stance=stance, with_gravity=options.with_gravity)
    z = pencil.configuration(q, d)
    rest, p, u = pencil.arguments(params, inputs, state)
    if isinstance(wrt, str) and wrt == "configuration":
        names, sel, x0 = pencil.variable_names, None, z
    else:
        names = (wrt,) if isinstance(wrt, str) else tuple(wrt)
        for n in names:
            if n not in system.parameter_names:
                raise unknown_name("parameter", n, system.parameter_names)
        sel = [system.parameter_names.index(n) for n in names]
        x0 = p[sel]
    M, K = pencil.evaluate(z, rest, p, u)
    lam, W = generalized_modes(K, M, options=options)
    idx = tuple(range(pencil.n)) if indices is None else tuple(int(i) for i in indices)
    for k in idx:
        if not 0 <= k < pencil.n:
            raise ModelError(f"mode index {k} out of range 0..{pencil.n - 1}")
        check_simple(lam, k)
    dlam = np.empty((len(idx), len(names)))
    dW = np.empty((len(idx), pencil.n, len(names)))
    fn = pencil.matrices_function()
    if method == "closed_form":
        _, _, dM, dK = pencil.evaluate_derivatives(z, rest, p, u, "z" if sel is None else "p")
        if sel is not None:
            dM, dK = dM[sel], dK[sel]
    for row, k in enumerate(idx):
        if method == "closed_form":
            out = eigenpair_derivative(K, M, dK, dM, lam[k], W[:, k], normalize=options.normalize)
        elif method == "ad":
            out = eigenpair_derivative_ad(
                _mx_pencil(fn, z, rest, p, u, sel), x0, lam[k], W[:, k], normalize=options.normalize
            )
        else:
            out = eigenpair_derivative_fd(
                _np_pencil(pencil, z, rest, p, u, sel),
                x0,
                lam[k],
                W[:, k],
                normalize=options.normalize,
                h=fd_step,
            )
        dlam[row], dW[row] = out
    return ModeDerivatives(
        model=system.name,
        coordinates=pencil.coordinates,
        variables=names,
        indices=idx,
        eigenvalues=lam[list(idx)],
        eigenvectors=W[:, list(idx)],
        d_eigenvalues=dlam,
        d_eigenvectors=dW,
        normalization=options.normalize,
    )


def _mx_pencil(fn: ca.Function, z, rest, p, u, sel):
    """``x -> (M, K)`` on MX for the AD method (``x``: the variables or the parameters
    ``sel``)."""

    def call(x):
        if sel is None:
            return fn(x, rest, p, u)
        pm = ca.MX(ca.DM(p))
        for j, i in enumerate(sel):
            pm[i] = x[j]
        return fn(z, rest, pm, u)

    return call


def _np_pencil(pencil: ModalPencil, z, rest, p, u, sel):
    def call(x):
        if sel is None:
            return pencil.evaluate(x, rest, p, u)
        pv = p.copy()
        pv[sel] = x
        return pencil.evaluate(z, rest, pv, u)

    return call

"""Modal dynamics matching: choose design parameters so that the model's eigenvectors match
desired ones (eigenmodes paper, section III-D, Problem 1 and its Appendix).

Step 1: in task coordinates ``x = f(q)`` the i-th desired eigenvector is the unit vector
``e_i`` (the default ``desired``). Step 2 (:func:`match_design`): solve eq. 8,

    min_zeta1  sum_j sum_i |w_i(q_j, zeta1) - w_i^des|^2 / 2,

over the configurations ``Q = {q_j}``, by the Newton iteration of the Appendix with the
direction coordinates ``y(w)`` that remove the rank defect of ``G_i = dw_i/dzeta1``
(``H_i = dy/dw`` at ``w_i``, :func:`~eigengait.modes.derivatives.direction_coordinates`).
READING of the Appendix: it writes the equations summed over ``(i, j)``, which for more
unknowns than ``n - 1`` is underdetermined, and with a sign that moves away from the
target; we stack one block ``H_i G_i dzeta1 = H_i (w_i^des - w_i)`` per mode and
configuration and take the least-squares (Gauss-Newton) step times ``gamma``, with
columns scaled by the parameter magnitudes. Parameters are clipped to ``bounds``; a step
that does not lower eq. 8 (or leaves the domain, e.g. ``M`` not positive definite) is
halved up to eight times. Mode ``i`` at each configuration is the computed mode assigned to
``w_i^des`` by the largest total ``|cos|`` (all permutations for ``n <= 6``).

Step 3 (:func:`match_invariance`): with ``W`` from step 2, choose remaining parameters
``zeta2`` so that a mode satisfies Definition 1 exactly: Gauss-Newton on the stacked
residual vectors of eq. 7 over a grid of ``(z, zd)`` (exact derivatives by CasADi), e.g.
the foot mass ``m3`` of eq. 24 that makes gravity leave the radial mode of the pantograph
alone (Remark 3).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence

import casadi as ca
import numpy as np

from eigengait.errors import ModelError, unknown_name
from eigengait.model.hybrid import HybridSystem
from eigengait.modes.coordinates import _rest_states
from eigengait.modes.derivatives import check_simple, direction_coordinates, eigenpair_derivative
from eigengait.modes.invariance import _residual_function
from eigengait.modes.linear import ModeOptions, angle_between, generalized_modes
from eigengait.modes.pencil import modal_pencil
from eigengait.modes.results import DesignResult, MatchingError


def _assign(W: np.ndarray, D: np.ndarray) -> list[int]:
    """Column of ``W`` assigned to each column of ``D`` (largest total ``|cos|``)."""
    C = np.abs((W / np.linalg.norm(W, axis=0)).T @ (D / np.linalg.norm(D, axis=0)))
    n = W.shape[1]
    if n <= 6:
        best = max(
            itertools.permutations(range(n)), key=lambda perm: sum(C[perm[i], i] for i in range(n))
        )
        return list(best)
    out, free = [], set(range(n))
    for i in range(n):
        k = max(free, key=lambda c: C[c, i])
        out.append(k)
        free.discard(k)
    return out


def _free_indices(system: HybridSystem, free: Sequence[str]) -> list[int]:
    if isinstance(free, str):
        free = [f.strip() for f in free.split(",") if f.strip()]
    if not free:
        raise ModelError("give at least one free design parameter")
    for name in free:
        if name not in system.parameter_names:
            raise unknown_name("parameter", name, system.parameter_names)
    if len(set(free)) != len(free):
        raise ModelError(f"free parameters must be distinct, got {list(free)}")
    return [system.parameter_names.index(n) for n in free]


def _bounds(free: Sequence[str], bounds) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.full(len(free), -np.inf), np.full(len(free), np.inf)
    for name, (a, b) in (bounds or {}).items():
        if name not in free:
            raise unknown_name("free parameter", name, free)
        i = list(free).index(name)
        lo[i], hi[i] = (-np.inf if a is None else a), (np.inf if b is None else b)
        if lo[i] > hi[i]:
            raise ModelError(f"bounds of {name!r}: lower {a} > upper {b}")
    return lo, hi


def _gauss_newton(evaluate, x0: np.ndarray, lo, hi, *, gamma, tol, max_iter):
    """Projected, damped Gauss-Newton on ``evaluate(x) -> (r, A, err)`` (``A = dr/dx``
    of the residual that should vanish, ``err`` the reported error measure). Returns
    ``(x, history, objective, status, message, evaluations)``."""
    x = np.clip(x0, lo, hi)
    r, A, err = evaluate(x)
    hist, obj, evals = [x.copy()], [0.5 * float(r @ r)], 1
    scale = np.where(np.abs(x0) > 0, np.abs(x0), 1.0)  # column scaling of the lstsq step
    for it in range(max_iter):
        if err <= tol:
            return x, hist, obj, "converged", f"converged in {it} iterations", evals
        step = gamma * scale * np.linalg.lstsq(A * scale, -r, rcond=None)[0]
        for _ in range(9):
            trial = np.clip(x + step, lo, hi)
            try:
                r_t, A_t, err_t = evaluate(trial)
                evals += 1
            except ModelError:
                step = step / 2
                continue
            if 0.5 * r_t @ r_t < obj[-1] or err_t <= tol:
                break
            step = step / 2
        else:
            return (
                x,
                hist,
                obj,
                "stalled",
                f"no step lowers the objective at iteration {it} (a local minimum with "
                f"error {err:.3g}: no parameters within the bounds match)",
                evals,
            )
        x, r, A, err = trial, r_t, A_t, err_t
        hist.append(x.copy())
        obj.append(0.5 * float(r @ r))
    if err <= tol:
        return x, hist, obj, "converged", f"converged in {max_iter} iterations", evals
    return x, hist, obj, "max_iterations", f"no convergence in {max_iter} iterations", evals


def match_design(
    system: HybridSystem,
    free: Sequence[str],
    configurations,
    *,
    task: str | None = "polar",
    stance=None,
    desired=None,
    start: Mapping[str, float] | None = None,
    params: Mapping[str, float] | None = None,
    inputs=None,
    state=None,
    bounds: Mapping[str, tuple[float | None, float | None]] | None = None,
    gamma: float = 1.0,
    tol: float = 1e-12,
    max_iter: int = 50,
    options: ModeOptions | None = None,
    throw: bool = True,
) -> DesignResult:
    """Modal dynamics matching, Problem 1 step 2 (eq. 8) by the Appendix's Newton
    iteration (see the module docstring).

    Parameters
    ----------
    free:
        Names of the design parameters ``zeta1`` (a list or ``"a,b"``).
    configurations:
        The set ``Q``: a sequence of coordinate mappings or an array ``(Nq, nq)``.
    task, stance:
        Coordinates of the eigenvectors (default the task map ``polar``).
    desired:
        ``(n, n)`` matrix whose columns are ``w_i^des`` (default the identity, step 1).
    start, params:
        Start values of the free parameters and values of the fixed ones.
    bounds:
        ``name -> (lower, upper)`` (``None``: unbounded).
    tol:
        Largest angle [rad] between achieved and desired eigenvectors to stop at.
    throw:
        Raise :class:`~eigengait.modes.results.MatchingError` if not converged.
    """
    options = options or ModeOptions()
    names = [f.strip() for f in free.split(",")] if isinstance(free, str) else list(free)
    sel = _free_indices(system, names)
    pencil = modal_pencil(system, task=task, stance=stance, with_gravity=options.with_gravity)
    Q = _configurations(pencil, configurations)
    n = pencil.n
    D = np.eye(n) if desired is None else np.asarray(desired, dtype=float)
    if D.shape != (n, n) or not np.all(np.isfinite(D)):
        raise ModelError(f"desired must be a finite ({n}, {n}) matrix, got {D.shape}")
    D = D / np.linalg.norm(D, axis=0)
    rest, p0, u = pencil.arguments(params, inputs, state)
    x0 = p0[sel].copy()
    for name, val in (start or {}).items():
        if name not in names:
            raise unknown_name("free parameter", name, names)
        x0[names.index(name)] = float(val)
    lo, hi = _bounds(names, bounds)
    stats = {"eigen_solves": 0}
    last = {}

    def evaluate(x):
        p = p0.copy()
        p[sel] = x
        rows, res, errs = [], [], np.empty((len(Q), n))
        for j, z in enumerate(Q):
            M, K, dM, dK = pencil.evaluate_derivatives(z, rest, p, u, "p")
            lam, W = generalized_modes(K, M, options=options)
            stats["eigen_solves"] += 1
            for i, k in enumerate(_assign(W, D)):
                w = W[:, k] if W[:, k] @ D[:, i] >= 0 else -W[:, k]
                check_simple(lam, k)
                G = eigenpair_derivative(
                    K, M, dK[sel], dM[sel], lam[k], w, normalize=options.normalize
                )[1]
                _, H = direction_coordinates(w, D[:, i])
                rows.append(H @ G)
                res.append(H @ (w - D[:, i]))
                errs[j, i] = angle_between(w, D[:, i])
        last["errors"] = errs
        return np.concatenate(res), np.vstack(rows), float(errs.max())

    x, hist, _, status, message, evals = _gauss_newton(
        evaluate, x0, lo, hi, gamma=gamma, tol=tol, max_iter=max_iter
    )
    evaluate(x)  # errors at the returned point
    errs = last["errors"]
    objective = []
    for xi in hist:
        p = p0.copy()
        p[sel] = xi
        objective.append(_eq8(pencil, Q, rest, p, u, D, options))
    result = DesignResult(
        model=system.name,
        coordinates=pencil.coordinates,
        free=tuple(names),
        status=status,
        message=message,
        iterations=len(hist) - 1,
        parameters=dict(zip(names, map(float, x), strict=True)),
        start=dict(zip(names, map(float, np.clip(x0, lo, hi)), strict=True)),
        objective=np.array(objective),
        history=np.array(hist),
        configurations=Q,
        desired=D,
        errors=errs,
        max_error=float(errs.max()),
        stats={**stats, "evaluations": evals},
    )
    if throw and status != "converged":
        best_txt = ", ".join(f"{k}={v:.6g}" for k, v in result.parameters.items())
        raise MatchingError(
            f"{system.name}: modal dynamics matching did not converge "
            f"({status}): {message}; best max error {result.max_error:.3g} "
            f"at {best_txt}",
            result=result,
        )
    return result


def _eq8(pencil, Q, rest, p, u, D, options) -> float:
    """Eq. 8: ``sum_j sum_i |w_i(q_j) - w_i^des|^2 / 2`` (unit vectors, signs aligned)."""
    total = 0.0
    for z in Q:
        M, K = pencil.evaluate(z, rest, p, u)
        _, W = generalized_modes(K, M, options=options)
        W = W / np.linalg.norm(W, axis=0)
        for i, k in enumerate(_assign(W, D)):
            w = W[:, k] if W[:, k] @ D[:, i] >= 0 else -W[:, k]
            total += 0.5 * float(np.sum((w - D[:, i]) ** 2))
    return total


def _configurations(pencil, configurations) -> np.ndarray:
    if isinstance(configurations, Mapping):
        configurations = [configurations]
    rows = [pencil.configuration(c) for c in configurations]
    if not rows:
        raise ModelError("give at least one configuration")
    return np.array(rows)


def match_invariance(
    system: HybridSystem,
    w: Sequence[float],
    q0: Sequence[float],
    free: Sequence[str],
    *,
    z: Sequence[float],
    zd: Sequence[float],
    start: Mapping[str, float] | None = None,
    params: Mapping[str, float] | None = None,
    inputs=None,
    state=None,
    bounds=None,
    gamma: float = 1.0,
    tol: float = 1e-12,
    max_iter: int = 30,
    throw: bool = True,
) -> DesignResult:
    """Problem 1 step 3: choose the parameters ``free`` so that ``w`` through ``q0`` is an
    eigenvector of the nonlinear dynamics (Definition 1) on the grid ``z x zd``.

    Gauss-Newton on the stacked residual force vectors of eq. 7 (exact derivatives by
    CasADi); ``tol`` is on the largest residual norm [generalized force]. ``errors`` of
    the result holds the residual norm at every grid point ``(Nz * Nzd, 1)`` and
    ``configurations`` the grid points ``(z, zd)``.
    """
    names = [f.strip() for f in free.split(",")] if isinstance(free, str) else list(free)
    sel = _free_indices(system, names)
    if system.mechanics is None:
        raise ModelError(f"{system.name} has no Mechanics")
    w = np.asarray(w, float).ravel()
    q0 = np.asarray(q0, float).ravel()
    Z, ZD = (
        a.ravel() for a in np.meshgrid(np.asarray(z, float), np.asarray(zd, float), indexing="ij")
    )
    rest_index, _ = _rest_states(system)
    rest = system.state_vector(state)[list(rest_index)]
    p0, u = system.parameter_vector(params), system.input_vector(inputs)
    fn = _residual_function(system).map(Z.size)
    psym = ca.MX.sym("p", system.np)
    R = ca.vec(fn(Z[None, :], ZD[None, :], w, q0, rest, psym, u)[0])
    F = ca.Function("invariance_residual", [psym], [R, ca.jacobian(R, psym)])
    x0 = p0[sel].copy()
    for name, val in (start or {}).items():
        if name not in names:
            raise unknown_name("free parameter", name, names)
        x0[names.index(name)] = float(val)
    lo, hi = _bounds(names, bounds)
    nq = w.size

    def evaluate(x):
        p = p0.copy()
        p[sel] = x
        r, J = (np.array(a) for a in F(p))
        r = r.ravel()
        if not np.all(np.isfinite(r)):
            raise ModelError("the residual is not finite at these parameters")
        return r, J[:, sel], float(np.linalg.norm(r.reshape(-1, nq), axis=1).max())

    x, hist, obj, status, message, evals = _gauss_newton(
        evaluate, x0, lo, hi, gamma=gamma, tol=tol, max_iter=max_iter
    )
    r, _, err = evaluate(x)
    result = DesignResult(
        model=system.name,
        coordinates="definition1",
        free=tuple(names),
        status=status,
        message=message,
        iterations=len(hist) - 1,
        parameters=dict(zip(names, map(float, x), strict=True)),
        start=dict(zip(names, map(float, np.clip(x0, lo, hi)), strict=True)),
        objective=np.array(obj),
        history=np.array(hist),
        configurations=np.column_stack([Z, ZD]),
        desired=w[:, None],
        errors=np.linalg.norm(r.reshape(-1, nq), axis=1)[:, None],
        max_error=err,
        stats={"evaluations": evals},
    )
    if throw and status != "converged":
        best_txt = ", ".join(f"{k}={v:.6g}" for k, v in result.parameters.items())
        raise MatchingError(
            f"{system.name}: invariance matching did not converge "
            f"({status}): {message}; best max residual {result.max_error:.3g} "
            f"at {best_txt}",
            result=result,
        )
    return result

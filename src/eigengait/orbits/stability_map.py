"""Stability maps: fixed points and Floquet multipliers over a two-parameter grid, run as
one batch.

Every grid point ``(x_i, y_j)`` sets two model parameters (or targets of the extra
conditions, e.g. an energy level). All points run the same damped Gauss-Newton
iteration as :func:`~eigengait.orbits.newton.find_fixed_point` together: each iteration
is one batched evaluation of the exact return-map Jacobian (``Function.map`` over the
points, compiled C when the map is compiled), the small linear least-squares steps are
solved for all points at once with numpy, and the line search evaluates the trial points
as a batch. Points whose run falls or never reaches the section, or whose iteration
does not converge, are marked instead of stopping the others.

Optionally (``forward_steps > 0``) each fixed point is checked by forward simulation:
a start perturbed by ``perturbation`` (relative) inside the non-trivial subspace is
mapped ``forward_steps`` times; the point ``attracts`` when the distance to the fixed
point has shrunk (the long-simulation counterpart of the Floquet verdict).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.linalg import null_space

from eigengait.errors import ModelError, unknown_name
from eigengait.orbits.floquet import classify, reduce_multipliers
from eigengait.orbits.newton import FixConditions, NewtonOptions, initial_z
from eigengait.orbits.poincare import PoincareMap
from eigengait.progress import bar
from eigengait.serialize import compact_repr

#: Status codes of a grid point.
CONVERGED, NOT_CONVERGED, FAILED = 0, 1, 2
STATUS_NAMES = {
    CONVERGED: "converged",
    NOT_CONVERGED: "not_converged",
    FAILED: "section_not_reached_or_fell",
}


@dataclass(frozen=True)
class StabilityMap:
    """Result of :func:`stability_map`; arrays are ``(ny, nx)`` over the grid.

    ``status`` (codes :data:`STATUS_NAMES`), ``stable``, ``spectral_radius`` (NaN where
    no fixed point), ``multipliers`` (ny, nx, m) non-trivial, ``Z`` (ny, nx, nz) fixed
    points, ``periods``, ``attracts`` (forward-simulation verdict, or all False when not
    run) and ``stats`` work counters.
    """

    __repr__ = compact_repr

    x_name: str
    x_values: np.ndarray
    y_name: str
    y_values: np.ndarray
    coordinates: tuple[str, ...]
    status: np.ndarray
    stable: np.ndarray
    spectral_radius: np.ndarray
    multipliers: np.ndarray
    Z: np.ndarray
    periods: np.ndarray
    attracts: np.ndarray
    forward_steps: int
    stats: dict = field(default_factory=dict)

    @property
    def found(self) -> np.ndarray:
        return self.status == CONVERGED

    def agreement(self) -> float:
        """Fraction of found fixed points where the Floquet verdict and the forward
        simulation agree (NaN if no forward simulation was run)."""
        if self.forward_steps == 0 or not self.found.any():
            return float("nan")
        return float((self.stable == self.attracts)[self.found].mean())

    def summary(self) -> dict:
        return {
            "x": self.x_name,
            "y": self.y_name,
            "shape": list(self.status.shape),
            "found": int(self.found.sum()),
            "stable": int(self.stable.sum()),
            "forward_steps": self.forward_steps,
            "agreement": self.agreement(),
            "stats": dict(self.stats),
        }

    def save(self, path: str | Path) -> Path:
        """Write the map to ``path``: ``.zarr`` or ``.nc`` (an xarray dataset), ``.json``
        (every field, with :meth:`summary` on top) or ``.npz``; :meth:`load` reads it back."""
        from eigengait.results_io import save_result

        return save_result(self, path)

    @classmethod
    def load(cls, path: str | Path) -> StabilityMap:
        """The map saved at ``path`` by :meth:`save`."""
        from eigengait.results_io import load_result

        return load_result(path, expected=cls)


def stability_map(
    pmap: PoincareMap,
    x: tuple[str, Sequence[float]],
    y: tuple[str, Sequence[float]],
    *,
    guess=None,
    fix: Mapping[str, float] | None = None,
    params=None,
    options: NewtonOptions | None = None,
    forward_steps: int = 0,
    perturbation: float = 1e-4,
    conserved: Sequence[str] | None = None,
    margin: float = 1e-6,
    settle: int = 0,
    progress: bool | None = None,
) -> StabilityMap:
    """Fixed points and their stability over the grid ``x[1] x y[1]``.

    ``x = ("k", values)``, ``y = ("alpha0", values)``: parameter names or keys of
    ``fix``; ``guess`` is the start of every point (reduced coordinates, a state mapping
    or a :class:`FixedPoint`); the other arguments as in
    :func:`~eigengait.orbits.newton.find_fixed_point`; ``settle``: where Newton from the
    guess fails, iterate the return map ``settle`` times from the guess (settling by
    simulation onto an attracting gait) and run Newton again from there; the points found
    so are counted in ``stats["settled"]`` (a failed point is "Newton did not converge",
    not "no gait"); ``progress``: a bar of the points settled (see
    :mod:`eigengait.progress`).
    """
    if settle < 0:
        raise ModelError(f"stability_map: settle must be >= 0, got {settle}")
    opts = options or NewtonOptions()
    fix = dict(fix or {})
    (xn, xv), (yn, yv) = x, y
    xv, yv = np.asarray(xv, dtype=float).ravel(), np.asarray(yv, dtype=float).ravel()
    if xv.size == 0 or yv.size == 0:
        raise ModelError("stability_map: both axes need at least one value")
    names = pmap.system.parameter_names
    for n in (xn, yn):
        if n not in names and n not in fix:
            raise unknown_name("parameter (or fix key)", n, [*names, *fix])
    if xn == yn:
        raise ModelError(f"stability_map: the two axes must differ, both are {xn!r}")
    fixes = FixConditions(pmap, fix)
    X, Y = np.meshgrid(xv, yv)
    n = X.size
    P = np.tile(pmap.param_vector(params), (n, 1))
    V = np.tile(fixes.targets, (n, 1))
    for name, vals in ((xn, X.ravel()), (yn, Y.ravel())):
        if name in fix:
            V[:, list(fixes.names).index(name)] = vals
        else:
            P[:, names.index(name)] = vals
    Z0 = np.tile(initial_z(pmap, guess), (n, 1))
    with bar(progress, total=n, desc="stability map: Newton", unit="point") as pbar:
        Z, A, T, status, stats = _batched_newton(pmap, fixes, Z0, P, V, opts, pbar)
    stats["settled"] = 0
    redo = np.flatnonzero(status != CONVERGED)
    if settle > 0 and redo.size:
        Zs, alive = Z0[redo].copy(), np.ones(redo.size, dtype=bool)
        for _ in range(settle):
            k = np.flatnonzero(alive)
            if k.size == 0:
                break
            Zn, _, ok = pmap.batch(Zs[k], P[redo[k]])
            alive[k[~ok]] = False
            Zs[k[ok]] = Zn[ok]
        stats["map_evaluations"] += settle * redo.size
        k = redo[alive]
        if k.size:
            Z2, A2, T2, st2, s2 = _batched_newton(pmap, fixes, Zs[alive], P[k], V[k], opts)
            Z[k], A[k], T[k], status[k] = Z2, A2, T2, st2
            for key in ("iterations", "jacobian_evaluations", "map_evaluations"):
                stats[key] += s2[key]
            stats["settled"] = int((st2 == CONVERGED).sum())
    m, mus, rho, stable = _multipliers(pmap, fixes, Z, P, A, status, conserved, margin)
    attracts = np.zeros(n, dtype=bool)
    if forward_steps > 0:
        attracts = _forward(pmap, fixes, Z, P, A, status, conserved, forward_steps, perturbation)
        stats["forward_map_evaluations"] = forward_steps * int((status == CONVERGED).sum())
    shape = X.shape
    return StabilityMap(
        xn,
        xv,
        yn,
        yv,
        pmap.coordinates,
        status.reshape(shape),
        stable.reshape(shape),
        rho.reshape(shape),
        mus.reshape(*shape, m),
        Z.reshape(*shape, pmap.nz),
        T.reshape(shape),
        attracts.reshape(shape),
        forward_steps,
        stats,
    )


def _residuals(pmap, fixes, Z, Zn, P, V):
    X = _embed_rows(pmap, Z, P)
    h = fixes.batch(X, P)[0] if len(fixes) else np.zeros((Z.shape[0], 0))
    return np.hstack([Zn - Z, (h - V) / fixes.scale])


def _embed_rows(pmap, Z, P):
    if pmap._section_moves:
        B = np.array([pmap.base_state(p) for p in P])
    else:
        B = np.tile(pmap.base, (Z.shape[0], 1))
    B[:, list(pmap.reduction.kept)] = Z
    return B


def _batched_newton(pmap, fixes, Z, P, V, opts, pbar=None):
    n, nz = Z.shape
    status = np.full(n, NOT_CONVERGED)
    A = np.full((n, nz, nz), np.nan)
    T = np.full(n, np.nan)
    active = np.ones(n, dtype=bool)
    E = np.eye(pmap.system.nx)[:, list(pmap.reduction.kept)]
    stats = {"iterations": 0, "jacobian_evaluations": 0, "map_evaluations": 0}
    for _ in range(opts.max_iter + 1):
        idx = np.flatnonzero(active)
        if pbar is not None:
            pbar.update(int(n - idx.size - pbar.n))
        if idx.size == 0:
            break
        stats["iterations"] += 1
        Zn, Ti, Ai, _, ok = pmap.batch_jacobian(Z[idx], P[idx])
        stats["jacobian_evaluations"] += idx.size
        status[idx[~ok]], active[idx[~ok]] = FAILED, False
        idx, Zn, Ti, Ai = idx[ok], Zn[ok], Ti[ok], Ai[ok]
        if idx.size == 0:
            continue
        R = _residuals(pmap, fixes, Z[idx], Zn, P[idx], V[idx])
        A[idx], T[idx] = Ai, Ti
        res = np.abs(R).max(axis=1)
        done = res <= opts.tol
        status[idx[done]], active[idx[done]] = CONVERGED, False
        idx, R, Ai, res = idx[~done], R[~done], Ai[~done], res[~done]
        if idx.size == 0:
            break
        Jfix = (
            (fixes.batch(_embed_rows(pmap, Z[idx], P[idx]), P[idx])[1] @ E / fixes.scale[:, None])
            if len(fixes)
            else np.zeros((idx.size, 0, nz))
        )
        J = np.concatenate([Ai - np.eye(nz), Jfix], axis=1)
        JT = J.transpose(0, 2, 1)
        step = -np.linalg.solve(JT @ J + 1e-14 * np.eye(nz), (JT @ R[..., None]))[..., 0]
        lam = np.ones(idx.size)
        pending = np.ones(idx.size, dtype=bool)
        while pending.any() and lam[pending].max() >= max(opts.min_step, 1 / 8):
            k = np.flatnonzero(pending)
            trial = Z[idx[k]] + lam[k, None] * step[k]
            Zt, _, okt = pmap.batch(trial, P[idx[k]])
            stats["map_evaluations"] += k.size
            Rt = np.where(
                okt[:, None], _residuals(pmap, fixes, trial, Zt, P[idx[k]], V[idx[k]]), np.inf
            )
            better = np.abs(Rt).max(axis=1) < res[k]
            Z[idx[k[better]]] = trial[better]
            pending[k[better]] = False
            lam[k[~better]] /= 2
        stuck = pending
        active[idx[stuck]] = False  # line search failed: NOT_CONVERGED
    return Z, A, T, status, stats


def _grads(pmap, fixes_conserved, Z, P):
    X = _embed_rows(pmap, Z, P)
    E = np.eye(pmap.system.nx)[:, list(pmap.reduction.kept)]
    return fixes_conserved.batch(X, P)[1] @ E


def _conserved_fixes(pmap, conserved):
    if conserved is None:
        conserved = ["energy"] if "energy" in pmap.system.output_names(pmap.mode) else []
    return FixConditions(pmap, dict.fromkeys(conserved, 0.0))


def _multipliers(pmap, fixes, Z, P, A, status, conserved, margin):
    n = Z.shape[0]
    cons = _conserved_fixes(pmap, conserved)
    ok = np.flatnonzero(status == CONVERGED)
    G = _grads(pmap, cons, Z[ok], P[ok]) if len(cons) and ok.size else None
    results = {}
    for j, i in enumerate(ok):
        grads = [(cons.names[c], G[j, c]) for c in range(len(cons))] if G is not None else []
        results[i] = reduce_multipliers(A[i], grads)[0]
    m = max((len(v) for v in results.values()), default=0)
    mus = np.full((n, m), np.nan, dtype=complex)
    rho = np.full(n, np.nan)
    stable = np.zeros(n, dtype=bool)
    for i, mu in results.items():
        mus[i, : len(mu)] = mu
        rho[i] = float(np.abs(mu).max(initial=0.0))
        stable[i] = classify(mu, margin)[0]
    return m, mus, rho, stable


def _forward(pmap, fixes, Z, P, A, status, conserved, steps, perturbation):
    """Map perturbed fixed points ``steps`` times; True where the distance shrank."""
    cons = _conserved_fixes(pmap, conserved)
    ok = np.flatnonzero(status == CONVERGED)
    out = np.zeros(Z.shape[0], dtype=bool)
    if ok.size == 0:
        return out
    G = _grads(pmap, cons, Z[ok], P[ok]) if len(cons) else np.zeros((ok.size, 0, pmap.nz))
    D = np.empty((ok.size, pmap.nz))
    rng = np.random.default_rng(0)
    for j, i in enumerate(ok):
        rows = [*G[j], *_left_null(A[i])]
        W = null_space(np.array(rows)) if rows else np.eye(pmap.nz)
        d = W @ rng.standard_normal(W.shape[1]) if W.size else np.zeros(pmap.nz)
        scale = np.where(np.abs(Z[i]) > 1e-6, np.abs(Z[i]), 1.0)
        D[j] = perturbation * d / max(np.linalg.norm(d / scale), 1e-300)
    Zs = Z[ok] + D
    alive = np.ones(ok.size, dtype=bool)
    for _ in range(steps):
        k = np.flatnonzero(alive)
        if k.size == 0:
            break
        Zn, _, reached = pmap.batch(Zs[k], P[ok[k]])
        alive[k[~reached]] = False
        Zs[k[reached]] = Zn[reached]
    d0 = np.linalg.norm(D, axis=1)
    dN = np.linalg.norm(Zs - Z[ok], axis=1)
    out[ok] = alive & (dN < d0)
    return out


def _left_null(A, tol=1e-8):
    U, s, _ = np.linalg.svd(A)
    return [U[:, k] for k in np.flatnonzero(s <= tol * max(1.0, s.max(initial=0.0)))]


__all__ = ["STATUS_NAMES", "StabilityMap", "stability_map"]

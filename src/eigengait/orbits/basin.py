"""Basins of attraction of a periodic gait: repeated return maps of a grid (or random
sample) of initial conditions, and a sublevel-set estimate from a local quadratic
Lyapunov function (spec M4).

Sampling: every start ``z0`` (two reduced coordinates varied over ``axes``, the others at
the fixed point) is mapped up to ``n_steps`` times as one batch. A start is

* ``converged`` when it comes within ``tol`` (scaled) of the fixed point
  (``target="fixed_point"``), or when successive returns differ by less than ``tol``
  (``target="periodic"``: it settles on some periodic gait, the right test for a
  conservative runner whose energy picks the gait); ``"auto"`` uses ``"periodic"`` when
  the map conserves a quantity;
* ``fell`` when a return fails (a terminal event, or the section is not reached).

Lyapunov estimate (Giesl & Wagner's chapter, discrete-time form): on the non-trivial
subspace ``W`` of the map (:mod:`eigengait.orbits.floquet`), with ``B = W^T A W`` stable,
``C`` solves ``B^T C B - C = -Q`` (``Q = I`` as in the spec, or the modal weight, the
default, see :func:`_lyapunov_matrix`) and ``v(z) = s^T C s``, ``s = W^T (z - z*)``. The
largest level ``R`` such that every sampled point with ``v <= R`` satisfies the decrease
condition ``v(P(z)) < v(z)`` is reported: a sampled estimate (not a proof) of a
sublevel set inside the basin. For a conserved quantity the samples are projected onto
its level set through the fixed point.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.linalg import null_space, solve_discrete_lyapunov

from eigengait.errors import ModelError, unknown_name
from eigengait.orbits.floquet import reduce_multipliers
from eigengait.orbits.newton import FixConditions, FixedPoint
from eigengait.orbits.poincare import PoincareMap
from eigengait.progress import bar
from eigengait.serialize import compact_repr


@dataclass(frozen=True)
class LyapunovEstimate:
    """``v(z) = (W^T (z - center))^T C (W^T (z - center))`` and its estimated level."""

    __repr__ = compact_repr

    center: np.ndarray
    basis: np.ndarray
    matrix: np.ndarray
    level: float
    samples: int
    violations: int
    limited_by_sampling: bool

    def value(self, Z) -> np.ndarray:
        """``v`` at the rows of ``Z`` (N, nz) -> (N,)."""
        S = (np.atleast_2d(Z) - self.center) @ self.basis
        return np.einsum("ni,ij,nj->n", S, self.matrix, S)

    def boundary(self, n: int = 100) -> np.ndarray:
        """Points (n, nz) of the linear estimate of ``{v = level}`` (an ellipse for a
        two-dimensional non-trivial subspace; the two end points, repeated, for one)."""
        r = self.basis.shape[1]
        L = np.linalg.cholesky(self.matrix)
        if r == 1:
            s = np.array([[-1.0], [1.0]]) * np.sqrt(self.level / self.matrix[0, 0])
            return self.center + s @ self.basis.T
        ang = np.linspace(0, 2 * np.pi, n)
        u = np.zeros((n, r))
        u[:, 0], u[:, 1] = np.cos(ang), np.sin(ang)
        s = np.linalg.solve(L.T, u.T).T * np.sqrt(self.level)
        return self.center + s @ self.basis.T


@dataclass(frozen=True)
class Basin:
    """Basin samples: ``Z0`` (N, nz) starts, ``converged``, ``fell`` (N,), ``steps`` to
    converge (-1 if not), for the grid ``axes``/``values`` (``shape`` = (ny, nx) for a
    grid, ``None`` for random samples)."""

    __repr__ = compact_repr

    axes: tuple[str, str]
    values: tuple[np.ndarray, np.ndarray]
    shape: tuple[int, int] | None
    coordinates: tuple[str, ...]
    fixed_point: np.ndarray
    Z0: np.ndarray
    converged: np.ndarray
    fell: np.ndarray
    steps: np.ndarray
    target: str
    lyapunov: LyapunovEstimate | None
    stats: dict = field(default_factory=dict)

    def fraction(self) -> float:
        return float(self.converged.mean())

    def grid(self, array: np.ndarray) -> np.ndarray:
        """A per-sample array reshaped to the grid (ny, nx)."""
        if self.shape is None:
            raise ModelError("this basin was sampled randomly, not on a grid")
        return np.asarray(array).reshape(self.shape)

    def summary(self) -> dict:
        ly = self.lyapunov
        return {
            "axes": list(self.axes),
            "samples": int(self.Z0.shape[0]),
            "converged_fraction": self.fraction(),
            "fell_fraction": float(self.fell.mean()),
            "target": self.target,
            "fixed_point": self.fixed_point.tolist(),
            "lyapunov_level": None if ly is None else ly.level,
            "lyapunov_violations": None if ly is None else ly.violations,
            "stats": dict(self.stats),
        }

    def save(self, path: str | Path) -> Path:
        """Write the basin to ``path``: ``.zarr`` or ``.nc`` (an xarray dataset), ``.json``
        (every field, with :meth:`summary` on top) or ``.npz``; :meth:`load` reads it back."""
        from eigengait.results_io import save_result

        return save_result(self, path)

    @classmethod
    def load(cls, path: str | Path) -> Basin:
        """The basin saved at ``path`` by :meth:`save`."""
        from eigengait.results_io import load_result

        return load_result(path, expected=cls)


def basin_of_attraction(
    pmap: PoincareMap,
    fixed_point: FixedPoint,
    axes: Mapping[str, Sequence[float]],
    *,
    samples: int | None = None,
    n_steps: int = 50,
    tol: float = 1e-6,
    target: str = "auto",
    lyapunov: bool = True,
    lyapunov_samples: int = 400,
    lyapunov_weight: str = "modal",
    seed: int = 0,
    progress: bool | None = None,
) -> Basin:
    """Sample the basin of ``fixed_point`` over two reduced coordinates.

    ``axes``: two coordinate names -> values (a grid of ``len(x) * len(y)`` starts), or,
    with ``samples=N``, N random starts uniform in each axis' ``(min, max)``.
    ``lyapunov_weight``: ``"modal"`` or ``"identity"`` (see :func:`_lyapunov_matrix`);
    ``progress``: a bar of the samples settled (see :mod:`eigengait.progress`).
    """
    if lyapunov_weight not in ("modal", "identity"):
        raise ModelError(f"lyapunov_weight must be 'modal' or 'identity', got {lyapunov_weight!r}")
    if len(axes) != 2:
        raise ModelError(f"axes must name exactly two reduced coordinates, got {list(axes)}")
    for name in axes:
        if name not in pmap.coordinates:
            raise unknown_name("reduced coordinate", name, pmap.coordinates)
    if target not in ("auto", "fixed_point", "periodic"):
        raise ModelError(f"target must be 'auto', 'fixed_point' or 'periodic', got {target!r}")
    (xn, xv), (yn, yv) = ((k, np.asarray(v, dtype=float).ravel()) for k, v in axes.items())
    zs, p = fixed_point.z, fixed_point.params
    ix, iy = pmap.coordinates.index(xn), pmap.coordinates.index(yn)
    if samples is None:
        X, Y = np.meshgrid(xv, yv)
        shape = X.shape
    else:
        rng = np.random.default_rng(seed)
        X = rng.uniform(xv.min(), xv.max(), samples)
        Y = rng.uniform(yv.min(), yv.max(), samples)
        shape = None
    Z0 = np.tile(zs, (X.size, 1))
    Z0[:, ix], Z0[:, iy] = X.ravel(), Y.ravel()
    A = fixed_point.jacobian
    cons = _conserved(pmap, zs, p, A)
    if target == "auto":
        target = "periodic" if cons else "fixed_point"
    scale = np.where(np.abs(zs) > 1e-6, np.abs(zs), 1.0)
    with bar(progress, total=Z0.shape[0], desc="basin", unit="start") as pbar:
        conv, fell, steps, n_eval = _iterate(pmap, Z0, p, zs, scale, n_steps, tol, target, pbar)
    ly = None
    if lyapunov:
        ly = _lyapunov(pmap, zs, p, A, cons, Z0, lyapunov_samples, seed, lyapunov_weight)
        if ly is not None:
            n_eval += ly.samples
    return Basin(
        (xn, yn),
        (xv, yv),
        shape,
        pmap.coordinates,
        zs.copy(),
        Z0,
        conv,
        fell,
        steps,
        target,
        ly,
        {"map_evaluations": n_eval, "n_steps": n_steps},
    )


def _iterate(pmap, Z0, p, zs, scale, n_steps, tol, target, pbar=None):
    n = Z0.shape[0]
    Z = Z0.copy()
    conv = np.zeros(n, dtype=bool)
    fell = np.zeros(n, dtype=bool)
    steps = np.full(n, -1)
    n_eval = 0
    if target == "fixed_point":
        hit = np.abs((Z - zs) / scale).max(axis=1) < tol
        conv[hit], steps[hit] = True, 0
    for k in range(1, n_steps + 1):
        idx = np.flatnonzero(~conv & ~fell)
        if pbar is not None:
            pbar.update(int(n - idx.size - pbar.n))
        if idx.size == 0:
            break
        Zn, _, ok = pmap.batch(Z[idx], p)
        n_eval += idx.size
        fell[idx[~ok]] = True
        idx, Zn = idx[ok], Zn[ok]
        if target == "fixed_point":
            hit = np.abs((Zn - zs) / scale).max(axis=1) < tol
        else:
            hit = np.abs((Zn - Z[idx]) / scale).max(axis=1) < tol
        Z[idx] = Zn
        conv[idx[hit]], steps[idx[hit]] = True, k
    return conv, fell, steps, n_eval


def _conserved(pmap, z, p, A):
    """Names and gradients of conserved outputs (energy) at the fixed point."""
    if "energy" not in pmap.system.output_names(pmap.mode):
        return []
    fixes = FixConditions(pmap, {"energy": 0.0})
    _, hx, _ = fixes.evaluate(pmap.embed(z, p), p)
    g = hx[0] @ np.eye(pmap.system.nx)[:, list(pmap.reduction.kept)]
    _, trivial = reduce_multipliers(A, [("energy", g)])
    return [("energy", g, fixes)] if any(t.reason == "conserved energy" for t in trivial) else []


def _lyapunov_matrix(B: np.ndarray, weight: str) -> np.ndarray:
    """``C`` with ``B^T C B - C`` negative definite. ``"identity"``: the Lyapunov
    equation with ``-I`` (spec M4); ``"modal"``: ``C = Re(V^-H V^-1)`` from the
    eigenvectors ``V`` of ``B``, so ``v`` is the sum of the squared modal amplitudes and
    decreases by ``|mu_i|^2`` per mode (far less conservative for a non-normal map; falls
    back to ``"identity"`` when ``V`` is ill-conditioned)."""
    if weight == "modal":
        _, V = np.linalg.eig(B)
        if np.linalg.cond(V) < 1e8:
            Vi = np.linalg.inv(V)
            C = np.real(Vi.conj().T @ Vi)
            return 0.5 * (C + C.T)
    C = solve_discrete_lyapunov(B.T, np.eye(B.shape[0]))
    return 0.5 * (C + C.T)


def _lyapunov(pmap, zs, p, A, cons, Z0, n_samples, seed, weight):
    rows = [U for U in _left_null(A)] + [g for _, g, _ in cons]
    W = null_space(np.array(rows)) if rows else np.eye(pmap.nz)
    if W.size == 0:
        return None
    B = W.T @ A @ W
    if np.abs(np.linalg.eigvals(B)).max() >= 1:
        return None  # unstable: no quadratic Lyapunov function
    C = _lyapunov_matrix(B, weight)
    S0 = (Z0 - zs) @ W
    v_big = float(np.einsum("ni,ij,nj->n", S0, C, S0).max())
    if not v_big > 0:
        return None
    rng = np.random.default_rng(seed + 1)
    U = rng.standard_normal((n_samples, W.shape[1]))
    U /= np.sqrt(np.einsum("ni,ij,nj->n", U, C, U))[:, None]
    levels = np.exp(rng.uniform(np.log(v_big * 1e-8), np.log(v_big), n_samples))
    Z = zs + (U * np.sqrt(levels)[:, None]) @ W.T
    for _name, _grad, fixes in cons:  # project onto the conserved level through z*
        h0 = fixes.evaluate(pmap.embed(zs, p), p)[0][0]
        for _ in range(3):
            X = np.tile(pmap.base_state(p), (n_samples, 1))
            X[:, list(pmap.reduction.kept)] = Z
            h, hx = fixes.batch(X, np.tile(p, (n_samples, 1)))
            G = hx[:, 0, :][:, list(pmap.reduction.kept)]
            Z = Z - ((h[:, 0] - h0) / np.einsum("ni,ni->n", G, G))[:, None] * G
    est = LyapunovEstimate(zs.copy(), W, C, v_big, n_samples, 0, True)
    v0 = est.value(Z)
    Zn, _, ok = pmap.batch(Z, p)
    v1 = np.where(ok, est.value(np.where(ok[:, None], Zn, zs)), np.inf)
    bad = ~(v1 < v0)
    level = float(v0[bad].min()) if bad.any() else v_big
    return LyapunovEstimate(zs.copy(), W, C, level, n_samples, int(bad.sum()), not bad.any())


def _left_null(A, tol=1e-8):
    U, s, _ = np.linalg.svd(A)
    return [U[:, k] for k in np.flatnonzero(s <= tol * max(1.0, s.max(initial=0.0)))]

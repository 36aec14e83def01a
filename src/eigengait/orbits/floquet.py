"""Floquet multipliers of a periodic gait, with the trivial ones identified, and its
stability verdict (spec M2).

The multipliers are the eigenvalues of the Jacobian ``A = dP/dz`` of the return map at a
fixed point (the reduced monodromy matrix). Some are fixed by the structure of the model,
not by the gait:

* ``0`` for every dimension lost at the section or in a contact phase: a left null
  vector ``g`` of ``A`` (``g^T A = 0``), e.g. a leg angle that the touchdown law resets;
* ``1`` for every conserved quantity ``c`` (energy of a conservative runner): ``grad c``
  is a left eigenvector, ``grad c^T A = grad c^T``;
* ``1`` for every symmetry of the model (a rotation of the LLS in the plane): a right
  eigenvector ``v`` with ``A v = v``;
* ``1`` for the flow direction, only in a full-period monodromy matrix
  (:func:`monodromy_matrix`), never in a Poincare map.

In each case the complementary subspace is invariant, so the non-trivial multipliers are
the eigenvalues of ``A`` restricted to ``ker G`` (``G`` the left vectors) and taken modulo
the symmetry directions: ``B = Q^T A Q`` with orthonormal bases, computed without
guessing which eigenvalue "is" the trivial one. The gait is stable when every non-trivial
multiplier lies inside the unit circle; the largest one tells the kind of instability
(``"flip"``: real, below -1, period doubling; ``"fold"``: real, above 1; ``"neimark_sacker"``:
a complex pair outside).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import null_space

from eigengait.errors import ModelError, unknown_name
from eigengait.orbits.newton import FixedPoint
from eigengait.orbits.poincare import PoincareMap
from eigengait.serialize import compact_repr
from eigengait.sim import FlowMap, simulate


@dataclass(frozen=True)
class TrivialMultiplier:
    """A multiplier fixed by the model's structure and why."""

    value: complex
    reason: str


@dataclass(frozen=True)
class Floquet:
    """Multipliers and stability of a fixed point.

    ``multipliers`` (nz,) all eigenvalues of ``jacobian`` (sorted by modulus, largest
    first); ``nontrivial`` those left after removing the ``trivial`` ones;
    ``dropped``: trivial multipliers of the coordinates the reduced map dropped;
    ``spectral_radius`` of the non-trivial ones; ``classification`` ``"stable"``,
    ``"unstable"`` or ``"marginal"`` (within ``margin`` of the unit circle);
    ``instability`` the kind of the largest non-trivial multiplier when unstable.
    """

    __repr__ = compact_repr

    multipliers: np.ndarray
    nontrivial: np.ndarray
    trivial: tuple[TrivialMultiplier, ...]
    dropped: tuple[TrivialMultiplier, ...]
    spectral_radius: float
    stable: bool
    classification: str
    instability: str | None
    jacobian: np.ndarray
    coordinates: tuple[str, ...]

    def as_dict(self) -> dict:
        pairs = lambda v: [[float(np.real(m)), float(np.imag(m))] for m in v]  # noqa: E731
        return {
            "multipliers": pairs(self.multipliers),
            "nontrivial": pairs(self.nontrivial),
            "trivial": [
                {"value": pairs([t.value])[0], "reason": t.reason}
                for t in (*self.trivial, *self.dropped)
            ],
            "spectral_radius": self.spectral_radius,
            "stable": self.stable,
            "classification": self.classification,
            "instability": self.instability,
            "coordinates": list(self.coordinates),
        }


def classify(nontrivial: np.ndarray, margin: float = 1e-6) -> tuple[bool, str, str | None]:
    """``(stable, classification, instability)`` of non-trivial multipliers."""
    mu = np.asarray(nontrivial, dtype=complex).ravel()
    if mu.size == 0:  # every multiplier is trivial (e.g. a deadbeat map): nothing can grow
        return True, "stable", None
    k = int(np.argmax(np.abs(mu)))
    rho = float(np.abs(mu[k]))
    if rho < 1 - margin:
        return True, "stable", None
    if rho <= 1 + margin:
        return False, "marginal", None
    big = mu[k]
    if abs(big.imag) > 1e-9 * max(1.0, rho):
        kind = "neimark_sacker"
    else:
        kind = "flip" if big.real < 0 else "fold"
    return False, "unstable", kind


def floquet_multipliers(
    pmap: PoincareMap,
    point,
    params=None,
    *,
    jacobian: np.ndarray | None = None,
    conserved: Sequence[str] | None = None,
    symmetries: Sequence[Mapping[str, float] | np.ndarray] = (),
    families: int = 0,
    zero_tol: float = 1e-8,
    conserved_tol: float = 1e-6,
    margin: float = 1e-6,
) -> Floquet:
    """Floquet multipliers of the fixed point ``point`` of ``pmap``.

    Parameters
    ----------
    point:
        A :class:`~eigengait.orbits.newton.FixedPoint` or reduced coordinates (nz,).
    params:
        Parameters (default: those of the fixed point, else the map's base).
    jacobian:
        ``dP/dz`` (nz, nz) if already known (default: exact, from the simulation).
    conserved:
        Names of outputs to test as conserved quantities (default ``("energy",)`` when the
        model has one); only those that are conserved by the map (``grad c^T A = grad c^T``
        to ``conserved_tol``) count.
    symmetries:
        Right eigenvectors with multiplier 1: mappings of reduced-coordinate names to
        components, vectors (nz,), or callables of the section state (a dict of state
        names) returning either, e.g. :func:`eigengait.robots.lls.rotation_generator`
        (the generator of a rotation depends on the state).
    families:
        Number of further neutral directions (families of fixed points that no listed
        symmetry explains) to remove, taking the multipliers closest to 1.
    """
    z, p = _point(pmap, point, params)
    A = pmap.jacobian(z, p).A if jacobian is None else np.asarray(jacobian, dtype=float)
    nz = pmap.nz
    if A.shape != (nz, nz):
        raise ModelError(f"jacobian must have shape ({nz}, {nz}), got {A.shape}")
    grads = _conserved_gradients(pmap, z, p, conserved)
    state = pmap.system.as_dict("state", pmap.embed(z, p))
    V = [_generator(pmap, v(state) if callable(v) else v) for v in symmetries]
    mu, trivial = reduce_multipliers(
        A, grads, V, families=families, zero_tol=zero_tol, conserved_tol=conserved_tol
    )
    mu = _sorted(mu)
    stable, cls, kind = classify(mu, margin)
    return Floquet(
        multipliers=_sorted(np.linalg.eigvals(A)),
        nontrivial=mu,
        trivial=tuple(trivial),
        dropped=_dropped_multipliers(pmap, z, p),
        spectral_radius=float(np.abs(mu).max(initial=0.0)),
        stable=stable,
        classification=cls,
        instability=kind,
        jacobian=A,
        coordinates=pmap.coordinates,
    )


def reduce_multipliers(
    A: np.ndarray,
    conserved: Sequence[tuple[str, np.ndarray]] = (),
    symmetries: Sequence[np.ndarray] = (),
    *,
    families: int = 0,
    zero_tol: float = 1e-8,
    conserved_tol: float = 1e-6,
) -> tuple[np.ndarray, list[TrivialMultiplier]]:
    """Non-trivial multipliers of ``A`` (n, n) and the trivial ones (module docstring).

    ``conserved``: ``(name, gradient (n,))`` candidates, kept only if conserved by ``A``;
    ``symmetries``: right eigenvectors (n,) with multiplier 1 (checked).
    """
    A = np.asarray(A, dtype=float)
    nz = A.shape[0]
    trivial: list[TrivialMultiplier] = []
    rows = []
    normA = max(1.0, float(np.linalg.norm(A)))
    for name, g in conserved:
        if np.linalg.norm(g @ A - g) <= conserved_tol * np.linalg.norm(g) * normA:
            rows.append(g)
            trivial.append(TrivialMultiplier(1.0, f"conserved {name}"))
    W = null_space(np.array(rows)) if rows else np.eye(nz)
    B = W.T @ A @ W
    scale = max(1.0, float(np.abs(A).max()))
    while B.size:  # zero multipliers: peel left null vectors until none is left (Jordan chains)
        U, s, _ = np.linalg.svd(B)
        zero = np.flatnonzero(s <= zero_tol * scale)
        if zero.size == 0:
            break
        for _ in zero:
            trivial.append(TrivialMultiplier(0.0, "dimension lost at the section or in contact"))
        W2 = null_space(U[:, zero].T)
        W, B = W @ W2, W2.T @ B @ W2
    for v in symmetries:
        if np.linalg.norm(A @ v - v) > 1e-6 * max(1.0, np.linalg.norm(v)) * normA:
            raise ModelError(
                f"symmetry {v} is not a right eigenvector of the map with "
                f"multiplier 1 (|A v - v| = {np.linalg.norm(A @ v - v):.3g})"
            )
        trivial.append(TrivialMultiplier(1.0, "symmetry of the model"))
    if len(symmetries) and B.size:
        Q = null_space((W.T @ np.array(symmetries).T).T)
        B = Q.T @ B @ Q
    mu = np.linalg.eigvals(B) if B.size else np.zeros(0, dtype=complex)
    for _ in range(families):
        if mu.size == 0:
            break
        k = int(np.argmin(np.abs(mu - 1)))
        trivial.append(TrivialMultiplier(complex(mu[k]), "family of fixed points (neutral)"))
        mu = np.delete(mu, k)
    return _sorted(mu), trivial


@dataclass(frozen=True)
class Monodromy:
    """Full-period monodromy matrix ``M`` (n, n) on ``coordinates`` (cyclic and
    overwritten coordinates removed), taken at ``state`` (the orbit point half-way from
    the section to the first event after it, so no event sits at the ends of the period),
    and its multipliers; ``flow_residual = |M f - f| / |f|`` checks the flow multiplier."""

    __repr__ = compact_repr

    matrix: np.ndarray
    coordinates: tuple[str, ...]
    state: np.ndarray
    multipliers: np.ndarray
    flow_residual: float


def monodromy_matrix(pmap: PoincareMap, fixed_point: FixedPoint) -> Monodromy:
    """The monodromy matrix of the periodic orbit through ``fixed_point`` (spec M2): the
    Jacobian of the time-``T`` flow map, which has the multiplier 1 along the flow
    ``f(x)`` besides those of the Poincare map; ``flow_residual = |M f - f| / |f|``."""
    if any(o is not None for o in pmap._overrides):
        raise ModelError(
            "monodromy_matrix: per-step parameters are not supported (the "
            "time-T map has one parameter set)"
        )
    sys_, p, u = pmap.system, fixed_point.params, pmap.inputs
    T = fixed_point.period
    ret = pmap.evaluate(fixed_point.z, p)
    t0 = 0.5 * (ret.event_times[0] if ret.event_times.size else T)
    half = simulate(
        sys_,
        fixed_point.state,
        params=p,
        inputs=u,
        mode=pmap.mode,
        t_final=t0,
        options=pmap.options,
        dense=False,
    )
    n_ev = pmap.max_events * pmap.steps + 2
    fm = FlowMap(sys_, t_final=T, mode=half.final_mode, max_events=n_ev, options=pmap.options)
    x = half.final_state
    M = fm.jacobian(x, p, u)[2]
    scale = max(1.0, float(np.abs(M).max()))
    kept = list(range(sys_.nx))
    changed = True
    while changed:  # drop coordinates the rest does not depend on (cyclic, overwritten)
        changed = False
        for j in list(kept):
            others = [i for i in kept if i != j]
            if others and (np.abs(M[others, j]) <= 1e-8 * scale).all():
                kept.remove(j)
                changed = True
    Mk = M[np.ix_(kept, kept)]
    f = np.array(sys_.flow_function(half.final_mode)(t0, x, p, u), dtype=float).ravel()
    fk = f[kept]
    res = float(np.linalg.norm(Mk @ fk - fk) / max(np.linalg.norm(fk), 1e-300))
    return Monodromy(
        Mk, tuple(sys_.state_names[i] for i in kept), x, _sorted(np.linalg.eigvals(Mk)), res
    )


def _point(pmap, point, params):
    if isinstance(point, FixedPoint):
        return point.z.copy(), pmap.param_vector(point.params if params is None else params)
    z = np.asarray(point, dtype=float).ravel()
    if z.size != pmap.nz:
        raise ModelError(
            f"point must have {pmap.nz} entries {list(pmap.coordinates)}, got {z.size}"
        )
    return z, pmap.param_vector(params)


def _conserved_gradients(pmap, z, p, names):
    from eigengait.orbits.newton import FixConditions

    sys_ = pmap.system
    if names is None:
        names = ["energy"] if "energy" in sys_.output_names(pmap.mode) else []
    if not names:
        return []
    fixes = FixConditions(pmap, dict.fromkeys(names, 0.0))
    _, hx, _ = fixes.evaluate(pmap.embed(z, p), p)
    E = np.eye(sys_.nx)[:, list(pmap.reduction.kept)]
    return [(n, hx[i] @ E) for i, n in enumerate(names)]


def _generator(pmap, v) -> np.ndarray:
    if isinstance(v, Mapping):
        out = np.zeros(pmap.nz)
        for k, val in v.items():
            if k not in pmap.coordinates:
                raise unknown_name("reduced coordinate", k, pmap.coordinates)
            out[pmap.coordinates.index(k)] = float(val)
        return out
    v = np.asarray(v, dtype=float).ravel()
    if v.size != pmap.nz:
        raise ModelError(f"a symmetry vector must have {pmap.nz} entries, got {v.size}")
    return v


def _dropped_multipliers(pmap, z, p) -> tuple[TrivialMultiplier, ...]:
    red = pmap.reduction
    out = [
        TrivialMultiplier(0.0, f"{pmap.system.state_names[j]}: fixed by the section")
        for j in red.fixed
    ]
    if red.slaved:
        DP = pmap.full_jacobian(pmap.embed(z, p), p)
        D = list(red.slaved)
        block = DP[np.ix_(D, D)]
        diag = np.diag(block)
        eig = np.linalg.eigvals(block)
        if np.allclose(np.sort_complex(eig), np.sort_complex(diag.astype(complex)), atol=1e-8):
            out += [
                TrivialMultiplier(
                    complex(d),
                    f"{pmap.system.state_names[j]}: {red.reasons[pmap.system.state_names[j]]}",
                )
                for j, d in zip(D, diag, strict=True)
            ]
        else:
            out += [TrivialMultiplier(complex(e), "dropped coordinates") for e in eig]
    return tuple(out)


def _sorted(mu: np.ndarray) -> np.ndarray:
    mu = np.asarray(mu, dtype=complex)
    return mu[np.lexsort((-mu.imag, -np.abs(mu).round(12)))]

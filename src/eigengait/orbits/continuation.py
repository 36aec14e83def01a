"""Gait families: pseudo-arclength continuation of fixed points in one parameter, with
fold and flip detection.

The continuation parameter ``lambda`` is either a model parameter (``"k"``, ``"phid"``)
or the target value of one of the extra conditions of :func:`find_fixed_point` (an
energy level ``fix={"energy": E}``: continuation in ``"energy"``; a touchdown speed). The
unknowns are ``w = (z, q, lambda)`` (reduced state, free parameters, parameter) and the
equations ``F(w) = 0`` are those of :mod:`eigengait.orbits.newton`. From a solution
``w_i`` with unit tangent ``t_i`` (the null vector of ``dF/dw``, by SVD, in scaled
variables ``w / s``) the predictor is ``w_i + h t_i`` and the corrector solves

    F(w) = 0,   t_i . (w - w_pred) / s = 0

by Gauss-Newton (Keller's pseudo-arclength method), so the family is followed around
folds. The step ``h`` grows after quick corrector convergence and is halved after a
failure. Between consecutive points the detector reports

* ``"fold"``: the parameter component of the tangent changes sign;
* ``"flip"``: ``prod(1 + mu)`` over the non-trivial multipliers changes sign (a real
  multiplier crosses -1, period doubling);
* ``"branch"``: ``prod(mu - 1)`` changes sign without a fold (a multiplier crosses +1);
* ``"neimark_sacker"``: a complex pair crosses the unit circle;

each located by linear interpolation of its test function.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eigengait.errors import ModelError, unknown_name
from eigengait.orbits.floquet import floquet_multipliers
from eigengait.orbits.newton import FixConditions, FixedPoint
from eigengait.orbits.poincare import OrbitError, PoincareMap
from eigengait.progress import bar
from eigengait.serialize import compact_repr


@dataclass(frozen=True)
class ContinuationOptions:
    """Step control of :func:`continue_gait_family` (steps in scaled variables)."""

    step: float = 0.01
    min_step: float = 1e-6
    max_step: float = 0.1
    max_points: int = 200
    tol: float = 1e-9
    max_corrector_iter: int = 8

    def __post_init__(self) -> None:
        if not 0 < self.min_step <= self.step <= self.max_step:
            raise ModelError(
                f"ContinuationOptions: need 0 < min_step <= step <= max_step, "
                f"got {self.min_step}, {self.step}, {self.max_step}"
            )
        if self.max_points < 2:
            raise ModelError(f"ContinuationOptions.max_points must be >= 2, got {self.max_points}")


@dataclass(frozen=True)
class Bifurcation:
    """A detected special point between family points ``index - 1`` and ``index``."""

    kind: str
    index: int
    parameter: float
    multipliers: tuple[complex, ...]

    def as_dict(self) -> dict:
        return {
            "kind": self.kind,
            "index": self.index,
            "parameter": self.parameter,
            "multipliers": [[float(np.real(m)), float(np.imag(m))] for m in self.multipliers],
        }


@dataclass(frozen=True)
class GaitFamily:
    """A continued family of fixed points.

    ``values`` (N,) of ``parameter``; ``Z`` (N, nz); ``states`` (N, nx); ``params``
    (N, np); ``periods`` (N,); ``multipliers`` (N, m) non-trivial multipliers (NaN-padded);
    ``spectral_radius``, ``stable`` (N,); ``bifurcations``; ``status`` (``"range_left"``,
    ``"max_points"``, ``"step_too_small"``) with ``message``; work counters ``stats``.
    """

    __repr__ = compact_repr

    parameter: str
    values: np.ndarray
    coordinates: tuple[str, ...]
    Z: np.ndarray
    states: np.ndarray
    params: np.ndarray
    periods: np.ndarray
    multipliers: np.ndarray
    spectral_radius: np.ndarray
    stable: np.ndarray
    bifurcations: tuple[Bifurcation, ...]
    status: str
    message: str
    stats: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        pairs = [
            [[float(m.real), float(m.imag)] for m in row if np.isfinite(m)]
            for row in self.multipliers
        ]
        return {
            "parameter": self.parameter,
            "values": self.values.tolist(),
            "coordinates": list(self.coordinates),
            "fixed_points": self.Z.tolist(),
            "periods": self.periods.tolist(),
            "multipliers": pairs,
            "spectral_radius": self.spectral_radius.tolist(),
            "stable": [bool(s) for s in self.stable],
            "bifurcations": [b.as_dict() for b in self.bifurcations],
            "status": self.status,
            "message": self.message,
            "stats": dict(self.stats),
        }

    def save(self, path: str | Path) -> Path:
        """Write the family to ``path``: ``.zarr`` or ``.nc`` (an xarray dataset), ``.json``
        (every field, with :meth:`as_dict` on top) or ``.npz``; :meth:`load` reads it back."""
        from eigengait.results_io import save_result

        return save_result(self, path)

    @classmethod
    def load(cls, path: str | Path) -> GaitFamily:
        """The family saved at ``path`` by :meth:`save`."""
        from eigengait.results_io import load_result

        return load_result(path, expected=cls)


def continue_gait_family(
    pmap: PoincareMap,
    start: FixedPoint,
    parameter: str,
    stop: tuple[float, float],
    *,
    fix: Mapping[str, float] | None = None,
    free: Sequence[str] = (),
    direction: int | str = "both",
    options: ContinuationOptions | None = None,
    floquet: Mapping | None = None,
    progress: bool | None = None,
) -> GaitFamily:
    """Follow the fixed point ``start`` as ``parameter`` moves inside ``stop = (lo, hi)``.

    ``parameter`` is a model parameter or a key of ``fix``; the quantities
    :func:`~eigengait.orbits.newton.find_fixed_point` held at the start
    (``start.held``, e.g. a conserved energy) stay held unless ``fix`` says otherwise;
    ``direction``: ``"both"`` (the default) continues towards smaller and larger values
    from the start and joins the branches (:func:`join_families`; the status and message
    are those of both), +1 only towards larger values, -1 only towards smaller;
    ``floquet`` holds keyword arguments of
    :func:`~eigengait.orbits.floquet.floquet_multipliers` (``symmetries``,
    ``families``); ``progress``: a bar of the points (see :mod:`eigengait.progress`).
    """
    if direction == "both":
        kw = dict(fix=fix, free=free, options=options, floquet=floquet, progress=progress)
        down = continue_gait_family(pmap, start, parameter, stop, direction=-1, **kw)
        up = continue_gait_family(pmap, start, parameter, stop, direction=1, **kw)
        joined = join_families(down, up)
        return dataclasses.replace(
            joined,
            status=up.status if up.status == down.status else f"{down.status}/{up.status}",
            message=f"down: {down.message or down.status}; up: {up.message or up.status}",
        )
    opts = options or ContinuationOptions()
    lo, hi = sorted(map(float, stop))
    fix = {**getattr(start, "held", {}), **dict(fix or {})}  # what Newton held at the start
    names = pmap.system.parameter_names
    for f in free:
        if f not in names:
            raise unknown_name("parameter", f, names)
    on_fix = parameter in fix
    if not on_fix and parameter not in names:
        raise unknown_name("parameter (or fix key)", parameter, [*names, *fix])
    if direction not in (1, -1):
        raise ModelError(f"direction must be 'both', +1 or -1, got {direction!r}")
    fixes = FixConditions(pmap, fix)
    nz, idx = pmap.nz, [names.index(f) for f in free]
    kfix = list(fixes.names).index(parameter) if on_fix else -1
    lam0 = fix[parameter] if on_fix else float(start.params[names.index(parameter)])
    p_base = start.params.copy()
    w = np.concatenate([start.z, start.params[idx], [lam0]])
    s = np.where(np.abs(w) > 1e-6, np.abs(w), 1.0)
    fl_kw = dict(floquet or {})

    def params_of(w):
        p = p_base.copy()
        p[idx] = w[nz:-1]
        if not on_fix:
            p[names.index(parameter)] = w[-1]
        return p

    def equations(w):
        p, z = params_of(w), w[:nz]
        wrt = tuple(free) + (() if on_fix else (parameter,))
        jac = pmap.jacobian(z, p, wrt=wrt)
        h, hx, hp = fixes.evaluate(pmap.embed(z, p), p)
        targets = fixes.targets.copy()
        if on_fix:
            targets[kfix] = w[-1]
        E = np.eye(pmap.system.nx)[:, list(pmap.reduction.kept)]
        sc = fixes.scale[:, None]
        dlam_fix = np.zeros((len(fixes), 1))
        if on_fix:
            dlam_fix[kfix] = -1.0 / fixes.scale[kfix]
        else:
            dlam_fix = hp[:, [names.index(parameter)]] / sc
        top = np.hstack(
            [
                jac.A - np.eye(nz),
                jac.B[:, : len(idx)],
                np.zeros((nz, 1)) if on_fix else jac.B[:, -1:],
            ]
        )
        bottom = np.hstack([hx @ E / sc, hp[:, idx] / sc, dlam_fix])
        R = np.concatenate([jac.z - z, (h - targets) / fixes.scale])
        return R, np.vstack([top, bottom]) * s, jac  # columns scaled: d/d(w/s)

    def tangent(J, prev):
        t = np.linalg.svd(J)[2][-1]
        if prev is None:
            return t if t[-1] * direction >= 0 else -t
        return t if t @ prev >= 0 else -t

    R, J, jac = equations(w)
    if np.abs(R).max() > 1e3 * opts.tol:
        raise ModelError(
            f"continue_gait_family: start is not a fixed point of the map with "
            f"these conditions (residual {np.abs(R).max():.3g}); run "
            f"find_fixed_point with the same fix/free first"
        )
    t = tangent(J, None)
    points = [(w.copy(), jac, t.copy())]
    h, status, message, n_eval = opts.step, "max_points", "", 1
    pbar = bar(progress, total=opts.max_points, desc=f"family in {parameter}", unit="point")
    while len(points) < opts.max_points:
        pbar.update(len(points) - pbar.n)
        w_prev, _, t_prev = points[-1]
        ok, w_new, jac_new, J_new, iters = False, None, None, None, 0
        while not ok:
            pred = w_prev + h * s * t_prev
            ok, w_new, jac_new, J_new, iters, n = _correct(equations, pred, t_prev, s, opts)
            n_eval += n
            if not ok:
                h /= 2
                if h < opts.min_step:
                    status = "step_too_small"
                    message = (
                        f"the corrector failed with step {h:.3g} < min_step at "
                        f"{parameter} = {w_prev[-1]:.6g}"
                    )
                    break
        if not ok:
            break
        t_new = tangent(J_new, t_prev)
        points.append((w_new, jac_new, t_new))
        if iters <= 3:
            h = min(opts.max_step, 1.5 * h)
        if not lo <= w_new[-1] <= hi:
            status, message = "range_left", f"{parameter} left [{lo:g}, {hi:g}]"
            break
    if status == "max_points":
        message = f"stopped after max_points = {opts.max_points} points"
    pbar.close()
    return _family(pmap, points, params_of, parameter, fl_kw, status, message, n_eval)


def join_families(down: GaitFamily, up: GaitFamily) -> GaitFamily:
    """One family from the two branches continued from the same start point in opposite
    directions (``down`` is reversed and put first; the shared start appears once)."""
    import dataclasses

    def cat(a, b):
        return np.concatenate([a[::-1], b[1:]])

    m = max(up.multipliers.shape[1], down.multipliers.shape[1])

    def pad(M):
        out = np.full((M.shape[0], m), np.nan, dtype=complex)
        out[:, : M.shape[1]] = M
        return out

    n_down = len(down.values)
    moved = tuple(dataclasses.replace(b, index=n_down - b.index) for b in down.bifurcations)
    shifted = tuple(dataclasses.replace(b, index=b.index + n_down - 1) for b in up.bifurcations)
    return dataclasses.replace(
        up,
        values=cat(down.values, up.values),
        Z=cat(down.Z, up.Z),
        states=cat(down.states, up.states),
        params=cat(down.params, up.params),
        periods=cat(down.periods, up.periods),
        multipliers=cat(pad(down.multipliers), pad(up.multipliers)),
        spectral_radius=cat(down.spectral_radius, up.spectral_radius),
        stable=cat(down.stable, up.stable),
        bifurcations=moved + shifted,
        status=f"{down.status}/{up.status}",
        message=f"down: {down.message}; up: {up.message}",
        stats={k: down.stats.get(k, 0) + up.stats.get(k, 0) for k in up.stats},
    )


def _correct(equations, pred, t_prev, s, opts):
    w, n = pred.copy(), 0
    for it in range(1, opts.max_corrector_iter + 1):
        try:
            R, J, jac = equations(w)
        except OrbitError:
            return False, None, None, None, it, n + 1
        n += 1
        G = np.concatenate([R, [t_prev @ ((w - pred) / s)]])
        if np.abs(G).max() <= opts.tol:
            return True, w, jac, J, it - 1, n
        JG = np.vstack([J, t_prev])
        dw = np.linalg.lstsq(JG, -G, rcond=None)[0] * s
        if not np.all(np.isfinite(dw)):
            return False, None, None, None, it, n
        w = w + dw
    try:
        R, J, jac = equations(w)
        n += 1
    except OrbitError:
        return False, None, None, None, opts.max_corrector_iter, n
    G = np.concatenate([R, [t_prev @ ((w - pred) / s)]])
    ok = np.abs(G).max() <= opts.tol
    return ok, w, jac, J, opts.max_corrector_iter, n


def _family(pmap, points, params_of, parameter, fl_kw, status, message, n_eval):
    nz = pmap.nz
    Z, states, P, T, mus, rho, stable, tl = [], [], [], [], [], [], [], []
    for w, jac, t in points:
        p = params_of(w)
        fl = floquet_multipliers(pmap, w[:nz], p, jacobian=jac.A, **fl_kw)
        Z.append(w[:nz])
        states.append(pmap.embed(w[:nz], p))
        P.append(p)
        T.append(jac.period)
        mus.append(fl.nontrivial)
        rho.append(fl.spectral_radius)
        stable.append(fl.stable)
        tl.append(t[-1])
    m = max((len(mu) for mu in mus), default=0)
    M = np.full((len(points), m), np.nan, dtype=complex)
    for i, mu in enumerate(mus):
        M[i, : len(mu)] = mu
    values = np.array([w[-1] for w, _, _ in points])
    bifs = _detect(values, np.array(tl), mus)
    return GaitFamily(
        parameter,
        values,
        pmap.coordinates,
        np.array(Z),
        np.array(states),
        np.array(P),
        np.array(T),
        M,
        np.array(rho),
        np.array(stable),
        tuple(bifs),
        status,
        message,
        {"points": len(points), "map_jacobians": n_eval},
    )


def _detect(values, tlam, mus, deadband: float = 1e-6) -> list[Bifurcation]:
    """Sign changes of the test functions between consecutive points; values within
    ``deadband`` of zero count as zero (a multiplier that sits at -1 or on the unit
    circle for structural reasons must not be reported at every step)."""

    def crosses(a, b):
        return abs(a) > deadband and abs(b) > deadband and a * b < 0

    def tests(mu):
        mu = np.asarray(mu, dtype=complex)
        cplx = mu[np.abs(mu.imag) > 1e-9]
        ns = (np.abs(cplx).max() - 1.0) if cplx.size else np.nan
        return (float(np.prod(1 + mu).real), float(np.prod(mu - 1).real), ns)

    out = []
    for i in range(1, len(values)):
        a, b = values[i - 1], values[i]

        def where(fa, fb, a=a, b=b):
            return float(a + (b - a) * fa / (fa - fb)) if fa != fb else float(a)

        fold = crosses(tlam[i - 1], tlam[i])
        (fa, ga, na), (fb, gb, nb) = tests(mus[i - 1]), tests(mus[i])
        here = tuple(complex(m) for m in mus[i])
        if fold:
            out.append(Bifurcation("fold", i, where(tlam[i - 1], tlam[i]), here))
        if crosses(fa, fb):
            out.append(Bifurcation("flip", i, where(fa, fb), here))
        if crosses(ga, gb) and not fold:
            out.append(Bifurcation("branch", i, where(ga, gb), here))
        if np.isfinite(na) and np.isfinite(nb) and crosses(na, nb):
            out.append(Bifurcation("neimark_sacker", i, where(na, nb), here))
    return out

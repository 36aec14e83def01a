"""The outer loop of Mombaur's two-level stability optimisation with the inner periodic
optimal control problem re-solved for every trial design (K. Mombaur, "Performing
open-loop stable flip-flops", Fast Motions 2006, Sect. 4, Fig. 5), and the smooth
criterion of the later literature.

* :class:`OCPSpectralRadius`: ``rho(p)`` where, for each trial of the model parameters
  ``p``, ``solve(params)`` solves the inner periodic OCP (actuator patterns, initial values
  and cycle time free, eq. (20)) and returns the periodic solution's fixed point and Floquet
  analysis. Same interface as :class:`~eigengait.ocp.stability.SpectralRadius`, so
  :func:`~eigengait.ocp.stability.minimize_spectral_radius` (scipy's bounded Nelder-Mead
  with restarts) drives it. A trial whose inner problem fails counts as no gait
  (``failure_value``).
* :func:`smoothed_spectral_radius`: the smooth alternative to ``rho`` (Diehl, Mombaur and
  Noll, "Stability optimization of hybrid periodic systems via a smooth criterion", IEEE
  TAC 54 (2009) 1875-1880; the smoothed spectral radius of Vanbiervliet et al. 2009):
  ``rho_eps(C)`` is the ``r > rho(C)`` at which the solution ``P`` of the discrete
  Lyapunov equation ``(C/r) P (C/r)^T - P + I = 0`` has ``trace(P) = 1/eps``. It is
  differentiable in ``C``, at least ``rho(C)`` and tends to it as ``eps -> 0``; ``rho_eps
  < 1`` proves ``rho < 1``. With it the outer problem is smooth and a gradient method
  (scipy's L-BFGS-B with box bounds) applies (``method="smooth"``).

How the Nelder-Mead of :func:`~eigengait.ocp.stability.minimize_spectral_radius` departs
from the plain method (the chapter lists its modifications of Nelder-Mead 1965): box
constraints handled directly (scipy's ``bounds``: trial points are clipped into the box, no
penalty), an initial simplex scaled to each variable's box width, restarts from the best
point with a fresh simplex as the globalisation strategy; the chapter's multiple expansions,
its different contraction direction and its shrink rule are not reproduced (scipy's
reflection / expansion / contraction / shrink steps are the classical ones).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
from scipy.linalg import solve_discrete_lyapunov
from scipy.optimize import brentq, minimize

from eigengait.errors import ModelError
from eigengait.ocp.stability import RadiusEvaluation, SpectralRadius
from eigengait.orbits import FixedPoint, Floquet, OrbitError

InnerSolve = Callable[[dict], tuple[FixedPoint, Floquet]]


def smoothed_spectral_radius(matrix: np.ndarray, eps: float = 1e-2) -> float:
    """``rho_eps(C)`` (module docstring) of a square matrix ``C`` (n, n)."""
    C = np.asarray(matrix, dtype=float)
    if C.ndim != 2 or C.shape[0] != C.shape[1] or not np.all(np.isfinite(C)):
        raise ModelError(f"expected a finite square matrix, got shape {C.shape}")
    if not (np.isfinite(eps) and eps > 0):
        raise ModelError(f"eps must be positive, got {eps}")
    n = C.shape[0]
    rho = float(np.abs(np.linalg.eigvals(C)).max())

    def gap(r):
        P = solve_discrete_lyapunov(C / r, np.eye(n))
        return eps * float(np.trace(P)) - 1.0

    # trace(P) >= n for every r > rho and grows without bound as r -> rho: with eps n < 1
    # the gap is positive just above rho and negative for large r
    lo = max(rho, 1e-12) * (1 + 1e-9)
    if eps * n >= 1:
        raise ModelError(f"eps must be below 1/n = {1 / n:g} for an n = {n} matrix")
    hi = max(2 * lo, 1.0)
    while gap(hi) > 0:
        hi *= 2
    return float(brentq(gap, lo, hi, xtol=1e-12))


class OCPSpectralRadius:
    """``rho(values)`` with the inner periodic OCP re-solved for every trial: ``solve``
    takes the full parameter overrides (``base`` and the free ``values``) and returns the
    fixed point and Floquet analysis of the periodic solution (raising
    :class:`~eigengait.orbits.OrbitError` or :class:`~eigengait.errors.ModelError` when
    there is none). ``criterion``: ``"rho"`` (the chapter's eq. (29)) or ``"smoothed"``
    (:func:`smoothed_spectral_radius` with ``eps``)."""

    def __init__(
        self,
        solve: InnerSolve,
        free: Sequence[str],
        *,
        base: Mapping[str, float] | None = None,
        failure_value: float = 10.0,
        criterion: str = "rho",
        eps: float = 1e-2,
    ) -> None:
        if criterion not in ("rho", "smoothed"):
            raise ModelError(f"criterion must be 'rho' or 'smoothed', got {criterion!r}")
        self.free, self.solve, self.base = tuple(free), solve, dict(base or {})
        if not self.free:
            raise ModelError("free must name at least one parameter to optimise over")
        self.failure_value, self.criterion, self.eps = float(failure_value), criterion, eps
        self.evaluations: list[RadiusEvaluation] = []

    def params_at(self, values) -> dict[str, float]:
        v = np.asarray(values, dtype=float).ravel()
        return {**self.base, **dict(zip(self.free, map(float, v), strict=True))}

    def evaluate(self, values) -> RadiusEvaluation:
        values = np.asarray(values, dtype=float).ravel()
        if values.size != len(self.free) or not np.all(np.isfinite(values)):
            raise ModelError(f"values must be {len(self.free)} finite numbers {self.free}")
        try:
            fp, fl = self.solve(self.params_at(values))
            value = fl.spectral_radius
            if self.criterion == "smoothed":
                value = smoothed_spectral_radius(fp.jacobian, self.eps)
            ev = RadiusEvaluation(values, float(value), fp, fl, fp.message)
        except (OrbitError, ModelError, RuntimeError) as err:
            ev = RadiusEvaluation(values, float("nan"), None, None, str(err))
        self.evaluations.append(ev)
        return ev

    __call__ = SpectralRadius.__call__  # the radius, or failure_value without a gait


def minimize_smooth(
    objective: OCPSpectralRadius,
    start: Sequence[float],
    bounds: Mapping[str, tuple[float, float]],
    *,
    max_evaluations: int = 200,
    step: float = 1e-3,
):
    """The smooth alternative: L-BFGS-B (box bounds) on the smoothed criterion with
    forward-difference gradients of step ``step`` (each costs ``len(free)``
    inner solves). Returns scipy's ``OptimizeResult``; every trial is in
    ``objective.evaluations``."""
    if objective.criterion != "smoothed":
        raise ModelError("minimize_smooth needs an OCPSpectralRadius with criterion='smoothed'")
    lo = np.array([bounds[f][0] for f in objective.free], dtype=float)
    hi = np.array([bounds[f][1] for f in objective.free], dtype=float)
    x0 = np.asarray(start, dtype=float)
    return minimize(
        objective,
        x0,
        method="L-BFGS-B",
        bounds=list(zip(lo, hi, strict=True)),
        options={"maxfun": max_evaluations, "eps": step},
    )

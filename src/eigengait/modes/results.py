"""Result objects of the modal analysis: frozen dataclasses of numpy arrays.

Every result has ``to_dict()`` (JSON-ready: numpy arrays become nested lists, non-finite
floats become ``None``), ``save(path)`` (a ``.json`` file) and, where a figure makes
sense, ``plot(path)`` (drawn by :mod:`eigengait.viz.modes_plots` on a headless canvas).

Iterative algorithms (modal matching, modal dynamics matching) report numerical
non-convergence through ``status`` and ``message``; by default they raise
:class:`MatchingError`, which carries the result with the best point found
(``throw=False`` returns it instead).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from eigengait.errors import SimulationError
from eigengait.serialize import jsonable


class _Result:
    """Shared ``to_dict``/``save`` of the result dataclasses (fields named in ``_skip``
    are left out of the dictionary)."""

    _skip: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        out = {"kind": type(self).__name__}
        for f in fields(self):  # type: ignore[arg-type]
            if f.name not in self._skip:
                out[f.name] = jsonable(getattr(self, f.name))
        return out

    def save(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as JSON to ``path`` (must end in ``.json``)."""
        path = Path(path)
        if path.suffix.lower() != ".json":
            raise ValueError(f"save: the file must end in .json, got {str(path)!r}")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), allow_nan=False, indent=1))
        return path


@dataclass(frozen=True)
class LinearModes(_Result):
    """Linear modes ``lambda M w = K w`` at one configuration (eigenmodes paper eqs. 3-6,
    modal matching paper eqs. 11-12).

    Attributes
    ----------
    model, coordinates:
        Model name and the coordinates of the eigenvectors (``"joint"``, ``"task:NAME"``
        or ``"stance:CONTACTS"``).
    configuration:
        The configuration variables (name -> value) the matrices were evaluated at.
    component_names:
        Names of the ``n`` eigenvector components (rows of ``eigenvectors``).
    eigenvalues:
        ``lambda_i = omega_i^2``, ascending, shape ``(n,)``.
    eigenvectors:
        Columns ``w_i``, shape ``(n, n)``, normalised as ``normalization`` says
        (``"unit"``: ``|w| = 1``; ``"mass"``: ``w^T M w = 1``), sign: the largest
        component positive (ties: the first), or ``w^T target >= 0`` for the selected
        mode when a target was given.
    omega, frequency_hz:
        ``sqrt(lambda)`` [rad/s] and ``omega / 2 pi`` [Hz] (NaN for ``lambda < 0``).
    mass_matrix, stiffness_matrix:
        The pencil ``(M, K)``, shape ``(n, n)``.
    selected, target:
        Index of the mode closest to ``target`` (unit vector) or ``None``.
    """

    model: str
    coordinates: str
    configuration: dict[str, float]
    component_names: tuple[str, ...]
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    omega: np.ndarray
    frequency_hz: np.ndarray
    mass_matrix: np.ndarray
    stiffness_matrix: np.ndarray
    normalization: str = "unit"
    with_gravity: bool = False
    selected: int | None = None
    target: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.eigenvalues.size)

    def mode(self, index: int | None = None) -> np.ndarray:
        """Eigenvector ``index`` (default: the selected mode), shape ``(n,)``."""
        index = self.selected if index is None else index
        if index is None:
            raise ValueError("mode(): give an index, or compute the modes with a target")
        return self.eigenvectors[:, index].copy()


@dataclass(frozen=True)
class ModeField(_Result):
    """Linear modes over a grid of two configuration variables.

    ``eigenvalues`` has shape ``(n_a, n_b, n)`` and ``eigenvectors`` ``(n_a, n_b, n, n)``
    (columns are modes), for the grid ``axes[0] x axes[1]`` with values ``grid[0]``
    ``(n_a,)`` and ``grid[1]`` ``(n_b,)``; the other variables are fixed at ``fixed``.
    Signs are made continuous over the grid (each vector agrees with its neighbour).
    """

    model: str
    coordinates: str
    axes: tuple[str, str]
    grid: tuple[np.ndarray, np.ndarray]
    fixed: dict[str, float]
    component_names: tuple[str, ...]
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray

    def plot(self, path: str | Path | None = None, **kwargs):
        from eigengait.viz.modes_plots import plot_mode_field

        return plot_mode_field(self, path, **kwargs)


@dataclass(frozen=True)
class ModeDerivatives(_Result):
    """Derivatives of eigenvalues and eigenvectors with respect to ``variables``
    (modal matching paper, Appendix B, eqs. 24-26).

    ``eigenvalues`` ``(m,)`` and ``eigenvectors`` ``(n, m)`` of the ``m`` requested modes
    ``indices``; ``d_eigenvalues`` ``(m, nz)``; ``d_eigenvectors`` ``(m, n, nz)``, i.e.
    ``d_eigenvectors[k, :, i] = dw_k / dz_i``.
    """

    model: str
    coordinates: str
    variables: tuple[str, ...]
    indices: tuple[int, ...]
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    d_eigenvalues: np.ndarray
    d_eigenvectors: np.ndarray
    normalization: str = "unit"


@dataclass(frozen=True)
class InvarianceResult(_Result):
    """Residual of the nonlinear eigenvector condition (eigenmodes paper, Definition 1,
    eq. 7) over a grid of ``(z, zd)``.

    ``residual[i, j] = min_zdd |M(q0 + w z) w zdd + b(q0 + w z, w zd) + dU_e/dq|`` at
    ``z[i]``, ``zd[j]`` [generalized force]; ``relative`` divides by the norm of the force
    ``|b + dU_e/dq|`` (where it is nonzero); ``zdd`` is the minimising acceleration.
    """

    model: str
    w: np.ndarray
    q0: np.ndarray
    z: np.ndarray
    zd: np.ndarray
    residual: np.ndarray
    relative: np.ndarray
    zdd: np.ndarray
    equilibrium_residual: float

    @property
    def max_residual(self) -> float:
        return float(np.max(self.residual))

    @property
    def max_relative(self) -> float:
        return float(np.max(self.relative))


@dataclass(frozen=True)
class ModeDistance(_Result):
    """Distance of a motion from the eigenmode set W of Definition 2 (eigenmodes paper).

    ``distance_q[k] = |Wbar^T (q(t_k) - q0)|`` and ``distance_qd[k] = |Wbar^T qd(t_k)|``
    with ``Wbar`` an orthonormal basis of ``ker(w^T)``; ``amplitude`` is the motion along
    ``w``, ``w^T (q - q0) / |w|^2``. With a modal matrix ``W``, ``z = W^-1 q`` and ``zd``
    (shape ``(N, n)``) are included (eq. 12/22). ``straightness`` is the ratio of the
    second to the first singular value of the centred samples of ``q`` (0 for a straight
    line).
    """

    model: str
    w: np.ndarray
    q0: np.ndarray
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    distance_q: np.ndarray
    distance_qd: np.ndarray
    amplitude: np.ndarray
    straightness: float
    W: np.ndarray | None = None
    z: np.ndarray | None = None
    zd: np.ndarray | None = None
    label: str = ""

    @property
    def max_distance(self) -> float:
        return float(max(np.max(self.distance_q), np.max(self.distance_qd)))


@dataclass(frozen=True)
class MatchResult(_Result):
    """Modal matching (modal matching paper, eqs. 14-18): iterate the configuration until
    the selected mode points along ``target``.

    ``path`` ``(k + 1, nz)`` holds every iterate of the variables ``variables`` (the start
    first), ``modes`` ``(k + 1, n)`` the selected mode at each, ``residuals`` ``(k + 1,)``
    the error ``|w - target|`` (unit vectors, sign aligned) and ``angles`` the angle
    between them [rad]. ``status`` is ``"converged"``, ``"max_iterations"``,
    ``"singular_jacobian"`` (the mode cannot be turned further: the target is probably
    unreachable), ``"repeated_eigenvalue"`` (the selected mode crosses another one) or
    ``"left_domain"`` (no step keeps M positive definite); ``variables``
    of the best point found are in ``best`` (the last point when converged).
    """

    model: str
    coordinates: str
    form: str
    variables: tuple[str, ...]
    component_names: tuple[str, ...]
    target: np.ndarray
    status: str
    message: str
    iterations: int
    residual: float
    best: dict[str, float]
    mode: np.ndarray
    eigenvalue: float
    path: np.ndarray
    modes: np.ndarray
    residuals: np.ndarray
    angles: np.ndarray
    stats: dict = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    def plot(self, path: str | Path | None = None, **kwargs):
        from eigengait.viz.modes_plots import plot_matching_history

        return plot_matching_history(self, path, **kwargs)


@dataclass(frozen=True)
class DesignResult(_Result):
    """Modal dynamics matching (eigenmodes paper, Problem 1 and Appendix): design
    parameters ``free`` chosen so that the task-space eigenvectors match ``desired``
    over the configurations ``configurations``.

    ``history`` ``(k + 1, N1)`` holds the free parameters of every iterate and
    ``objective`` ``(k + 1,)`` eq. 8, ``sum_j sum_i |w_i(q_j) - w_i^des|^2 / 2``;
    ``errors`` ``(Nq, n)`` the angle [rad] between each achieved and desired eigenvector
    at the final parameters; ``max_error`` its maximum.
    """

    model: str
    coordinates: str
    free: tuple[str, ...]
    status: str
    message: str
    iterations: int
    parameters: dict[str, float]
    start: dict[str, float]
    objective: np.ndarray
    history: np.ndarray
    configurations: np.ndarray
    desired: np.ndarray
    errors: np.ndarray
    max_error: float
    stats: dict = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    def plot(self, path: str | Path | None = None, **kwargs):
        from eigengait.viz.modes_plots import plot_design_history

        return plot_design_history(self, path, **kwargs)


class MatchingError(SimulationError):
    """An iterative modal matching did not converge; ``result`` (also ``partial``) holds
    the best point found and ``status`` the reason (see :class:`MatchResult`). A
    :class:`~eigengait.errors.SimulationError`: numerical trouble, not bad input."""

    def __init__(self, message: str, *, result: MatchResult | DesignResult) -> None:
        super().__init__(message, status=result.status, partial=result)
        self.result = result

"""Linear modes: the generalized eigenproblem ``lambda M w = K w`` at a configuration.

Eigenmodes paper (Lakatos, Friedl, Albu-Schaeffer, RA-L 2017) eqs. 3-6: linearising
``M(q) qdd + b = -dU_e/dq`` at ``q0`` gives ``M(q0) dqdd = -K(q0) dq`` and the harmonic
ansatz gives ``lambda M w = K w`` with ``|w| = 1``, ``lambda = omega^2``. The modal
matching paper (RA-L 2016) eqs. 11-12 poses the same problem in task coordinates and
selects the mode ``k = argmin_i |w_i - w_des|`` closest to a desired direction.

* :func:`generalized_modes` solves a numeric pencil (checks symmetry and definiteness);
* :func:`linear_modes` evaluates a model's pencil (joint, task or stance coordinates, see
  :mod:`eigengait.modes.pencil`) and solves it;
* :func:`select_mode` picks the mode closest to a direction (sign-free distance);
* :func:`mode_field` evaluates the modes over a grid of two configuration variables.

Sign convention: an eigenvector is only defined up to sign; the component of largest
magnitude is made positive (ties within 1e-9 relative: the first of them), and a mode
selected by a target is turned so that ``w^T target >= 0``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg

from eigengait.errors import ModelError, unknown_name
from eigengait.model.hybrid import HybridSystem
from eigengait.modes.pencil import ModalPencil, modal_pencil
from eigengait.modes.results import LinearModes, ModeField

Normalization = Literal["unit", "mass"]
StiffnessCheck = Literal["definite", "semidefinite", "any"]


@dataclass(frozen=True)
class ModeOptions:
    """How linear modes are computed.

    Attributes
    ----------
    normalize:
        ``"unit"`` (``|w| = 1``, eq. 6 of the eigenmodes paper) or ``"mass"``
        (``w^T M w = 1``).
    with_gravity:
        Add the Hessian of the gravity potential to ``K`` (footnote 2 of the paper).
    stiffness:
        ``"definite"``: ``K`` must be positive definite (all modes oscillate);
        ``"semidefinite"``: zero eigenvalues (rigid-body modes) allowed; ``"any"``: also
        negative ones (unstable directions; their frequency is NaN).
    tol:
        Relative tolerance of the symmetry and definiteness checks.
    """

    normalize: Normalization = "unit"
    with_gravity: bool = False
    stiffness: StiffnessCheck = "definite"
    tol: float = 1e-10

    def __post_init__(self) -> None:
        if self.normalize not in ("unit", "mass"):
            raise ModelError(
                f"ModeOptions.normalize must be 'unit' or 'mass', got {self.normalize!r}"
            )
        if self.stiffness not in ("definite", "semidefinite", "any"):
            raise ModelError(
                f"ModeOptions.stiffness must be 'definite', 'semidefinite' or "
                f"'any', got {self.stiffness!r}"
            )
        if not 0 < self.tol < 1:
            raise ModelError(f"ModeOptions.tol must be in (0, 1), got {self.tol}")


def _check_pencil(K: np.ndarray, M: np.ndarray, options: ModeOptions) -> None:
    for name, A in (("K", K), ("M", M)):
        if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape != K.shape:
            raise ModelError(
                f"{name} must be a square matrix of the shape of K, got {A.shape} (K is {K.shape})"
            )
        if not np.all(np.isfinite(A)):
            raise ModelError(f"{name} contains NaN or infinite entries")
        scale = max(np.abs(A).max(), 1e-300)
        if np.abs(A - A.T).max() > options.tol * scale:
            raise ModelError(
                f"{name} is not symmetric (asymmetry "
                f"{np.abs(A - A.T).max():.3g}); the eigenproblem needs "
                f"symmetric M and K"
            )
    eig_M = np.linalg.eigvalsh(0.5 * (M + M.T))
    if eig_M.min() <= options.tol * max(abs(eig_M).max(), 1e-300):
        raise ModelError(
            f"M is not positive definite (smallest eigenvalue {eig_M.min():.3g}, largest "
            f"{eig_M.max():.3g}): check masses and inertias, or the configuration (a "
            f"singular task map, e.g. a stretched knee, makes the task-space inertia "
            f"singular)"
        )
    if options.stiffness == "any":
        return
    eig_K = np.linalg.eigvalsh(0.5 * (K + K.T))
    floor = options.tol * max(abs(eig_K).max(), 1e-300)
    if options.stiffness == "definite" and eig_K.min() <= floor:
        raise ModelError(
            f"K is not positive definite (smallest eigenvalue {eig_K.min():.3g}): a zero "
            f"eigenvalue is a rigid-body mode (a free-floating base: use a stance), a "
            f"negative one an unstable direction; pass ModeOptions(stiffness="
            f"'semidefinite') or 'any' to accept them (command line: --stiffness)"
        )
    if options.stiffness == "semidefinite" and eig_K.min() < -floor:
        raise ModelError(
            f"K has a negative eigenvalue ({eig_K.min():.3g}); pass "
            f"ModeOptions(stiffness='any') to accept unstable directions"
        )


def sign_convention(w: np.ndarray) -> np.ndarray:
    """``w`` with its largest-magnitude component positive (ties within 1e-9 relative:
    the first of them)."""
    a = np.abs(w)
    k = int(np.flatnonzero(a >= (1 - 1e-9) * a.max())[0])
    return w if w[k] >= 0 else -w


def generalized_modes(K, M, *, options: ModeOptions | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Solve ``lambda M w = K w`` for symmetric ``K`` and positive definite ``M``.

    Returns ``(lam, W)``: eigenvalues ascending ``(n,)`` and eigenvectors as columns
    ``(n, n)`` normalised by ``options.normalize`` with :func:`sign_convention`.
    Raises :class:`~eigengait.errors.ModelError` for a malformed pencil, an ``M`` that is
    not positive definite or a ``K`` that violates ``options.stiffness``.
    """
    options = options or ModeOptions()
    K, M = np.atleast_2d(np.asarray(K, float)), np.atleast_2d(np.asarray(M, float))
    _check_pencil(K, M, options)
    lam, W = scipy.linalg.eigh(0.5 * (K + K.T), 0.5 * (M + M.T))  # W^T M W = I
    if options.normalize == "unit":
        W = W / np.linalg.norm(W, axis=0)
    W = np.column_stack([sign_convention(W[:, i]) for i in range(W.shape[1])])
    return lam, W


def unit(v, n: int | None = None, what: str = "target") -> np.ndarray:
    """``v / |v|`` with a check of size and length."""
    v = np.asarray(v, dtype=float).ravel()
    if n is not None and v.size != n:
        raise ModelError(f"{what} must have {n} components, got {v.size}")
    norm = np.linalg.norm(v)
    if not np.isfinite(norm) or norm == 0:
        raise ModelError(f"{what} must be a finite nonzero vector, got {v}")
    return v / norm


def angle_between(w, t) -> float:
    """The angle [rad] in ``[0, pi/2]`` between the lines along ``w`` and ``t`` (accurate
    for small angles: ``atan2(|w x t|, |w . t|)``)."""
    w, t = unit(w, what="w"), unit(t, what="t")
    c = float(w @ t)
    return float(np.arctan2(np.linalg.norm(w - c * t), abs(c)))


def select_mode(W: np.ndarray, target) -> tuple[int, np.ndarray]:
    """Index ``k`` of the column of ``W`` closest to the direction ``target``
    (``argmin_i min(|w_i - t|, |w_i + t|)`` of unit vectors, modal matching paper IV-B)
    and that column turned so that ``w^T t >= 0``."""
    t = unit(target, W.shape[0])
    V = W / np.linalg.norm(W, axis=0)
    cos = V.T @ t
    k = int(np.argmax(np.abs(cos)))
    return k, (W[:, k] if cos[k] >= 0 else -W[:, k]).copy()


def linear_modes(
    system: HybridSystem,
    q: Mapping[str, float] | Sequence[float] | None = None,
    *,
    params: Mapping[str, float] | None = None,
    inputs: Mapping[str, float] | None = None,
    state: Mapping[str, float] | None = None,
    d: Sequence[float] | None = None,
    task: str | None = None,
    stance=None,
    target: Sequence[float] | None = None,
    options: ModeOptions | None = None,
) -> LinearModes:
    """Linear modes of ``system`` at the configuration ``q``.

    Parameters
    ----------
    system:
        A model with :class:`~eigengait.model.mechanics.Mechanics`.
    q:
        Coordinates (mapping name -> value, unset: the model's default state; or a vector
        of ``nq``).
    params, inputs, state:
        Parameter, input and other state values (e.g. spring rest positions ``theta``;
        foot anchors of models whose potentials use them).
    d:
        Artificial stance coordinates (default zeros; stance only).
    task, stance:
        Task coordinates (``"polar"``, a point name) or a constrained stance (a contact
        name such as ``"foot"``, a :class:`~eigengait.modes.stance.Stance`); default:
        joint coordinates.
    target:
        A desired direction (``n`` components): the closest mode is ``selected``.
    options:
        :class:`ModeOptions` (normalisation, gravity Hessian, stiffness check).

    Returns
    -------
    LinearModes
        Eigenvalues ``(n,)``, eigenvectors ``(n, n)``, frequencies, the pencil.
    """
    options = options or ModeOptions()
    pencil = modal_pencil(system, task=task, stance=stance, with_gravity=options.with_gravity)
    z = pencil.configuration(q, d)
    rest, p, u = pencil.arguments(params, inputs, state)
    return modes_at(pencil, z, rest, p, u, options=options, target=target)


def modes_at(
    pencil: ModalPencil, z, rest, p, u, *, options: ModeOptions, target=None
) -> LinearModes:
    """:func:`linear_modes` for numeric pencil arguments (used by the iterations)."""
    M, K = pencil.evaluate(z, rest, p, u)
    lam, W = generalized_modes(K, M, options=options)
    selected, t = None, None
    if target is not None:
        t = unit(target, pencil.n)
        selected, w_sel = select_mode(W, t)
        W[:, selected] = w_sel
    with np.errstate(invalid="ignore"):
        omega = np.sqrt(lam)
    return LinearModes(
        model=pencil.system.name,
        coordinates=pencil.coordinates,
        configuration=dict(zip(pencil.variable_names, map(float, z), strict=True)),
        component_names=pencil.component_names,
        eigenvalues=lam,
        eigenvectors=W,
        omega=omega,
        frequency_hz=omega / (2 * np.pi),
        mass_matrix=M,
        stiffness_matrix=K,
        normalization=options.normalize,
        with_gravity=options.with_gravity,
        selected=selected,
        target=t,
    )


def mode_field(
    system: HybridSystem,
    axes: Mapping[str, Sequence[float]],
    q: Mapping[str, float] | None = None,
    *,
    params=None,
    inputs=None,
    state=None,
    task: str | None = None,
    stance=None,
    options: ModeOptions | None = None,
) -> ModeField:
    """Linear modes over the grid of two coordinates ``axes`` (name -> values), the
    other coordinates fixed at ``q`` (default state). Eigenvector signs are made
    continuous along the grid (each agrees with its predecessor). Points where the pencil
    is singular or fails ``options`` (a stretched knee) are NaN; if every point fails,
    :class:`ModelError`."""
    options = options or ModeOptions()
    if len(axes) != 2:
        raise ModelError(f"mode_field needs exactly two axes, got {list(axes)}")
    pencil = modal_pencil(system, task=task, stance=stance, with_gravity=options.with_gravity)
    for name in axes:
        if name not in pencil.q_names:
            raise unknown_name("coordinate", name, pencil.q_names)
    (a_name, a_vals), (b_name, b_vals) = (
        (k, np.asarray(v, float).ravel()) for k, v in axes.items()
    )
    rest, p, u = pencil.arguments(params, inputs, state)
    base = dict(q or {})
    n = pencil.n
    lam = np.full((a_vals.size, b_vals.size, n), np.nan)
    vec = np.full((a_vals.size, b_vals.size, n, n), np.nan)
    prev_row, failed = None, 0
    for i, a in enumerate(a_vals):
        prev = prev_row
        for j, b in enumerate(b_vals):
            z = pencil.configuration({**base, a_name: a, b_name: b})
            try:
                lam[i, j], W = generalized_modes(
                    *pencil.evaluate(z, rest, p, u)[::-1], options=options
                )
            except ModelError:  # a singular point of the grid (stretched knee): NaN
                failed += 1
                continue
            if prev is not None:
                W = W * np.where(np.sum(W * prev, axis=0) < 0, -1.0, 1.0)
            vec[i, j] = W
            prev = W
            if j == 0:
                prev_row = W
    if failed == lam.shape[0] * lam.shape[1]:
        raise ModelError(
            f"mode_field: the modes could not be computed at any point of the "
            f"grid (e.g. at {a_name}={a_vals[0]:.6g}, {b_name}={b_vals[0]:.6g}: "
            f"see linear_modes there for the reason)"
        )
    fixed = {
        k: v
        for k, v in zip(pencil.q_names, pencil.as_q(pencil.configuration(base)), strict=True)
        if k not in axes
    }
    return ModeField(
        model=system.name,
        coordinates=pencil.coordinates,
        axes=(a_name, b_name),
        grid=(a_vals, b_vals),
        fixed=fixed,
        component_names=pencil.component_names,
        eigenvalues=lam,
        eigenvectors=vec,
    )

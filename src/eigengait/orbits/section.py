"""Poincare sections of a hybrid system and the reduced coordinates on them.

A section is either a named event of the model (``"apex"``, ``"touchdown"``,
``"heelstrike"``: the map runs from just after one occurrence to just after the next, so
the section state is the post-reset state) or a hyperplane ``n . x = c`` crossed in a
stated direction inside one mode (:class:`Hyperplane`; it is added to the model as an
extra self-transition with the identity reset, named ``"section"``).

Reduced coordinates (spec M2, "remove directions that are not periodic"): the full map
``x+ = P(x)`` has, in a state ordering ``(K, D)``, the block structure

    DP = [[A, B], [C, E]]

A coordinate ``j`` is dropped when

* its row of ``DP`` is zero: the section fixes it (``vy = 0`` at an apex, the clock
  ``tau = 0`` after a heel strike); it is held at the value the section gives it;
* its column restricted to the other kept rows is zero: the rest of the state does not
  depend on it (the forward position ``x`` of a runner, which is cyclic, or a foot anchor
  that the next touchdown overwrites).

Before that, translation symmetries are factored out: a direction ``v`` (e.g. ``x`` and
the foot anchor ``x_foot`` together) along which every flow and guard is invariant and
every reset equivariant (``J_f v = 0``, ``J_g v = 0``, ``J_r v = v``, found numerically as
a null space, :func:`translation_symmetries`) lets the map be translated back along
``v`` after each return so that its reference coordinate (the first one, ``x``) keeps its
start value; the reference coordinate is dropped as non-periodic and the others become
positions relative to it. Without this a runner whose stance foot is part of the section
state (a touchdown section) would have no fixed point.

Both rules make ``DP`` block triangular, so the multipliers of the reduced map ``A`` are
exactly the multipliers of ``DP`` without the trivial ones of the dropped block. The test
is numeric (entries below ``zero_tol`` times the largest entry), made at the guess; pass
``coordinates=`` to choose the reduced coordinates yourself.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from eigengait.errors import ModelError, unknown_name
from eigengait.model.hybrid import HybridSystem, Transition

SECTION_EVENT = "section"


@dataclass(frozen=True)
class Hyperplane:
    """The section ``sum_i normal[i] * x_i = offset`` crossed in ``direction`` in ``mode``.

    ``direction="falling"`` fires when ``n . x - c`` goes from positive to negative. A
    hyperplane that coincides with a guard of the model in the same mode (``vy = 0`` in
    the flight of a runner with an ``apex`` event) never fires: the model's own event
    takes the crossing; use that event as the section instead.
    """

    normal: Mapping[str, float]
    offset: float = 0.0
    direction: str = "falling"
    mode: str | None = None

    def __post_init__(self) -> None:
        if not self.normal:
            raise ModelError("Hyperplane: normal must name at least one state, got {}")
        if self.direction not in ("falling", "rising"):
            raise ModelError(
                f"Hyperplane: direction must be 'falling' or 'rising', got {self.direction!r}"
            )
        if not np.isfinite(self.offset):
            raise ModelError(f"Hyperplane: offset must be finite, got {self.offset}")

    def describe(self) -> str:
        terms = " + ".join(f"{v:g}*{k}" for k, v in self.normal.items())
        return f"{terms} = {self.offset:g} ({self.direction})"


def resolve_section(
    system: HybridSystem, section: str | Hyperplane, mode: str | None = None
) -> tuple[HybridSystem, str, str]:
    """``(system, event name, start mode)`` of a section.

    For an event section the start mode is the target mode of the event (it must be unique
    unless ``mode`` is given). A :class:`Hyperplane` returns a copy of the system with the
    section transition added.
    """
    if isinstance(section, Hyperplane):
        start = section.mode or mode or system.initial_mode
        system.mode_index(start)
        normal = ca.SX.zeros(1)
        for name, weight in section.normal.items():
            if name not in system.state_names:
                raise unknown_name("state", name, system.state_names)
            normal += float(weight) * system.x[system.state_names.index(name)]
        if SECTION_EVENT in system.event_names:
            raise ModelError(f"{system.name} already has an event named {SECTION_EVENT!r}")
        tr = Transition(
            SECTION_EVENT, start, start, normal - float(section.offset), section.direction, system.x
        )
        augmented = dataclasses.replace(system, transitions=(*system.transitions, tr))
        return augmented, SECTION_EVENT, start
    if not isinstance(section, str):
        raise TypeError(
            f"section must be an event name or a Hyperplane, got {type(section).__name__}"
        )
    idx = system.events_named(section)
    targets = {system.transitions[i].target for i in idx}
    if None in targets:
        raise ModelError(
            f"{system.name}: the event {section!r} ends the run (no target mode) "
            f"and cannot be a Poincare section"
        )
    if mode is not None:
        system.mode_index(mode)
        if mode not in targets:
            raise ModelError(
                f"{system.name}: the event {section!r} never enters mode {mode!r} "
                f"(it enters {sorted(targets)})"
            )
        return system, section, mode
    if len(targets) > 1:
        raise ModelError(
            f"{system.name}: the event {section!r} enters several modes "
            f"{sorted(targets)}; choose the start mode with mode="
        )
    return system, section, targets.pop()


@dataclass(frozen=True)
class Translation:
    """A translation symmetry: generator ``vector`` (nx,) with ``vector[reference] = 1``."""

    reference: int
    vector: np.ndarray


def translation_symmetries(
    system: HybridSystem, x: np.ndarray, p: np.ndarray, u: np.ndarray, *, tol: float = 1e-9
) -> list[Translation]:
    """Directions ``v`` with ``J_f v = 0`` in every mode, ``J_g v = 0`` for every guard and
    ``J_r v = v`` for every reset; returned in reduced row-echelon form.

    The Jacobians are evaluated at ``x`` and at random states around it on three scales
    (5 %, 30 % and 100 % of each coordinate, at least 0.05, 0.3 and 1 in absolute terms),
    so that a coincidence at one point does not count: a compliant ground is flat while
    the foot is in the air, and only states with the foot in the ground show that the
    height is not a symmetry. Each row is normalised before the null space is taken
    (deep ground penetration makes some rows 1e6 times larger than others), and every
    candidate must then pass a scale-free test at all those states: each row of ``J v`` is
    at most ``tol`` times the sum ``|J_i| |v|`` it is made of.
    """
    rows = [
        *(m.flow for m in system.modes.values()),
        *(tr.guard for tr in system.transitions),
        *(tr.reset - system.x for tr in system.transitions),
    ]
    if not rows:
        return []
    expr = ca.vertcat(*rows)
    fn = ca.Function(
        "symmetry_test", [system.t, system.x, system.p, system.u], [ca.jacobian(expr, system.x)]
    )
    rng = np.random.default_rng(7)
    size = np.maximum(1.0, np.abs(x))
    states = [x] + [
        x + scale * rng.standard_normal(x.size) * size for scale in (0.05, 0.3, 1.0) for _ in (0, 1)
    ]
    mats = []
    for xx in states:
        J = np.array(fn(0.0, xx, p, u), dtype=float)
        if np.all(np.isfinite(J)):
            mats.append(J)
    if not mats:
        return []
    M = np.vstack(mats)
    norms = np.linalg.norm(M, axis=1)
    M = M[norms > 0] / norms[norms > 0, None]
    if M.shape[0] == 0:
        N = np.eye(x.size)
    else:
        _, sv, Vt = np.linalg.svd(M)
        rank = int((sv > 1e-3 * tol * max(1.0, float(sv.max(initial=0.0)))).sum())
        N = Vt[rank:]
    if N.shape[0] == 0:
        return []
    out = []
    for row in _rref(N):
        piv = int(np.flatnonzero(np.abs(row) > 1e-9)[0])
        vec = row / row[piv]
        vec[np.abs(vec) < 1e-8] = 0.0
        if all(_annihilates(J, vec, tol) for J in mats):
            out.append(Translation(piv, vec))
    return out


def _annihilates(J: np.ndarray, v: np.ndarray, tol: float) -> bool:
    """``J v = 0`` row by row, relative to the magnitudes the row sums."""
    return bool(np.all(np.abs(J @ v) <= tol * (np.abs(J) @ np.abs(v)) + 1e-300))


def _rref(N: np.ndarray) -> np.ndarray:
    A = N.copy()
    r = 0
    for c in range(A.shape[1]):
        if r == A.shape[0]:
            break
        k = r + int(np.argmax(np.abs(A[r:, c])))
        if abs(A[k, c]) < 1e-9:
            continue
        A[[r, k]] = A[[k, r]]
        A[r] /= A[r, c]
        for i in range(A.shape[0]):
            if i != r:
                A[i] -= A[i, c] * A[r]
        r += 1
    return A[:r]


@dataclass(frozen=True)
class Reduction:
    """Which state coordinates the reduced map keeps and why the others are dropped.

    ``kept``: indices of the reduced coordinates ``z`` in the state; ``fixed``: indices
    the section fixes (held at the section value); ``slaved``: indices the rest of the
    state does not depend on (cyclic positions, overwritten anchors); ``reasons``: state
    name -> human-readable reason for every dropped coordinate.
    """

    kept: tuple[int, ...]
    fixed: tuple[int, ...]
    slaved: tuple[int, ...]
    reasons: Mapping[str, str]


def infer_reduction(
    DP: np.ndarray, names: Sequence[str], *, zero_tol: float = 1e-8, references: Sequence[int] = ()
) -> Reduction:
    """Reduced coordinates from the full-state Jacobian ``DP`` (nx, nx) of the return map
    (translated back along its symmetries, whose ``references`` are dropped first; see the
    module docstring for the two rules)."""
    DP = np.asarray(DP, dtype=float)
    n = DP.shape[0]
    scale = max(1.0, float(np.abs(DP).max()))
    small = np.abs(DP) <= zero_tol * scale
    refs = list(references)
    fixed = [j for j in range(n) if small[j].all() and j not in refs]
    kept = [j for j in range(n) if j not in fixed and j not in refs]
    slaved: list[int] = list(refs)
    changed = True
    while changed:
        changed = False
        for j in list(kept):
            others = [i for i in kept if i != j]
            if others and small[others, j].all():
                kept.remove(j)
                slaved.append(j)
                changed = True
    if not kept:
        raise ModelError(
            "every coordinate of the return map is fixed by the section or "
            "slaved to the others; choose coordinates= explicitly"
        )
    reasons = {names[j]: "fixed by the section" for j in fixed}
    for j in slaved:
        if j in refs:
            reasons[names[j]] = (
                "non-periodic (cyclic): reference of a translation symmetry, "
                "the map is translated back along it"
            )
            continue
        cyc = abs(DP[j, j] - 1.0) <= 1e-6 * scale
        reasons[names[j]] = (
            "non-periodic (cyclic): the map does not depend on it"
            if cyc
            else "overwritten during the step (the map does not depend on it)"
        )
    return Reduction(tuple(kept), tuple(fixed), tuple(slaved), reasons)


def explicit_reduction(
    DP: np.ndarray, names: Sequence[str], coordinates: Sequence[str], *, zero_tol: float = 1e-8
) -> Reduction:
    """The reduction for coordinates the user chose; dropped coordinates with a zero row
    in ``DP`` are held at the section value, the others at the guess."""
    kept = []
    for c in coordinates:
        if c not in names:
            raise unknown_name("state", c, names)
        if names.index(c) in kept:
            raise ModelError(f"coordinates: {c!r} is given twice")
        kept.append(names.index(c))
    if not kept:
        raise ModelError("coordinates: give at least one state name")
    DP = np.asarray(DP, dtype=float)
    scale = max(1.0, float(np.abs(DP).max()))
    dropped = [j for j in range(len(names)) if j not in kept]
    fixed = [j for j in dropped if (np.abs(DP[j]) <= zero_tol * scale).all()]
    slaved = [j for j in dropped if j not in fixed]
    reasons = {names[j]: "fixed by the section" for j in fixed}
    reasons.update({names[j]: "dropped by the user (held at the guess)" for j in slaved})
    return Reduction(tuple(kept), tuple(fixed), tuple(slaved), reasons)

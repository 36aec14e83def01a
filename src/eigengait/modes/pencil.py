"""The symbolic eigenproblem ``lambda M(z) w = K(z) w`` of a model in chosen coordinates.

Three coordinate choices, all built from the model's
:class:`~eigengait.model.mechanics.Mechanics`:

* joint coordinates ``q`` (eigenmodes paper eqs. 3-5): ``M(q)`` and ``K(q) = d2U_e/dq2``
  (eq. 4), plus the gravity Hessian when asked (its footnote 2);
* task coordinates ``x = f(q)`` of a square task map (eq. 11 ``polar``, or a point such
  as ``hip``): ``M_x = J^-T M J^-1``, ``K_x = J^-T K J^-1`` with ``J = df/dq``; the
  eigenvectors are ``w_x = J w_q``. DEPARTURE: away from an equilibrium the exact
  task-space stiffness has the extra term ``-(d2f/dq2)^T`` times the task force; like the
  papers (modal matching paper eq. 10 and Appendix A) we drop it;
* the constrained stance with artificial coordinates ``d`` (modal matching paper, Appendix
  A; :mod:`eigengait.modes.stance`): ``Mbar``, ``Kbar`` in ``x = (q_b, d)``.

A :class:`ModalPencil` is immutable and holds SX expressions in the configuration
variables ``z`` (``q``, or ``(q_b, d, q_j)`` for a stance), the parameters ``p``, the
inputs ``u`` and the remaining states (such as foot anchors); its compiled CasADi
Functions give the matrices and their exact derivatives with respect to ``z`` or ``p``.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from eigengait.errors import ModelError, unknown_name
from eigengait.model.hybrid import HybridSystem
from eigengait.modes.stance import ConstrainedStance, Stance

#: Names of the components of known task maps (the zoo's polar leg coordinates).
TASK_COMPONENTS = {"polar": ("leg_angle", "leg_length")}


@dataclass(frozen=True, eq=False)
class ModalPencil:
    """``M(z)``, ``K(z)`` of ``system`` in the coordinates ``coordinates``.

    Attributes
    ----------
    variables, variable_names:
        Configuration variables ``z`` (``nz`` SX symbols) and their names.
    component_names:
        Names of the ``n`` eigenvector components (rows of ``M``).
    M, K:
        ``(n, n)`` SX expressions in ``z``, ``rest``, ``p``, ``u``.
    rest, rest_index:
        States other than ``q``, ``qd`` that the matrices may use (foot anchors), and
        their indices in the state vector.
    stance:
        The :class:`~eigengait.modes.stance.ConstrainedStance` for stance pencils.
    """

    system: HybridSystem
    coordinates: str
    variables: ca.SX
    variable_names: tuple[str, ...]
    component_names: tuple[str, ...]
    M: ca.SX
    K: ca.SX
    rest: ca.SX
    rest_index: tuple[int, ...]
    q_names: tuple[str, ...]
    with_gravity: bool = False
    stance: ConstrainedStance | None = None
    task_map: ca.SX | None = None

    @property
    def n(self) -> int:
        return self.M.shape[0]

    @property
    def nz(self) -> int:
        return self.variables.numel()

    def _inputs(self) -> list[ca.SX]:
        return [self.variables, self.rest, self.system.p, self.system.u]

    @functools.cache  # noqa: B019 - immutable pencil, cache lives as long as it does
    def matrices_function(self) -> ca.Function:
        """``(z, rest, p, u) -> (M, K)``."""
        return ca.Function(
            "pencil", self._inputs(), [self.M, self.K], ["z", "rest", "p", "u"], ["M", "K"]
        )

    @functools.cache  # noqa: B019
    def derivative_function(self, wrt: str) -> ca.Function:
        """``(z, rest, p, u) -> (M, K, dM, dK)`` with ``dM = d vec(M) / d wrt`` (column
        major, ``n^2 x nw``), ``wrt`` is ``"z"`` or ``"p"``."""
        sym = {"z": self.variables, "p": self.system.p}[wrt]
        dM = ca.jacobian(ca.vec(self.M), sym)
        dK = ca.jacobian(ca.vec(self.K), sym)
        return ca.Function(f"pencil_d{wrt}", self._inputs(), [self.M, self.K, dM, dK])

    @functools.cache  # noqa: B019
    def constraint_function(self) -> ca.Function:
        """Stance only: ``(z, anchor, rest, p) -> (phi, dphi/dz, dphi/danchor)``."""
        if self.stance is None:
            raise ModelError(f"{self.coordinates}: only stance pencils have constraints")
        st = self.stance
        return ca.Function(
            "phi",
            [self.variables, st.anchor, self.rest, self.system.p],
            [st.phi, ca.jacobian(st.phi, self.variables), ca.jacobian(st.phi, st.anchor)],
        )

    def anchor_at(self, z, rest, p) -> np.ndarray:
        """The contact anchor that makes ``phi(z) = 0`` (stance only; ``phi`` is affine in
        the anchor)."""
        zero = np.zeros(self.stance.anchor.numel())
        phi, _, D = (np.array(a) for a in self.constraint_function()(z, zero, rest, p))
        return np.linalg.lstsq(D, -phi.ravel(), rcond=None)[0]

    def constraint(self, z, anchor, rest, p) -> tuple[np.ndarray, np.ndarray]:
        """``(phi (n_j,), dphi/dz (n_j, nz))`` at ``z`` (stance only)."""
        phi, dphi, _ = (np.array(a) for a in self.constraint_function()(z, anchor, rest, p))
        return phi.ravel(), dphi

    @functools.cache  # noqa: B019
    def velocity_map_function(self) -> ca.Function:
        """``(z, rest, p) -> V`` with ``qd = V xd``: the map from velocities in the pencil's
        coordinates to joint velocities (identity, ``J^-1`` or the stance's ``T``)."""
        if self.stance is not None:
            V = self.stance.transform()
        elif self.task_map is not None:
            V = ca.inv(ca.jacobian(self.task_map, self.variables))
        else:
            V = ca.SX.eye(self.nz)
        return ca.Function("velocity_map", [self.variables, self.rest, self.system.p], [V])

    @functools.cache  # noqa: B019
    def coordinate_function(self) -> ca.Function:
        """``(q, rest, p) -> x``: the pencil's coordinates of a configuration ``q``."""
        mech = self.system.mechanics
        q = ca.SX(mech.q)
        if self.stance is not None:
            x = ca.vertcat(*(q[i] for i in self.stance.base))
        elif self.task_map is not None:
            x = self.task_map
        else:
            x = q
        return ca.Function("coordinates", [q, self.rest, self.system.p], [x])

    # -- numbers ---------------------------------------------------------------------------
    def arguments(self, params=None, inputs=None, state=None) -> tuple[np.ndarray, ...]:
        """Numeric ``(rest, p, u)`` from name mappings (unset names: model defaults)."""
        sys_ = self.system
        x = sys_.state_vector(state) if not isinstance(state, np.ndarray) else state
        p = _vector(sys_.parameter_vector, params, sys_.np, "parameter")
        u = _vector(sys_.input_vector, inputs, sys_.nu, "input")
        return x[list(self.rest_index)], p, u

    def configuration(self, q=None, d=None) -> np.ndarray:
        """The variables ``z`` from ``q`` (mapping from coordinate names or a vector of
        ``nq``; unset coordinates take the model's default state) and, for a stance,
        ``d`` (default zeros; a mapping may also name them, ``d1``, ...)."""
        sys_ = self.system
        defaults = {n: sys_.default_state[sys_.state_names.index(n)] for n in self.q_names}
        nd = 0 if self.stance is None else self.stance.d.numel()
        d_names = tuple(f"d{i + 1}" for i in range(nd))
        if q is None or isinstance(q, Mapping):
            vals = dict(defaults)
            d_given = {}
            for key, val in (q or {}).items():
                if key in d_names:
                    d_given[key] = _finite(val, f"coordinate {key!r}")
                    continue
                if key not in defaults:
                    raise unknown_name("coordinate", key, self.q_names + d_names)
                vals[key] = _finite(val, f"coordinate {key!r}")
            if d is None and d_given:
                d = [d_given.get(n, 0.0) for n in d_names]
            qv = np.array([vals[n] for n in self.q_names])
        else:
            qv = np.asarray(q, dtype=float).ravel()
            if qv.size != len(self.q_names):
                raise ModelError(
                    f"q must have {len(self.q_names)} entries {list(self.q_names)}, got {qv.size}"
                )
            if not np.all(np.isfinite(qv)):
                raise ModelError(f"q must be finite, got {qv}")
        if self.stance is None:
            return qv
        st = self.stance
        dv = np.zeros(nd) if d is None else np.asarray(d, dtype=float).ravel()
        if dv.size != nd:
            raise ModelError(f"d must have {nd} entries, got {dv.size}")
        return np.concatenate([qv[list(st.base)], dv, qv[list(st.joints)]])

    def as_q(self, z: np.ndarray) -> np.ndarray:
        """The coordinates ``q`` (in the model's order) contained in the variables ``z``."""
        z = np.asarray(z, dtype=float).ravel()
        if self.stance is None:
            return z.copy()
        st = self.stance
        q = np.empty(len(self.q_names))
        nb, nd = len(st.base), st.d.numel()
        q[list(st.base)] = z[:nb]
        q[list(st.joints)] = z[nb + nd :]
        return q

    def evaluate(self, z, rest, p, u) -> tuple[np.ndarray, np.ndarray]:
        """Numeric ``(M, K)``, each ``(n, n)``; a :class:`ModelError` if not finite."""
        M, K = (np.array(a) for a in self.matrices_function()(z, rest, p, u))
        _check_finite(self, z, M, K)
        return M, K

    def evaluate_derivatives(self, z, rest, p, u, wrt: str = "z"):
        """``(M, K, dM, dK)`` with ``dM[i] = dM/dw_i``, shape ``(nw, n, n)``."""
        M, K, dM, dK = (np.array(a) for a in self.derivative_function(wrt)(z, rest, p, u))
        _check_finite(self, z, M, K, dM, dK)
        n = self.n
        shape = lambda D: D.T.reshape(-1, n, n).transpose(0, 2, 1)  # noqa: E731 - col major
        return M, K, shape(dM), shape(dK)


def _check_finite(pencil: ModalPencil, z, *arrays) -> None:
    if not all(np.all(np.isfinite(a)) for a in arrays):
        at = ", ".join(
            f"{n}={v:.6g}" for n, v in zip(pencil.variable_names, np.ravel(z), strict=True)
        )
        raise ModelError(
            f"{pencil.system.name}: the {pencil.coordinates} matrices are not finite at "
            f"{at}: the task map or contact Jacobian is singular there (a stretched knee?); "
            f"choose another configuration"
        )


def _finite(val, what: str) -> float:
    try:
        num = float(val)
    except (TypeError, ValueError):
        raise ModelError(f"{what} must be a number, got {val!r}") from None
    if not np.isfinite(num):
        raise ModelError(f"{what} must be finite, got {num}")
    return num


def _vector(from_names, values, size: int, kind: str) -> np.ndarray:
    if values is None or isinstance(values, Mapping):
        return from_names(values)
    vec = np.asarray(values, dtype=float).ravel()
    if vec.size != size or not np.all(np.isfinite(vec)):
        raise ModelError(f"{kind} vector must have {size} finite entries, got {vec}")
    return vec


def resolve_stance(stance) -> Stance | ConstrainedStance | None:
    """``None``, a contact name (``"foot"``, ``"foot_h+foot_f"``), a :class:`Stance` or a
    :class:`ConstrainedStance`."""
    if stance is None or isinstance(stance, Stance | ConstrainedStance):
        return stance
    if isinstance(stance, str):
        return Stance(tuple(s.strip() for s in stance.split("+") if s.strip()))
    if isinstance(stance, Sequence):
        return Stance(tuple(stance))
    raise TypeError(
        f"stance must be a contact name, a Stance or a ConstrainedStance, got "
        f"{type(stance).__name__}"
    )


def modal_pencil(
    system: HybridSystem, *, task: str | None = None, stance=None, with_gravity: bool = False
) -> ModalPencil:
    """The :class:`ModalPencil` of ``system`` in joint coordinates (default), in the task
    coordinates ``task`` (a name of ``mechanics.task`` or ``mechanics.points``) or in the
    constrained stance ``stance`` (contact name(s), :class:`Stance` or
    :class:`ConstrainedStance`). Cached per system and choice."""
    if not isinstance(system, HybridSystem):
        raise TypeError(f"expected a HybridSystem, got {type(system).__name__}")
    if system.mechanics is None:
        raise ModelError(
            f"{system.name} has no Mechanics (mass matrix and potentials); "
            f"modal analysis needs a model built with b.mechanics(...)"
        )
    if task is not None and stance is not None:
        raise ModelError("give task coordinates or a stance, not both")
    return _build(system, task, resolve_stance(stance), bool(with_gravity))


@functools.lru_cache(maxsize=128)
def _build(system: HybridSystem, task, stance, with_gravity: bool) -> ModalPencil:
    mech = system.mechanics
    q = ca.SX(mech.q)
    q_names = tuple(q[i].name() for i in range(mech.nq))
    used = set(q_names) | {mech.qd[i].name() for i in range(mech.nq)}
    rest_index = tuple(i for i, n in enumerate(system.state_names) if n not in used)
    rest = ca.vertcat(*(system.x[i] for i in rest_index)) if rest_index else ca.SX(0, 1)
    M, K = ca.SX(mech.mass_matrix), mech.stiffness_matrix(with_gravity=with_gravity)
    common = dict(
        system=system, rest=rest, rest_index=rest_index, q_names=q_names, with_gravity=with_gravity
    )
    if task is None and stance is None:
        return ModalPencil(
            coordinates="joint",
            variables=q,
            variable_names=q_names,
            component_names=q_names,
            M=M,
            K=K,
            **common,
        )
    if task is not None:
        f = _task_map(system, task)
        if f.numel() != mech.nq:
            raise ModelError(
                f"{system.name}: task map {task!r} has {f.numel()} components but q has "
                f"{mech.nq}; task-space modes need a square map (use a stance for a "
                f"free-floating model)"
            )
        J = ca.jacobian(f, q)
        Ji = ca.inv(J) if mech.nq <= 3 else ca.solve(J, ca.SX.eye(mech.nq))
        names = TASK_COMPONENTS.get(task, tuple(_component_names(task, f.numel())))
        return ModalPencil(
            coordinates=f"task:{task}",
            variables=q,
            variable_names=q_names,
            component_names=names,
            M=Ji.T @ M @ Ji,
            K=Ji.T @ K @ Ji,
            task_map=f,
            **common,
        )
    st = (
        stance
        if isinstance(stance, ConstrainedStance)
        else ConstrainedStance.from_contacts(system, stance)
    )
    Mbar, Kbar = st.pencil(M, K)
    d_names = tuple(f"d{i + 1}" for i in range(st.d.numel()))
    base_names = tuple(q_names[i] for i in st.base)
    var_names = base_names + d_names + tuple(q_names[i] for i in st.joints)
    return ModalPencil(
        coordinates=st.label,
        variables=st.variables(),
        variable_names=var_names,
        component_names=base_names + d_names,
        M=Mbar,
        K=Kbar,
        stance=st,
        **common,
    )


def _task_map(system: HybridSystem, task: str) -> ca.SX:
    mech = system.mechanics
    if task in mech.task:
        return ca.SX(mech.task[task])
    if task in mech.points:
        return ca.SX(mech.points[task])
    raise unknown_name("task map", task, [*mech.task, *mech.points])


def _component_names(task: str, n: int) -> list[str]:
    if n == 2:
        return [f"{task}_x", f"{task}_z"]
    return [f"{task}{i + 1}" for i in range(n)]

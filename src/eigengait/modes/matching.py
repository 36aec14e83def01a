"""Modal matching: change the configuration until a mode points in a desired direction
(Lakatos, Albu-Schaeffer, "Modal matching", RA-L 2016, section IV-C and V-B).

The mode ``w(z)`` (eqs. 11-12, the one closest to ``w_des``) depends on the configuration
variables ``z``. The recursion (eq. 14) ``z+ = z + (dw/dz)^+ (w_des - w)`` is made regular
by the direction coordinates ``y(w)`` (eq. 15, :func:`~eigengait.modes.derivatives.
direction_coordinates`), the stance constraints ``phi(z) = 0`` (eq. 16) and the
augmentation of the Jacobian by a basis ``Z`` of its nullspace:

    z+ = z + gamma J_aug^-1 (dy/dw (w_des - w), -phi(z), Z (z_des - z)),          (17)
    J_aug = (dy/dw dw/dz ; dphi/dz ; Z).

Two forms:

* ``"eq17"`` (a :mod:`~eigengait.modes.stance` pencil): ``z = (q_b, d, q_j)`` with the
  contact constraints; the anchor is the contact position at the start.
* ``"eq18"`` (joint or task coordinates of a model whose stance is already solved, such as
  the pinned two-segment leg with the task map ``hip``): ``z = q_j`` and
  ``J_aug = (dy/dw dw/dq_j ; Z)``, the recursion below eq. 18.

DEPARTURE: eq. 17 puts ``0`` in the constraint rows; we put ``-phi(z)``, which is the same
on the constraint and pulls iterates back onto it (Newton). A step longer than
``max_step`` (largest entry) is shortened, and a step that leaves the domain (``M`` not
positive definite) is halved up to eight times. ``dw/dz`` is the closed form of Appendix B.

:func:`simulate_deflection` starts the stance at a configuration with a velocity along a
direction and measures how well the motion keeps to it (Fig. 4a of the paper).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from eigengait.errors import ModelError
from eigengait.model.hybrid import HybridSystem
from eigengait.modes.derivatives import check_simple, direction_coordinates, eigenpair_derivative
from eigengait.modes.linear import (
    ModeOptions,
    angle_between,
    generalized_modes,
    select_mode,
    unit,
)
from eigengait.modes.pencil import ModalPencil, modal_pencil
from eigengait.modes.results import MatchingError, MatchResult, ModeDistance
from eigengait.sim import SimOptions, Trajectory, simulate

_SINGULAR = 1e-10  # relative smallest singular value of J at which the target is unreachable


class _Evaluator:
    """The selected mode, its derivative and the constraint at ``z`` (counts the work)."""

    def __init__(self, pencil: ModalPencil, rest, p, u, target, options: ModeOptions):
        self.pencil, self.rest, self.p, self.u = pencil, rest, p, u
        self.target, self.options = target, options
        self.stats = {"eigen_solves": 0, "derivatives": 0}

    def mode(self, z):
        M, K = self.pencil.evaluate(z, self.rest, self.p, self.u)
        lam, W = generalized_modes(K, M, options=self.options)
        self.stats["eigen_solves"] += 1
        k, w = select_mode(W, self.target)
        return lam, W, k, w

    def jacobian(self, z, lam, k, w):
        check_simple(lam, k)
        M, K, dM, dK = self.pencil.evaluate_derivatives(z, self.rest, self.p, self.u, "z")
        self.stats["derivatives"] += 1
        return eigenpair_derivative(K, M, dK, dM, lam[k], w, normalize=self.options.normalize)[1]


def match_mode(
    system: HybridSystem,
    target: Sequence[float],
    start=None,
    *,
    desired=None,
    task: str | None = None,
    stance=None,
    params: Mapping[str, float] | None = None,
    inputs=None,
    state=None,
    gamma: float = 1.0,
    tol: float = 1e-12,
    max_iter: int = 50,
    max_step: float = 0.25,
    options: ModeOptions | None = None,
    throw: bool = True,
) -> MatchResult:
    """Find a configuration whose mode points along ``target`` (modal matching, eq. 17
    with a stance, eq. 18 otherwise).

    Parameters
    ----------
    system:
        A model with :class:`~eigengait.model.mechanics.Mechanics`.
    target:
        Desired mode ``w_des`` in the pencil's coordinates (``n`` components, any length).
    start, desired:
        Start configuration and the configuration ``z_des`` kept in the nullspace
        (coordinates as in :func:`~eigengait.modes.linear.linear_modes`; default: the
        model's default state, ``desired`` = ``start``).
    task, stance:
        Coordinates of the mode (task map or stance; default joint coordinates).
    gamma, tol, max_iter, max_step:
        Step factor, tolerance on ``|w - w_des|`` (unit vectors), iteration limit and
        largest step entry.
    throw:
        Raise :class:`~eigengait.modes.results.MatchingError` (with the result) if not
        converged (default); ``False`` returns the result with its ``status``.
    """
    options = options or ModeOptions()
    if not (gamma > 0 and max_step > 0 and max_iter >= 0 and tol > 0):
        raise ModelError(
            f"need gamma > 0, max_step > 0, tol > 0 and max_iter >= 0, got "
            f"{gamma}, {max_step}, {tol}, {max_iter}"
        )
    pencil = modal_pencil(system, task=task, stance=stance, with_gravity=options.with_gravity)
    t = unit(target, pencil.n)
    z = pencil.configuration(start)
    z_des = z.copy() if desired is None else pencil.configuration(desired)
    rest, p, u = pencil.arguments(params, inputs, state)
    anchor = pencil.anchor_at(z, rest, p) if pencil.stance is not None else None
    ev = _Evaluator(pencil, rest, p, u, t, options)
    lam, _, k, w = ev.mode(z)  # a bad start raises here (ModelError)
    path, modes, res = [z.copy()], [w.copy()], [_error(w, t)]
    status, message = "max_iterations", f"no convergence in {max_iter} iterations"
    it = 0
    for it in range(1, max_iter + 1):
        if res[-1] <= tol:
            status, message, it = "converged", "converged", it - 1
            break
        try:
            dw = ev.jacobian(z, lam, k, w)
        except ModelError as err:  # a mode crossing on the way: no derivative there
            status, message, it = "repeated_eigenvalue", str(err), it - 1
            break
        _, H = direction_coordinates(w, t)
        rows, rhs = [H @ dw], [H @ (t - w)]
        if anchor is not None:
            phi, dphi = pencil.constraint(z, anchor, rest, p)
            rows.append(dphi)
            rhs.append(-phi)
        J = np.vstack(rows)
        _, s, Vt = np.linalg.svd(J)
        if s.min() <= _SINGULAR * max(1.0, s.max()):
            status = "singular_jacobian"
            message = (
                f"the mode cannot be turned further toward the target at iterate "
                f"{len(path) - 1} (smallest singular value of J {s.min():.3g}): the "
                f"target direction is probably unreachable"
            )
            it -= 1
            break
        Z = Vt[J.shape[0] :]
        J_aug = np.vstack([J, Z])
        dz = gamma * np.linalg.solve(J_aug, np.concatenate([*rhs, Z @ (z_des - z)]))
        big = np.abs(dz).max()
        if big > max_step:
            dz *= max_step / big
        step = _take_step(ev, z, dz)
        if step is None:
            status = "left_domain"
            message = (
                f"every step from iterate {len(path) - 1} left the domain (M or K not "
                f"positive definite)"
            )
            it -= 1
            break
        z, (lam, _, k, w) = step
        path.append(z.copy())
        modes.append(w.copy())
        res.append(_error(w, t))
    else:
        if res[-1] <= tol:
            status, message = "converged", "converged"
    best = int(np.argmin(res))
    path_a, modes_a, res_a = np.array(path), np.array(modes), np.array(res)
    lam_b, _, k_b, w_b = ev.mode(path_a[best])
    result = MatchResult(
        model=system.name,
        coordinates=pencil.coordinates,
        form="eq17" if anchor is not None else "eq18",
        variables=pencil.variable_names,
        component_names=pencil.component_names,
        target=t,
        status=status,
        message=message,
        iterations=max(it, 0),
        residual=float(res_a[best]),
        best=dict(zip(pencil.variable_names, map(float, path_a[best]), strict=True)),
        mode=w_b,
        eigenvalue=float(lam_b[k_b]),
        path=path_a,
        modes=modes_a,
        residuals=res_a,
        angles=np.array([angle_between(v, t) for v in modes_a]),
        stats=ev.stats,
    )
    if throw and status != "converged":
        best_txt = ", ".join(f"{k}={v:.6g}" for k, v in result.best.items())
        raise MatchingError(
            f"{system.name}: modal matching did not converge ({status}): "
            f"{message}; best residual {result.residual:.3g} at {best_txt}",
            result=result,
        )
    return result


def _error(w, t) -> float:
    return float(np.linalg.norm(w / np.linalg.norm(w) - t))


def _take_step(ev: _Evaluator, z, dz):
    for _ in range(9):
        trial = z + dz
        try:
            return trial, ev.mode(trial)
        except ModelError:
            dz = dz / 2
    return None


def simulate_deflection(
    system: HybridSystem,
    configuration,
    direction: Sequence[float],
    *,
    speed: float,
    t_final: float | None = None,
    until: str | None = None,
    t_max: float | None = None,
    task: str | None = None,
    stance=None,
    mode: str | None = None,
    params=None,
    inputs=None,
    state=None,
    options: SimOptions | None = None,
    label: str = "",
) -> tuple[Trajectory, ModeDistance]:
    """Start the model at ``configuration`` (variables of the pencil, e.g.
    ``MatchResult.best``) with the velocity ``speed * direction`` in the pencil's
    coordinates (a compression along the mode) and simulate it. Returns the trajectory and
    the distance of the path in those coordinates from the line through the start along
    ``direction`` (:class:`ModeDistance`; ``q`` holds the coordinates, Fig. 4a of the
    modal matching paper)."""
    pencil = modal_pencil(system, task=task, stance=stance)
    if pencil.stance is not None and pencil.stance.d.numel():
        raise ModelError("simulate_deflection supports stances without artificial coordinates d")
    v = unit(direction, pencil.n, "direction") * float(speed)
    if isinstance(configuration, Mapping):
        known = {k: val for k, val in configuration.items() if k in pencil.q_names}
        z = pencil.configuration(known)
    else:
        z = pencil.configuration(configuration)
    rest, p, _ = pencil.arguments(params, inputs, state)
    q = pencil.as_q(z)
    qd = np.array(pencil.velocity_map_function()(z, rest, p)) @ v
    mech = system.mechanics
    init = dict(state or {})
    for i in range(mech.nq):
        init[mech.q[i].name()] = float(q[i])
        init[mech.qd[i].name()] = float(qd.ravel()[i])
    traj = simulate(
        system,
        init,
        params=params,
        inputs=inputs,
        mode=mode,
        t_final=t_final,
        until=until,
        t_max=t_max,
        options=options or SimOptions(),
    )
    names = system.state_names
    iq = [names.index(mech.q[i].name()) for i in range(mech.nq)]
    iqd = [names.index(mech.qd[i].name()) for i in range(mech.nq)]
    fx, fv = pencil.coordinate_function(), pencil.velocity_map_function()
    x = np.array(
        [
            np.array(fx(traj.x[j, iq], traj.x[j, _rest_i(pencil)], p)).ravel()
            for j in range(len(traj.t))
        ]
    )
    xd = np.array(
        [
            np.linalg.lstsq(
                np.array(fv(pencil.configuration(traj.x[j, iq]), traj.x[j, _rest_i(pencil)], p)),
                traj.x[j, iqd],
                rcond=None,
            )[0]
            for j in range(len(traj.t))
        ]
    )
    w, x0 = v / np.linalg.norm(v), x[0]
    perp = np.eye(w.size) - np.outer(w, w)
    sv = np.linalg.svd(x - x.mean(axis=0), compute_uv=False)
    return traj, ModeDistance(
        model=system.name,
        w=w,
        q0=x0,
        t=traj.t.copy(),
        q=x,
        qd=xd,
        distance_q=np.linalg.norm((x - x0) @ perp, axis=1),
        distance_qd=np.linalg.norm(xd @ perp, axis=1),
        amplitude=(x - x0) @ w,
        straightness=float(np.sqrt(np.sum(sv[1:] ** 2)) / sv[0]) if sv[0] > 0 else 0.0,
        label=label,
    )


def _rest_i(pencil: ModalPencil) -> list[int]:
    return list(pencil.rest_index)

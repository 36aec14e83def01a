"""Event-exact simulation of a hybrid system with CasADi's event-aware integrators.

:func:`simulate` runs mode after mode: each mode is one call of its segment Function
(:mod:`eigengait.sim.segment`), which returns the exact pre-event state and event time;
the reset of the transition that fired is applied and the target mode entered. The run
ends at ``t_final``, at the first occurrence of the event ``until`` (a Poincare section),
or when a transition without target mode fires. Sensitivities of the end point with
respect to the initial state and the parameters are chained through every segment and
reset by the chain rule, using CasADi's exact derivatives of each segment (event-time
sensitivities included), so they are the derivatives of the hybrid flow map itself
(the saltation terms of the book's chapter on monodromy matrices, M2, come out of the
event-time derivatives without being written down).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence

import casadi as ca
import numpy as np

from eigengait.errors import ModelError, SimulationError
from eigengait.model.hybrid import HybridSystem
from eigengait.sim.codegen import compile_function
from eigengait.sim.segment import QuietEventNotice, SimOptions, build_dense, build_segment
from eigengait.sim.trajectory import Event, Sensitivities, Trajectory

DEFAULT_T_MAX = 100.0


@functools.lru_cache(maxsize=256)
def _segment(
    system: HybridSystem, mode: str, opts: SimOptions, horizon: float | None
) -> ca.Function:
    return build_segment(system, mode, opts, horizon)


@functools.lru_cache(maxsize=256)
def _compiled_segment(
    system: HybridSystem, mode: str, opts: SimOptions, horizon: float | None
) -> ca.Function:
    return compile_function(_segment(system, mode, opts, horizon))


@functools.lru_cache(maxsize=256)
def _segment_jacobian(
    system: HybridSystem, mode: str, opts: SimOptions, horizon: float | None
) -> ca.Function:
    seg = _segment(system, mode, opts, horizon)
    ins = seg.mx_in()
    xe, dt, ev = seg(*ins)
    wrt = ca.vertcat(ins[0], ins[1], ins[3], ins[4])  # x0, p, t0, H
    with QuietEventNotice():
        jac = ca.jacobian(ca.vertcat(xe, dt), wrt)
        return ca.Function(f"{seg.name()}_jac", ins, [xe, dt, ev, jac])


@functools.lru_cache(maxsize=256)
def _reset_jacobian(system: HybridSystem, index: int) -> ca.Function:
    t, x, p, u = system.t, system.x, system.p, system.u
    r = system.transitions[index].reset
    return ca.Function(
        "reset_jac", [t, x, p, u], [r, ca.jacobian(r, x), ca.jacobian(r, p), ca.jacobian(r, t)]
    )


@functools.lru_cache(maxsize=256)
def _dense(system: HybridSystem, mode: str, opts: SimOptions) -> ca.Function:
    return build_dense(system, mode, opts)


def resolve_run(system: HybridSystem, init, params, inputs, mode, t_final, until, t_max):
    """Validate and convert the user's run description to numbers (shared by backends)."""
    if not isinstance(system, HybridSystem):
        raise TypeError(f"expected a HybridSystem, got {type(system).__name__}")
    x0 = _vector(system, "state", init, system.state_vector)
    p = _vector(system, "parameter", params, system.parameter_vector)
    u = _vector(system, "input", inputs, system.input_vector)
    mode = system.initial_mode if mode is None else mode
    system.mode_index(mode)
    if (t_final is None) == (until is None):
        raise ModelError("give exactly one of t_final (a time) or until (an event name)")
    if until is not None:
        system.events_named(until)
        horizon = DEFAULT_T_MAX if t_max is None else float(t_max)
    else:
        horizon = float(t_final)
    if not (math.isfinite(horizon) and horizon > 0):
        raise ModelError(f"the time horizon must be a positive finite number, got {horizon}")
    system.validate_point(x0, p, u)
    return x0, p, u, mode, horizon


def _vector(system, kind, values, from_names) -> np.ndarray:
    size = {"state": system.nx, "parameter": system.np, "input": system.nu}[kind]
    if values is None or isinstance(values, Mapping):
        return from_names(values)
    vec = np.asarray(values, dtype=float).ravel()
    if vec.size != size:
        raise ModelError(f"{kind} vector of {system.name} must have {size} entries, got {vec.size}")
    if not np.all(np.isfinite(vec)):
        raise ModelError(f"{kind} vector contains NaN or infinite values: {vec}")
    return vec


def simulate(
    system: HybridSystem,
    init: Mapping[str, float] | Sequence[float] | None = None,
    *,
    params: Mapping[str, float] | Sequence[float] | None = None,
    inputs: Mapping[str, float] | Sequence[float] | None = None,
    mode: str | None = None,
    t_final: float | None = None,
    until: str | None = None,
    t_max: float | None = None,
    options: SimOptions | None = None,
    sensitivities: bool = False,
    dense: bool = True,
) -> Trajectory:
    """Simulate ``system`` from ``init`` in ``mode`` to ``t_final`` or to the event
    ``until``.

    Parameters
    ----------
    system:
        The hybrid system.
    init, params, inputs:
        Mappings from names to values (unset names take the model defaults) or full
        vectors in the system's order.
    mode:
        Starting mode (default: ``system.initial_mode``).
    t_final, until:
        Exactly one: the final time, or the name of the event to stop at (first
        occurrence; the end state is the post-reset state).
    t_max:
        Time limit when stopping at an event (default 100 s); not reaching the event
        before it is an error.
    options:
        :class:`SimOptions` (integrator, tolerances, event limit, dense output).
    sensitivities:
        Also compute exact :class:`~eigengait.sim.trajectory.Sensitivities`.
    dense:
        Sample every segment for plotting (``False``: only the event points).

    Raises
    ------
    ModelError
        Bad names, values or settings.
    SimulationError
        Event not reached, Zeno behaviour or a failed integration; ``.partial`` holds the
        trajectory so far.
    """
    opts = options or SimOptions()
    x0, p, u, mode, horizon = resolve_run(system, init, params, inputs, mode, t_final, until, t_max)
    if opts.backend == "heyoka":
        from eigengait.sim.heyoka_api import simulate_heyoka

        return simulate_heyoka(system, x0, p, u, mode, horizon, until, opts, sensitivities, dense)
    stop = set(system.events_named(until)) if until is not None else set()
    step_horizon = horizon if opts.max_step is not None else None  # segment cache key
    t, x = 0.0, x0.copy()
    chain = _SensitivityChain(system.nx, system.np) if sensitivities else None
    events: list[Event] = []
    segments: list[tuple[str, float, np.ndarray, float]] = []
    status = "t_final"
    # the loop is the orchestrator of a run: one segment per mode, then its reset
    while True:
        H = horizon - t
        if chain is not None:
            fn = _segment_jacobian(system, mode, opts, step_horizon)
            xe, dt, ev, J = (
                np.array(o, dtype=float) for o in _call(fn, system, mode, t, x, p, u, H)
            )
            chain.through_segment(J, fixed_final_time=until is None)
        else:
            fn = (_compiled_segment if opts.compile else _segment)(system, mode, opts, step_horizon)
            xe, dt, ev = (np.array(o, dtype=float) for o in _call(fn, system, mode, t, x, p, u, H))
        xe, dt, ev = xe.ravel(), float(dt.item()), round(float(ev.item()))
        segments.append((mode, t, x, dt))
        t = t + dt
        if not np.all(np.isfinite(xe)):
            raise SimulationError(
                f"{system.name}: the state became non-finite in mode {mode!r} near t={t:.6g}",
                status="non_finite",
                partial=_finish(
                    system, segments, events, p, u, x0, x, t, mode, "non_finite", opts, dense, None
                ),
            )
        if ev < 0:  # horizon reached
            x = xe
            if until is not None:
                traj = _finish(
                    system,
                    segments,
                    events,
                    p,
                    u,
                    x0,
                    x,
                    t,
                    mode,
                    "event_not_reached",
                    opts,
                    dense,
                    None,
                )
                raise SimulationError(
                    f"{system.name}: event {until!r} was not reached before t_max={horizon:g} "
                    f"s (ended in mode {mode!r}); raise t_max or check the initial state",
                    status="event_not_reached",
                    partial=traj,
                )
            break
        tr = system.transitions[ev]
        if chain is not None:
            r, Rx, Rp, Rt = (
                np.array(v, dtype=float) for v in _reset_jacobian(system, ev)(t, xe, p, u)
            )
            x = r.ravel()
            chain.through_reset(Rx, Rp, Rt)
        else:
            x = np.array(system.reset_function(ev)(t, xe, p, u), dtype=float).ravel()
        events.append(Event(tr.name, t, tr.source, tr.target, ev))
        segments.append((mode, t, xe, 0.0))  # pre-event sample closes the segment
        if ev in stop:
            mode = tr.target or mode
            status = "event"
            break
        if tr.target is None:
            status = "terminated"
            break
        mode = tr.target
        if len(events) >= opts.max_events:
            traj = _finish(
                system, segments, events, p, u, x0, x, t, mode, "zeno", opts, dense, None
            )
            raise SimulationError(
                f"{system.name}: more than max_events={opts.max_events} events before "
                f"t={t:.6g} s (Zeno behaviour: events accumulate); last events "
                f"{[e.name for e in events[-3:]]}. Raise SimOptions.max_events if this is "
                f"intended.",
                status="zeno",
                partial=traj,
            )
    sens = chain.result(free_final_time=until is not None) if chain is not None else None
    return _finish(system, segments, events, p, u, x0, x, t, mode, status, opts, dense, sens)


class _SensitivityChain:
    """Derivatives of the current time and state with respect to ``theta = (x0, p)``,
    carried through segments and resets by the chain rule.

    A segment maps ``(x, p, t0, H) -> (xe, dt)`` with Jacobian ``J`` (columns x, p, t0,
    H); a reset maps ``(t, xe, p) -> x+``. For a run to a fixed final time the segment
    horizon ``H = t_final - t`` moves with ``t``.
    """

    def __init__(self, nx: int, npar: int) -> None:
        self.nx, self.npar = nx, npar
        self.Jx = np.hstack([np.eye(nx), np.zeros((nx, npar))])  # d x / d theta
        self.Jt = np.zeros(nx + npar)  # d t / d theta
        self.dp = np.hstack([np.zeros((npar, nx)), np.eye(npar)])  # d p / d theta
        self.event_times: list[np.ndarray] = []

    def through_segment(self, J: np.ndarray, *, fixed_final_time: bool) -> None:
        nx, npar = self.nx, self.npar
        dH = -self.Jt if fixed_final_time else np.zeros_like(self.Jt)
        d = (
            J[:, :nx] @ self.Jx
            + J[:, nx : nx + npar] @ self.dp
            + np.outer(J[:, nx + npar], self.Jt)
            + np.outer(J[:, nx + npar + 1], dH)
        )
        self.Jx, self.Jt = d[:nx], self.Jt + d[nx]

    def through_reset(self, Rx: np.ndarray, Rp: np.ndarray, Rt: np.ndarray) -> None:
        self.Jx = Rx @ self.Jx + Rp @ self.dp + np.outer(Rt.ravel(), self.Jt)
        self.event_times.append(self.Jt.copy())

    def result(self, *, free_final_time: bool) -> Sensitivities:
        nx = self.nx
        E = np.array(self.event_times).reshape(len(self.event_times), nx + self.npar)
        tf = self.Jt if free_final_time else np.zeros_like(self.Jt)
        return Sensitivities(
            self.Jx[:, :nx], self.Jx[:, nx:], tf[:nx], tf[nx:], E[:, :nx], E[:, nx:]
        )


def _call(fn, system, mode, t, x, p, u, H):
    try:
        return fn(x, p, u, t, H)
    except RuntimeError as err:
        msg = str(err).strip().splitlines()[-1] if str(err).strip() else repr(err)
        raise SimulationError(
            f"{system.name}: the integrator failed in mode {mode!r} starting at t={t:.6g} "
            f"({msg}). Try SimOptions(method='rosenbrock') for stiff contacts, or looser "
            f"tolerances.",
            status="integrator_failed",
        ) from None


def _finish(system, segments, events, p, u, x0, xf, tf, mode, status, opts, dense, sens):
    ts, xs, ms = [], [], []
    for seg_mode, t0, xstart, dt in segments:
        ts.append(t0)
        xs.append(np.asarray(xstart, dtype=float).ravel())
        ms.append(seg_mode)
        if dense and dt > 0:
            chunks = (
                1
                if opts.dense_dt is None
                else max(1, math.ceil(dt / (opts.samples * opts.dense_dt)))
            )
            h = dt / chunks
            xc, tc = np.asarray(xstart, dtype=float).ravel(), t0
            for _ in range(chunks):
                X = np.array(_dense(system, seg_mode, opts)(xc, p, u, tc, h), dtype=float)
                X = X.reshape(system.nx, -1)
                tt = tc + h * (np.arange(1, X.shape[1] + 1) / X.shape[1])
                ts.extend(tt[:-1])
                xs.extend(X.T[:-1])
                ms.extend([seg_mode] * (X.shape[1] - 1))
                xc, tc = X[:, -1], tc + h
    ts.append(tf)
    xs.append(np.asarray(xf, dtype=float))
    ms.append(mode)
    return Trajectory(
        system=system,
        t=np.array(ts),
        x=np.array(xs).reshape(len(ts), system.nx),
        mode=tuple(ms),
        events=tuple(events),
        params=p,
        inputs=u,
        x0=x0,
        final_state=np.asarray(xf, dtype=float),
        t_final=float(tf),
        final_mode=mode,
        status=status,
        sensitivities=sens,
        stats={"segments": len(segments) - len(events), "events": len(events)},
    )

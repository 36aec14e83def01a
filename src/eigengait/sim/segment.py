"""One mode of a hybrid system as a CasADi event-aware integrator call.

A *segment* integrates one mode from ``(t0, x0)`` until the first of its guards fires or
until the horizon ``H`` has elapsed, whichever comes first. It is a CasADi Function

    segment(x0[nx], p[np], u[nu], t0, H) -> (xe[nx], dt, event)

where ``xe`` is the state at the event (pre-reset) or at ``t0 + H``, ``dt`` the elapsed
time and ``event`` the global transition index that fired (``-1`` when the horizon was
reached). Its derivatives, including those of the event time, are exact (CasADi
differentiates through the event location).

How it is done: time is scaled, ``t = t0 + H tau`` with ``tau`` in ``[0, 1]``, and the
integrated state is augmented to ``(x, c, a, e, arm)``: ``c`` the elapsed time, ``a`` an
"active" flag, ``e`` the index of the event that fired and ``arm`` one flag per guard.
The flow is ``H a (f, 1, 0, 0, 0)``; every armed guard of the mode is an event indicator
while ``a = 1``. The CasADi ``transition`` of a guard event sets ``a = 0`` (frozen
dynamics, no further events) and records the event index. A guard that is not clearly
positive at the start of the mode is armed by an extra "arming" event when it rises
above ``SimOptions.arm_threshold``, so CasADi's positive-to-negative rule holds also for
guards that sit at zero after a reset (a section that has just fired). So a single
integrator call returns exactly the pre-event state, the event time and which event it
was, with sensitivities. The reset map is
applied outside (by :mod:`eigengait.sim.simulate` or :mod:`eigengait.sim.flowmap`).
"""

from __future__ import annotations

import contextlib
import io
import sys
from dataclasses import dataclass
from typing import Literal

import casadi as ca

from eigengait.errors import ModelError
from eigengait.model.hybrid import HybridSystem

Method = Literal["erk", "rosenbrock"]
_METHODS = ("erk", "rosenbrock")
_BACKENDS = ("casadi", "heyoka")


@dataclass(frozen=True)
class SimOptions:
    """Integrator settings shared by every backend.

    Attributes
    ----------
    method:
        CasADi integrator plugin: ``"erk"`` (explicit embedded Runge-Kutta, default) or
        ``"rosenbrock"`` (linearly implicit, for stiff compliant contacts). Both locate
        events on the dense output and differentiate through them; the other CasADi
        plugins are excluded on purpose (wrong adjoints with events, misplaced events).
    rtol, atol:
        Relative and absolute tolerances.
    max_events:
        Event count at which a run is declared Zeno and stopped with an error.
    event_tol:
        Tolerance of the event location iteration.
    samples:
        Dense output samples per segment chunk (plots and animations only).
    dense_dt:
        Longest sample spacing of the dense output, in seconds (``None``: one chunk per
        segment).
    arm_threshold:
        A guard that starts a mode at or just above zero (the section that has just
        fired, a lift-off guard at touchdown) is armed only once its indicator exceeds
        this value; this keeps an apex from firing twice on round-off.
    max_step:
        Longest integration step in seconds (``None``: unbounded). CasADi's error control
        watches the nominal states only, so on a nominal motion that its Runge-Kutta
        pair integrates exactly (a free fall with the joints at rest) the steps grow
        without bound while the sensitivities, which are not polynomial, lose accuracy.
        Set a bound (a fraction of the fastest period) when sensitivities of such motions
        matter. Applied as a bound on the scaled time of each segment relative to the
        run's horizon, so every physical step is at most ``max_step``.
    max_num_steps:
        Step limit of one segment (stiff compliant contacts need many steps).
    backend:
        ``"casadi"`` (CasADi event-aware integrators, differentiable inside CasADi graphs;
        the OCP layer needs it) or ``"heyoka"`` (heyoka's Taylor method with terminal
        events, :mod:`eigengait.sim.heyoka_backend`: near-limit speed at tight
        tolerances; ``method``, ``event_tol`` and ``max_step`` do not apply, its single
        tolerance is ``min(rtol, atol)``). Used by :func:`~eigengait.sim.simulate`,
        :class:`~eigengait.sim.FlowMap` and :class:`~eigengait.orbits.PoincareMap`.
    compile:
        Let :func:`~eigengait.sim.simulate` run the segment integrators as compiled C
        (:func:`~eigengait.sim.codegen.compile_function`: gcc, cached on disk, so a model
        structure compiles once; falls back to the CasADi virtual machine with a
        :class:`~eigengait.sim.codegen.CodegenWarning`). Same integrator, tolerances and
        events; only faster. Runs with sensitivities and the dense samples stay on the
        virtual machine; :class:`~eigengait.sim.FlowMap` has its own ``compile`` argument.
    """

    method: Method = "erk"
    rtol: float = 1e-10
    atol: float = 1e-10
    max_events: int = 200
    event_tol: float = 1e-14
    max_event_iter: int = 100
    arm_threshold: float = 1e-10
    max_step: float | None = None
    max_num_steps: int = 100_000
    samples: int = 40
    dense_dt: float | None = 0.01
    compile: bool = False
    backend: str = "casadi"

    def __post_init__(self) -> None:
        if self.backend not in _BACKENDS:
            raise ModelError(
                f"unknown simulation backend {self.backend!r}; valid: {', '.join(_BACKENDS)}"
            )
        if self.method not in _METHODS:
            raise ModelError(
                f"unknown integrator method {self.method!r}; valid: {', '.join(_METHODS)}"
            )
        for name in ("rtol", "atol", "event_tol"):
            val = getattr(self, name)
            if not (val > 0 and val < 1):
                raise ModelError(f"SimOptions.{name} must be in (0, 1), got {val}")
        if self.max_events < 1:
            raise ModelError(f"SimOptions.max_events must be >= 1, got {self.max_events}")
        if self.samples < 1:
            raise ModelError(f"SimOptions.samples must be >= 1, got {self.samples}")
        if self.dense_dt is not None and not self.dense_dt > 0:
            raise ModelError(f"SimOptions.dense_dt must be positive, got {self.dense_dt}")
        if self.max_step is not None and not self.max_step > 0:
            raise ModelError(f"SimOptions.max_step must be positive, got {self.max_step}")
        if self.max_num_steps < 1:
            raise ModelError(f"SimOptions.max_num_steps must be >= 1, got {self.max_num_steps}")


def _integrator_options(opts: SimOptions, horizon: float | None = None) -> dict:
    out = {"abstol": opts.atol, "reltol": opts.rtol, "max_num_steps": opts.max_num_steps}
    if opts.max_step is not None and horizon is not None:
        out["max_step_size"] = min(1.0, opts.max_step / horizon)
    return out


def build_segment(
    system: HybridSystem, mode: str, opts: SimOptions, horizon: float | None = None
) -> ca.Function:
    """The segment Function of ``mode`` (see module docstring). ``horizon`` is the
    longest time a segment of the run may cover; with ``opts.max_step`` it sets the
    bound of the scaled step."""
    nx = system.nx
    t0, H = ca.SX.sym("t0"), ca.SX.sym("H")
    c, a, e = ca.SX.sym("c"), ca.SX.sym("a"), ca.SX.sym("e")
    t = t0 + c
    f = ca.substitute(system.modes[mode].flow, system.t, t)
    own = [i for i, tr in enumerate(system.transitions) if tr.source == mode]
    n = len(own)
    arm = ca.SX.sym("arm", n)
    X = ca.vertcat(system.x, c, a, e, arm)
    P = ca.vertcat(system.p, system.u, t0, H)
    dae = {"x": X, "p": P, "ode": H * a * ca.vertcat(f, 1, 0, 0, ca.SX.zeros(n))}
    iopts = _integrator_options(opts, horizon)
    indicators = [ca.substitute(system.transitions[i].indicator, system.t, t) for i in own]
    if own:
        active = a > 0.5
        fire = [
            ca.if_else(ca.logic_and(active, arm[k] > 0.5), g, 1.0) for k, g in enumerate(indicators)
        ]
        arming = [
            ca.if_else(ca.logic_and(active, arm[k] < 0.5), opts.arm_threshold - g, 1.0)
            for k, g in enumerate(indicators)
        ]
        dae["zero"] = ca.vertcat(*fire, *arming)
        index, tt = ca.SX.sym("index"), ca.SX.sym("tt")
        xs, ps = ca.SX.sym("xs", X.numel()), ca.SX.sym("ps", P.numel())
        zs, us = ca.SX.sym("zs", 0), ca.SX.sym("us", 0)
        fired = index < n - 0.5
        global_index = sum(ca.if_else(index == k, float(g), 0.0) for k, g in enumerate(own))
        armed = [ca.if_else(index == n + k, 1.0, xs[nx + 3 + k]) for k in range(n)]
        post = ca.vertcat(
            xs[:nx],
            xs[nx],
            ca.if_else(fired, 0.0, xs[nx + 1]),
            ca.if_else(fired, global_index, xs[nx + 2]),
            *armed,
        )
        iopts["transition"] = ca.Function(
            "transition",
            [index, tt, xs, zs, ps, us],
            [post, zs],
            ["index", "t", "x", "z", "p", "u"],
            ["post_x", "post_z"],
        )
        iopts["event_tol"] = opts.event_tol
        iopts["max_event_iter"] = opts.max_event_iter
        iopts["max_events"] = 2 * n + 2
    with QuietEventNotice():
        F = ca.integrator(f"{system.name}_{mode}_seg", opts.method, dae, 0.0, 1.0, iopts)
    # a guard is armed at the start only if it is clearly positive there
    arm_fn = ca.Function(
        "arm0",
        [system.x, system.p, system.u, t0],
        [
            ca.vertcat(*[ca.substitute(g, c, 0) > opts.arm_threshold for g in indicators])
            if own
            else ca.SX(0, 1)
        ],
    )
    x0 = ca.MX.sym("x0", nx)
    p = ca.MX.sym("p", system.np)
    u = ca.MX.sym("u", system.nu)
    t0m, Hm = ca.MX.sym("t0"), ca.MX.sym("H")
    arm0 = arm_fn(x0, p, u, t0m)
    xf = F(x0=ca.vertcat(x0, 0, 1, -1, arm0), p=ca.vertcat(p, u, t0m, Hm))["xf"]
    return ca.Function(
        f"{system.name}_{mode}_segment",
        [x0, p, u, t0m, Hm],
        [xf[:nx], xf[nx], xf[nx + 2]],
        ["x0", "p", "u", "t0", "H"],
        ["xe", "dt", "event"],
    )


def build_dense(system: HybridSystem, mode: str, opts: SimOptions) -> ca.Function:
    """Event-free samples of ``mode`` at ``opts.samples`` equally spaced times in
    ``(t0, t0 + H]``: ``dense(x0, p, u, t0, H) -> X (nx, samples)``."""
    t0, H = ca.SX.sym("t0"), ca.SX.sym("H")
    tau = ca.SX.sym("tau")
    f = ca.substitute(system.modes[mode].flow, system.t, t0 + H * tau)
    dae = {"x": system.x, "t": tau, "p": ca.vertcat(system.p, system.u, t0, H), "ode": H * f}
    grid = [(k + 1) / opts.samples for k in range(opts.samples)]
    F = ca.integrator(
        f"{system.name}_{mode}_dense", opts.method, dae, 0.0, grid, _integrator_options(opts)
    )
    x0 = ca.MX.sym("x0", system.nx)
    p = ca.MX.sym("p", system.np)
    u = ca.MX.sym("u", system.nu)
    t0m, Hm = ca.MX.sym("t0"), ca.MX.sym("H")
    X = F(x0=x0, p=ca.vertcat(p, u, t0m, Hm))["xf"]
    return ca.Function(f"{system.name}_{mode}_dense", [x0, p, u, t0m, Hm], [X])


class QuietEventNotice:
    """Silence CasADi's "Event support is experimental" notice for one construction.

    CasADi prints it to stderr when an integrator with events is created. It is a known,
    deliberate use (see docs/design.md), so that one line is dropped here and nowhere
    else; any other output is passed on unchanged.
    """

    _NOTICE = "Event support is experimental"

    def __enter__(self):
        self._buffer = io.StringIO()
        self._redirect = contextlib.redirect_stderr(self._buffer)
        self._redirect.__enter__()
        return self

    def __exit__(self, *exc):
        self._redirect.__exit__(*exc)
        for line in self._buffer.getvalue().splitlines(keepends=True):
            if self._NOTICE not in line:
                sys.stderr.write(line)
        return False

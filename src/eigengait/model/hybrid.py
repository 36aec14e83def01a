"""Hybrid dynamical systems: named states, parameters, inputs, modes, guards and resets.

A :class:`HybridSystem` is the one object every analysis in eigengait consumes. It is
immutable and holds symbolic CasADi (SX) expressions in a fixed set of symbols

* ``t``: time (scalar),
* ``x``: the continuous state (``nx``), including any discrete memory the model needs
  (a foot anchor, a clock since the last impact),
* ``p``: parameters (``np``), constant during a run,
* ``u``: inputs (``nu``), held constant during a run (zero-order hold),

and compiles them on demand to CasADi Functions with the signature ``(t, x, p, u)``.

A mode has a flow ``xd = f(t, x, p, u)`` and optional mode-specific outputs. A
transition leaves a source mode when its guard ``g(t, x, p, u)`` crosses zero in the
stated direction, applies a reset ``x+ = r(t, x-, p, u)`` and enters the target mode.
A transition whose target is ``None`` ends the run (for example a fall). A transition from
a mode to itself with the identity reset marks a section (an apex) without changing the
dynamics.

Build systems with :class:`HybridSystemBuilder`; see ``eigengait.robots`` for examples.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import casadi as ca
import numpy as np

from eigengait.errors import ModelError, unknown_name
from eigengait.model.mechanics import Mechanics

Direction = Literal["falling", "rising"]
_SIGNATURE = ["t", "x", "p", "u"]


@dataclass(frozen=True)
class Parameter:
    """A named model parameter with its default value, unit and meaning."""

    name: str
    default: float
    unit: str = ""
    doc: str = ""


@dataclass(frozen=True)
class Mode:
    """A continuous phase: flow expression and mode-specific outputs (SX in t, x, p, u)."""

    name: str
    flow: ca.SX
    outputs: Mapping[str, ca.SX] = field(default_factory=dict)


@dataclass(frozen=True)
class Transition:
    """A guarded jump between modes.

    ``guard`` fires when it goes from positive to negative (``direction="falling"``) or
    from negative to positive (``"rising"``). ``reset`` is the full post-event state.
    ``target=None`` terminates the run.
    """

    name: str
    source: str
    target: str | None
    guard: ca.SX
    direction: Direction
    reset: ca.SX

    @property
    def indicator(self) -> ca.SX:
        """The guard written so that the event is a positive-to-negative crossing."""
        return self.guard if self.direction == "falling" else -self.guard


@dataclass(frozen=True, eq=False)
class HybridSystem:
    """An immutable hybrid system with named states, parameters, inputs and modes.

    Use :class:`HybridSystemBuilder` to make one. All expressions are SX in the symbols
    ``t, x, p, u``; every ``*_function`` method returns a cached ``casadi.Function`` with
    inputs ``(t, x, p, u)``.

    Attributes
    ----------
    name, description, citation:
        Identification of the model and where it comes from.
    state_names, input_names:
        Names of the entries of ``x`` and ``u`` in order.
    parameters:
        :class:`Parameter` entries in the order of ``p``.
    modes:
        Mapping from mode name to :class:`Mode`.
    transitions:
        All :class:`Transition` objects; their order is the global event index.
    outputs:
        System-wide named outputs (energy, positions); a mode output of the same name
        takes precedence inside that mode.
    initial_mode:
        Mode a simulation starts in unless told otherwise.
    default_state:
        Default value of every state (used for states not given by the user).
    conservative_modes:
        Modes in which ``outputs["energy"]`` is conserved (used by tests and checks).
    checks:
        Named matrix-valued SX expressions that must be positive definite (mass matrices).
    mechanics:
        The symbolic :class:`~eigengait.model.mechanics.Mechanics` (mass matrix, elastic
        and gravity potentials, points, task maps) for models built from mechanics.
    """

    name: str
    t: ca.SX
    x: ca.SX
    p: ca.SX
    u: ca.SX
    state_names: tuple[str, ...]
    parameters: tuple[Parameter, ...]
    input_names: tuple[str, ...]
    input_defaults: tuple[float, ...]
    modes: Mapping[str, Mode]
    transitions: tuple[Transition, ...]
    outputs: Mapping[str, ca.SX]
    initial_mode: str
    default_state: tuple[float, ...]
    description: str = ""
    citation: str = ""
    conservative_modes: tuple[str, ...] = ()
    checks: Mapping[str, ca.SX] = field(default_factory=dict)
    state_units: tuple[str, ...] = ()
    input_units: tuple[str, ...] = ()
    mechanics: Mechanics | None = None

    # -- sizes and names ---------------------------------------------------------------
    @property
    def nx(self) -> int:
        return self.x.numel()

    @property
    def np(self) -> int:
        return self.p.numel()

    @property
    def nu(self) -> int:
        return self.u.numel()

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(par.name for par in self.parameters)

    @property
    def mode_names(self) -> tuple[str, ...]:
        return tuple(self.modes)

    @property
    def event_names(self) -> tuple[str, ...]:
        return tuple(tr.name for tr in self.transitions)

    def mode_index(self, mode: str) -> int:
        if mode not in self.modes:
            raise unknown_name("mode", mode, self.modes)
        return self.mode_names.index(mode)

    def transitions_from(self, mode: str) -> tuple[Transition, ...]:
        self.mode_index(mode)
        return tuple(tr for tr in self.transitions if tr.source == mode)

    def events_named(self, name: str) -> tuple[int, ...]:
        """Global indices of the transitions called ``name`` (one per source mode)."""
        idx = tuple(i for i, tr in enumerate(self.transitions) if tr.name == name)
        if not idx:
            raise unknown_name("event", name, dict.fromkeys(self.event_names))
        return idx

    def output_names(self, mode: str | None = None) -> tuple[str, ...]:
        names = dict.fromkeys(self.outputs)
        modes = [self.modes[mode]] if mode else self.modes.values()
        for m in modes:
            names.update(dict.fromkeys(m.outputs))
        return tuple(names)

    # -- numeric vectors from names ----------------------------------------------------
    def parameter_vector(self, values: Mapping[str, float] | None = None) -> np.ndarray:
        """Default parameters overridden by ``values`` (validated by name and finiteness)."""
        return _named_vector(
            "parameter", self.parameter_names, [par.default for par in self.parameters], values
        )

    def input_vector(self, values: Mapping[str, float] | None = None) -> np.ndarray:
        return _named_vector("input", self.input_names, self.input_defaults, values)

    def state_vector(self, values: Mapping[str, float] | None = None) -> np.ndarray:
        return _named_vector("state", self.state_names, self.default_state, values)

    def as_dict(self, kind: str, vector: Sequence[float]) -> dict[str, float]:
        names = {"state": self.state_names, "parameter": self.parameter_names,
                 "input": self.input_names}[kind]
        return {n: float(v) for n, v in zip(names, np.asarray(vector).ravel(), strict=True)}

    # -- compiled functions ------------------------------------------------------------
    def _fn(self, name: str, expr: ca.SX) -> ca.Function:
        return ca.Function(name, [self.t, self.x, self.p, self.u], [expr], _SIGNATURE, ["out"])

    @functools.cache  # noqa: B019 - the system is immutable and lives as long as its cache
    def flow_function(self, mode: str) -> ca.Function:
        """``xd = f(t, x, p, u)`` of ``mode``."""
        return self._fn(f"{self.name}_{mode}_flow", self.modes[mode].flow)

    @functools.cache  # noqa: B019
    def guard_function(self, index: int) -> ca.Function:
        tr = self.transitions[index]
        return self._fn(f"{self.name}_{tr.name}_{index}_guard", tr.guard)

    @functools.cache  # noqa: B019
    def reset_function(self, index: int) -> ca.Function:
        tr = self.transitions[index]
        return self._fn(f"{self.name}_{tr.name}_{index}_reset", tr.reset)

    @functools.cache  # noqa: B019
    def output_function(self, name: str, mode: str | None = None) -> ca.Function:
        """Named output, mode-specific where the mode defines it."""
        if mode is not None and name in self.modes[mode].outputs:
            expr = self.modes[mode].outputs[name]
        elif name in self.outputs:
            expr = self.outputs[name]
        else:
            raise unknown_name("output", name, self.output_names(mode))
        return self._fn(f"{self.name}_{name}", expr)

    @functools.cache  # noqa: B019
    def check_function(self, name: str) -> ca.Function:
        return self._fn(f"{self.name}_check_{name}", self.checks[name])

    # -- validation --------------------------------------------------------------------
    def validate_point(self, x: np.ndarray, p: np.ndarray, u: np.ndarray, t: float = 0.0):
        """Raise :class:`ModelError` if a check matrix (mass matrix) is not positive
        definite at this point."""
        for name in self.checks:
            mat = np.array(self.check_function(name)(t, x, p, u))
            mat = 0.5 * (mat + mat.T)
            eig = np.linalg.eigvalsh(mat) if mat.size else np.array([1.0])
            if not np.all(np.isfinite(eig)) or eig.min() <= 1e-12 * max(1.0, abs(eig).max()):
                raise ModelError(
                    f"{self.name}: the matrix {name!r} is not positive definite at the given "
                    f"state and parameters (smallest eigenvalue {eig.min():.3g}). Check masses, "
                    f"inertias and lengths (a zero or negative mass or inertia makes the model "
                    f"singular)."
                )

    def __repr__(self) -> str:
        return (
            f"HybridSystem({self.name!r}, states={list(self.state_names)}, "
            f"modes={list(self.modes)}, events={list(dict.fromkeys(self.event_names))})"
        )


def _named_vector(kind, names, defaults, values) -> np.ndarray:
    vec = np.array(defaults, dtype=float)
    if values is None:
        return vec
    if not isinstance(values, Mapping):
        raise TypeError(f"{kind} values must be a mapping from name to number, got "
                        f"{type(values).__name__}")
    for key, val in values.items():
        if key not in names:
            raise unknown_name(kind, key, names)
        try:
            num = float(val)
        except (TypeError, ValueError):
            raise ModelError(f"{kind} {key!r} must be a number, got {val!r}") from None
        if not np.isfinite(num):
            raise ModelError(f"{kind} {key!r} must be finite, got {num}")
        vec[names.index(key)] = num
    return vec


class HybridSystemBuilder:
    """Assemble a :class:`HybridSystem` from named symbols and expressions.

    Example
    -------
    >>> b = HybridSystemBuilder("ball")
    >>> z, zd = b.states("z zd", defaults=(1.0, 0.0), units=("m", "m/s"))
    >>> g = b.parameter("g", 9.81, unit="m/s^2", doc="gravity")
    >>> e = b.parameter("e", 0.8, doc="coefficient of restitution")
    >>> b.mode("air", flow=[zd, -g])
    >>> b.transition("bounce", "air", "air", guard=z, direction="falling", reset={"zd": -e * zd})
    >>> b.output("energy", 0.5 * zd**2 + g * z)
    >>> ball = b.build()
    """

    def __init__(self, name: str, *, description: str = "", citation: str = "") -> None:
        self.name = name
        self.description = description
        self.citation = citation
        self.t = ca.SX.sym("t")
        self._x: list[ca.SX] = []
        self._state_defaults: list[float] = []
        self._state_units: list[str] = []
        self._params: list[tuple[ca.SX, Parameter]] = []
        self._inputs: list[tuple[ca.SX, float, str]] = []
        self._modes: dict[str, Mode] = {}
        self._transitions: list[tuple] = []
        self._outputs: dict[str, ca.SX] = {}
        self._checks: dict[str, ca.SX] = {}
        self._names: set[str] = set()
        self._mechanics: Mechanics | None = None

    def _claim(self, name: str) -> None:
        if not name.isidentifier():
            raise ModelError(f"{self.name}: {name!r} is not a valid symbol name")
        if name in self._names:
            raise ModelError(f"{self.name}: the name {name!r} is used twice")
        self._names.add(name)

    def states(self, names: str | Sequence[str], *, defaults: Sequence[float] | None = None,
               units: Sequence[str] | None = None) -> list[ca.SX]:
        """Declare states (whitespace-separated names or a list); returns their symbols."""
        names = names.split() if isinstance(names, str) else list(names)
        defaults = [0.0] * len(names) if defaults is None else list(defaults)
        units = [""] * len(names) if units is None else list(units)
        if not len(defaults) == len(units) == len(names):
            raise ModelError(f"{self.name}: {len(names)} state names but {len(defaults)} "
                             f"defaults and {len(units)} units")
        syms = []
        for n, d, un in zip(names, defaults, units, strict=True):
            self._claim(n)
            s = ca.SX.sym(n)
            self._x.append(s)
            self._state_defaults.append(float(d))
            self._state_units.append(un)
            syms.append(s)
        return syms

    def parameter(self, name: str, default: float, *, unit: str = "", doc: str = "") -> ca.SX:
        self._claim(name)
        s = ca.SX.sym(name)
        self._params.append((s, Parameter(name, float(default), unit, doc)))
        return s

    def input(self, name: str, default: float = 0.0, *, unit: str = "") -> ca.SX:
        self._claim(name)
        s = ca.SX.sym(name)
        self._inputs.append((s, float(default), unit))
        return s

    @property
    def x(self) -> ca.SX:
        return ca.vertcat(*self._x)

    @property
    def state_names(self) -> list[str]:
        return [s.name() for s in self._x]

    def mode(self, name: str, *, flow, outputs: Mapping[str, ca.SX] | None = None) -> None:
        """Add a mode with flow ``xd`` (a list or column of ``nx`` expressions)."""
        if name in self._modes:
            raise ModelError(f"{self.name}: mode {name!r} defined twice")
        flow = ca.vertcat(*flow) if isinstance(flow, list | tuple) else ca.SX(flow)
        if flow.shape != (len(self._x), 1):
            raise ModelError(f"{self.name}: flow of mode {name!r} has shape {flow.shape}, "
                             f"expected ({len(self._x)}, 1) for states {self.state_names}")
        self._modes[name] = Mode(name, flow, dict(outputs or {}))

    def transition(self, name: str, source: str, target: str | None, *, guard,
                   direction: Direction = "falling", reset=None) -> None:
        """Add a guarded transition.

        ``reset`` is ``None`` (identity), a mapping from state names to post-event
        expressions (other states unchanged), or a full ``nx`` expression vector.
        """
        if direction not in ("falling", "rising"):
            raise ModelError(f"{self.name}: transition {name!r}: direction must be "
                             f"'falling' or 'rising', got {direction!r}")
        self._transitions.append((name, source, target, ca.SX(guard), direction, reset))

    def output(self, name: str, expr) -> None:
        self._outputs[name] = ca.SX(expr)

    def mechanics(self, mech: Mechanics) -> None:
        """Attach the symbolic mechanics (mass matrix, potentials, points) for modal
        analysis; its mass matrix is also registered as a positive-definiteness check."""
        self._mechanics = mech
        self._checks.setdefault("mass_matrix", mech.mass_matrix)

    def check_positive_definite(self, name: str, matrix) -> None:
        """Register a matrix (a mass matrix) that must be positive definite."""
        self._checks[name] = ca.SX(matrix)

    def _reset_expr(self, name: str, reset) -> ca.SX:
        x = self.x
        if reset is None:
            return x
        if isinstance(reset, Mapping):
            names = self.state_names
            out = [x[i] for i in range(x.numel())]
            for key, expr in reset.items():
                if key not in names:
                    raise unknown_name("state", key, names)
                out[names.index(key)] = ca.SX(expr)
            return ca.vertcat(*out)
        expr = ca.vertcat(*reset) if isinstance(reset, list | tuple) else ca.SX(reset)
        if expr.shape != (x.numel(), 1):
            raise ModelError(f"{self.name}: reset of {name!r} has shape {expr.shape}, "
                             f"expected ({x.numel()}, 1)")
        return expr

    def build(self, *, initial_mode: str | None = None,
              conservative_modes: Sequence[str] = ()) -> HybridSystem:
        if not self._modes:
            raise ModelError(f"{self.name}: a hybrid system needs at least one mode")
        transitions = []
        for name, source, target, guard, direction, reset in self._transitions:
            for m in (source, target):
                if m is not None and m not in self._modes:
                    raise unknown_name("mode", m, self._modes)
            if guard.numel() != 1:
                raise ModelError(f"{self.name}: guard of {name!r} must be scalar")
            transitions.append(Transition(name, source, target, guard, direction,
                                          self._reset_expr(name, reset)))
        initial_mode = initial_mode or next(iter(self._modes))
        if initial_mode not in self._modes:
            raise unknown_name("mode", initial_mode, self._modes)
        for m in conservative_modes:
            if m not in self._modes:
                raise unknown_name("mode", m, self._modes)
        symbols = ca.vertcat(self.t, self.x, *(s for s, _ in self._params),
                             *(s for s, _, _ in self._inputs))
        _check_free_symbols(self.name, symbols, self._modes, transitions, self._outputs)
        return HybridSystem(
            name=self.name, t=self.t, x=self.x,
            p=ca.vertcat(*(s for s, _ in self._params)) if self._params else ca.SX(0, 1),
            u=ca.vertcat(*(s for s, _, _ in self._inputs)) if self._inputs else ca.SX(0, 1),
            state_names=tuple(self.state_names),
            parameters=tuple(par for _, par in self._params),
            input_names=tuple(s.name() for s, _, _ in self._inputs),
            input_defaults=tuple(d for _, d, _ in self._inputs),
            modes=dict(self._modes), transitions=tuple(transitions),
            outputs=dict(self._outputs), initial_mode=initial_mode,
            default_state=tuple(self._state_defaults), description=self.description,
            citation=self.citation, conservative_modes=tuple(conservative_modes),
            checks=dict(self._checks), state_units=tuple(self._state_units),
            input_units=tuple(un for _, _, un in self._inputs),
            mechanics=self._mechanics,
        )


def _check_free_symbols(name, symbols, modes, transitions, outputs) -> None:
    """Every expression may only use the declared symbols."""
    allowed = {s.name() for s in ca.symvar(symbols)}
    exprs = [(f"flow of {m.name!r}", m.flow) for m in modes.values()]
    exprs += [(f"output {k!r} of mode {m.name!r}", v) for m in modes.values()
              for k, v in m.outputs.items()]
    exprs += [(f"guard of {tr.name!r}", tr.guard) for tr in transitions]
    exprs += [(f"reset of {tr.name!r}", tr.reset) for tr in transitions]
    exprs += [(f"output {k!r}", v) for k, v in outputs.items()]
    for what, expr in exprs:
        free = {s.name() for s in ca.symvar(expr)} - allowed
        if free:
            raise ModelError(f"{name}: the {what} uses undeclared symbols {sorted(free)}")

"""Shared pieces of the closed-loop benchmarks (``benchmarks/control_speed*.py``).

:class:`CallbackLoop` is the loop a scipy user writes for a controlled hybrid plant: the
controller's state machine is a Python phase variable, each phase is one ``solve_ivp``
call whose right-hand side evaluates the open-loop plant's CasADi flow with the input
the Python controller computes, the phase's switch conditions and the plant's contact
guards are terminal ``solve_ivp`` events, and at an event Python applies the plant's
reset and the controller's update and picks the next phase. Subclasses say what each
phase does (:meth:`rhs`, :meth:`guards`, :meth:`jump`).

Event semantics are those of :func:`eigengait.sim.simulate` (and of the reference
backend :mod:`eigengait.sim.reference`): a guard fires on a strict crossing in its
direction, and a guard that starts a phase at zero or on the wrong side (the section
that has just fired) fires only after it has been clearly on the right side
(``ARM_THRESHOLD``). Without this a guard sitting at zero after its own reset refires
at once; with it both runs take the same events.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

ARM_THRESHOLD = 1e-10  # as SimOptions.arm_threshold


@dataclass(frozen=True)
class Guard:
    """A switch condition: ``fn(t, s)`` crossing zero in ``direction`` ("falling" or
    "rising") ends the phase with the event ``name``."""

    name: str
    fn: Callable[[float, np.ndarray], float]
    direction: str = "falling"


@dataclass
class LoopResult:
    """End of a callback-loop run: final time, state, phase and the events taken."""

    t: float
    state: np.ndarray
    phase: str
    events: list[tuple[str, float]] = field(default_factory=list)

    def count(self, name: str) -> int:
        return sum(1 for n, _ in self.events if n == name)


class CallbackLoop(ABC):
    """A controlled hybrid plant simulated phase by phase with ``solve_ivp``.

    Subclasses implement :meth:`rhs` (the closed-loop right-hand side of a phase),
    :meth:`guards` (its terminal events) and :meth:`jump` (plant reset, controller
    update and next phase at an event; ``None`` as the phase ends the run).
    """

    method = "DOP853"

    @abstractmethod
    def rhs(self, phase: str) -> Callable[[float, np.ndarray], np.ndarray]:
        """The closed-loop right-hand side ``f(t, s)`` of ``phase``."""

    @abstractmethod
    def guards(self, phase: str) -> Sequence[Guard]:
        """The terminal events of ``phase``."""

    @abstractmethod
    def jump(self, phase: str, name: str, t: float, s: np.ndarray) -> tuple[str | None, np.ndarray]:
        """The next phase (``None``: the run ends) and state after event ``name``."""

    def run(
        self,
        phase: str,
        s0: np.ndarray,
        t_final: float,
        *,
        rtol: float,
        atol: float,
        method: str | None = None,
        max_events: int = 10**5,
    ) -> LoopResult:
        t, s = 0.0, np.asarray(s0, dtype=float).copy()
        events: list[tuple[str, float]] = []
        while t < t_final:
            guards = list(self.guards(phase))
            fns = [_armed_event(g) for g in guards]
            sol = solve_ivp(
                self.rhs(phase),
                (t, t_final),
                s,
                method=method or self.method,
                rtol=rtol,
                atol=atol,
                events=fns,
            )
            if sol.status == -1:
                raise RuntimeError(f"solve_ivp failed in phase {phase!r} at t={t:g}: {sol.message}")
            fired = [(te[0], k) for k, te in enumerate(sol.t_events) if te.size]
            if not fired:
                t, s = t_final, sol.y[:, -1]
                break
            te, k = min(fired)
            t = float(te)
            events.append((guards[k].name, t))
            nxt, s = self.jump(phase, guards[k].name, t, sol.y_events[k][0])
            if nxt is None:
                break
            phase = nxt
            if len(events) >= max_events:
                raise RuntimeError(f"more than {max_events} events (Zeno)")
        return LoopResult(t, np.asarray(s, dtype=float), phase, events)


def _armed_event(guard: Guard):
    """The solve_ivp event of ``guard`` (falling crossing of the signed indicator), armed
    once the indicator has been clearly positive (module docstring)."""
    sign = 1.0 if guard.direction == "falling" else -1.0
    state = {"armed": False, "first": True}

    def event(t, s):
        val = sign * float(guard.fn(t, s))
        if not state["armed"]:
            if val > (ARM_THRESHOLD if state["first"] else 0.0):
                state["armed"] = True
            else:
                state["first"] = False
                return 1.0
        state["first"] = False
        return val

    event.terminal, event.direction = True, -1
    return event


def timed(fn: Callable[[], object], repeat: int) -> tuple[list[float], object]:
    """Wall times [s] of ``repeat`` calls of ``fn`` and the last result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out

"""Error types of eigengait.

Two failure channels (see ``docs/design.md``):

* bad input raises :class:`ModelError` (a ``ValueError``) or ``TypeError`` at once, naming
  the argument, what was expected and what was given;
* numerical trouble during a computation (a stop event never reached, Zeno behaviour,
  a non-finite state) raises :class:`SimulationError`, which carries the partial result
  so nothing computed is lost.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Any


class ModelError(ValueError):
    """A model, parameter set or initial state is malformed."""


class ModelLoadError(RuntimeError):
    """A zoo module failed to import or its ``build`` failed (exit code 4)."""


class SimulationError(RuntimeError):
    """A simulation could not finish as asked.

    Attributes
    ----------
    status:
        Short machine-readable reason: ``"event_not_reached"``, ``"zeno"``,
        ``"non_finite"``, ``"integrator_failed"``, ``"terminated"``.
    partial:
        The trajectory computed up to the failure (a :class:`~eigengait.sim.Trajectory`),
        or ``None``.
    """

    def __init__(self, message: str, *, status: str, partial: Any = None) -> None:
        super().__init__(message)
        self.status = status
        self.partial = partial


def unknown_name(kind: str, name: str, valid: Iterable[str]) -> ModelError:
    """Build the error for an unknown parameter/state/event name, with a suggestion."""
    valid = [str(v) for v in valid]
    if not isinstance(name, str):
        return ModelError(f"{kind} name must be a string, got {type(name).__name__} {name!r}.")
    close = difflib.get_close_matches(name, valid, n=1)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    listing = ", ".join(valid) if valid else "(none)"
    return ModelError(f"unknown {kind} {name!r}.{hint} Valid {kind} names: {listing}.")

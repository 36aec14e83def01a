"""Runs of the modal hopping quadruped: the hopping gait, its convergence and the
efficiency ``eta`` of eq. 25 (eigenmodes paper, section V-B, Fig. 6).

* :func:`hop_quadruped`: the closed loop (pitch locked by default, ``pitch=True`` for the
  pitching trunk) dropped from 3 cm;
* :func:`takeoff_states`: the state at every ``takeoff``;
* :func:`pitch_amplitude`: the largest ``|phi|`` over the last period;
* :func:`efficiency`: ``eta`` between two takeoffs from the work states ``W_joint``,
  ``W_motor`` (exact integrals of the positive powers);
* :func:`efficiency_from_samples`: the same ratio by trapezoidal quadrature of the power
  outputs ``P_joint``, ``P_motor`` of the dense output (an independent check);
* :func:`hopping_fixed_point`: fixed point and multipliers of the return map at takeoff
  (slow: minutes).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from eigengait.control.modal_hopping import _drop, modal_hopping
from eigengait.errors import ModelError
from eigengait.model.hybrid import HybridSystem
from eigengait.orbits import (
    FixedPoint,
    Floquet,
    NewtonOptions,
    PoincareMap,
    find_fixed_point,
    floquet_multipliers,
)
from eigengait.sim import SimOptions, Trajectory, simulate

OPTIONS = SimOptions(rtol=1e-9, atol=1e-9, max_events=5000)


def quadruped_closed_loop(*, pitch: bool = False, **gains: float) -> HybridSystem:
    """:func:`~eigengait.control.modal_hopping.modal_hopping` on
    :mod:`~eigengait.robots.modal_quadruped` (``pitch=False``: trunk pitch locked)."""
    from eigengait.robots import modal_quadruped

    return modal_hopping(modal_quadruped.build(pitch=pitch), **gains)


def hop_quadruped(
    t_final: float = 6.0,
    *,
    pitch: bool = False,
    system: HybridSystem | None = None,
    init: Mapping[str, float] | None = None,
    options: SimOptions | None = None,
    **gains: float,
) -> Trajectory:
    """Simulate the closed loop (``system``, default :func:`quadruped_closed_loop` with
    ``pitch`` and ``gains``) from the 3 cm drop at rest
    (:data:`eigengait.robots.modal_quadruped.DROP`, updated by ``init``) for ``t_final``
    seconds."""
    system = system or quadruped_closed_loop(pitch=pitch, **gains)
    start = _drop(system)
    start.update(init or {})
    return simulate(system, start, t_final=t_final, options=options or OPTIONS)


def takeoff_states(traj: Trajectory) -> np.ndarray:
    """States just after every ``takeoff`` (rows)."""
    return traj.states_after("takeoff")


def _last_period(traj: Trajectory) -> tuple[float, float]:
    times = traj.event_times("takeoff")
    if len(times) < 2:
        raise ModelError("efficiency needs a run with at least two takeoffs")
    return float(times[-2]), float(times[-1])


def pitch_amplitude(traj: Trajectory) -> float:
    """The largest trunk pitch ``|phi|`` [rad] over the last period (between the last two
    takeoffs) of the dense output; zero for the pitch-locked trunk."""
    t0, t1 = _last_period(traj)
    sel = (traj.t >= t0) & (traj.t <= t1)
    return float(np.abs(traj.output("pitch")[sel]).max())


def efficiency(traj: Trajectory) -> float:
    """``eta`` (eq. 25) over the last complete period (between the last two takeoffs):
    ``int max(P_j, 0) / int max(P_m, 0)`` from the work states."""
    t0, t1 = _last_period(traj)
    names = traj.system.state_names
    x = takeoff_states(traj)
    dj = x[-1, names.index("W_joint")] - x[-2, names.index("W_joint")]
    dm = x[-1, names.index("W_motor")] - x[-2, names.index("W_motor")]
    if not dm > 0:
        raise ModelError(f"the motors did no positive work between t = {t0:g} and {t1:g} s")
    return float(dj / dm)


def efficiency_from_samples(traj: Trajectory) -> float:
    """``eta`` over the same period by trapezoidal quadrature of the sampled powers
    ``P_joint`` and ``P_motor`` (a check of :func:`efficiency`; accuracy set by the dense
    output spacing)."""
    t0, t1 = _last_period(traj)
    sel = (traj.t >= t0) & (traj.t <= t1)
    t = traj.t[sel]
    pj = np.maximum(traj.output("P_joint")[sel], 0)
    pm = np.maximum(traj.output("P_motor")[sel], 0)
    return float(np.trapezoid(pj, t) / np.trapezoid(pm, t))


def hopping_fixed_point(
    system: HybridSystem | None = None,
    *,
    pitch: bool = False,
    warmup: float = 8.0,
    tol: float = 1e-7,
) -> tuple[FixedPoint, Floquet, PoincareMap]:
    """Fixed point of the return map at ``takeoff`` after a ``warmup`` second hop and its
    Floquet multipliers (``system`` default: :func:`quadruped_closed_loop` with ``pitch``).
    ``tol`` is the Newton tolerance (the compliant floor limits the attainable residual to
    about 1e-9)."""
    system = system or quadruped_closed_loop(pitch=pitch)
    guess = takeoff_states(hop_quadruped(warmup, system=system))[-1]
    pmap = PoincareMap(system, "takeoff", guess=guess, options=OPTIONS)
    fp = find_fixed_point(pmap, options=NewtonOptions(tol=tol))
    return fp, floquet_multipliers(pmap, fp), pmap

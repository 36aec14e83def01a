"""Runs of the modal matching jumping controller: hopping, takeoff angles, the closed-loop
return map at takeoff and its convergence (modal matching paper, section VI, Figs. 5-9).

* :func:`hop`: a simulation of the closed loop from the default drop (leg vertical, knee
  bent by 1 rad, foot 2.5 cm above the ground, 0.3 m/s forward);
* :func:`takeoff_angles`: ``alpha_TO`` of every takeoff of a run (Fig. 7);
* :func:`closed_loop_fixed_point`: the fixed point of the Poincare map at takeoff, its
  Floquet multipliers and the map (Figs. 8-9);
* :func:`return_map_iterates`: ``delta chi_k = chi_k - chi*`` of repeated returns from a
  perturbed start (the data of Figs. 8-9);
* :func:`convergence_run`: the same iterates from one simulation, with the run itself
  (:class:`ReturnMapRun` bundles them with the fixed point and its multipliers for the
  figures of :mod:`eigengait.viz.modal_jumping_map_plots`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from eigengait.control.modal_jumping import DROP, modal_jumping
from eigengait.model.hybrid import HybridSystem
from eigengait.orbits import (
    FixedPoint,
    Floquet,
    PoincareMap,
    find_fixed_point,
    floquet_multipliers,
)
from eigengait.sim import SimOptions, Trajectory, simulate

OPTIONS = SimOptions(rtol=1e-10, atol=1e-10)


def hop(
    t_final: float = 3.0,
    *,
    system: HybridSystem | None = None,
    init: Mapping[str, float] | None = None,
    options: SimOptions | None = None,
    **gains: float,
) -> Trajectory:
    """Simulate the closed loop (``system`` or :func:`modal_jumping` with ``gains``) from
    ``init`` (default :data:`DROP`) for ``t_final`` seconds."""
    system = system or modal_jumping(**gains)
    return simulate(system, dict(init or DROP), t_final=t_final, options=options or OPTIONS)


def takeoff_states(traj: Trajectory) -> np.ndarray:
    """States just after every ``liftoff`` (rows)."""
    return traj.states_after("liftoff")


def takeoff_angles(traj: Trajectory) -> np.ndarray:
    """``alpha_TO = atan2(xd, zd)`` of the hip velocity at every takeoff [rad]."""
    x = takeoff_states(traj)
    names = traj.system.state_names
    i, j = names.index("x_b1d"), names.index("x_b2d")
    return np.arctan2(x[:, i], x[:, j]) if len(x) else np.zeros(0)


def closed_loop_fixed_point(
    system: HybridSystem | None = None,
    *,
    guess: np.ndarray | None = None,
    warmup: float = 2.5,
    **gains: float,
) -> tuple[FixedPoint, Floquet, PoincareMap]:
    """Fixed point of the return map at takeoff (section ``liftoff``), started from
    ``guess`` (a full state) or the last takeoff of a ``warmup`` second hop, with its
    Floquet multipliers."""
    system = system or modal_jumping(**gains)
    if guess is None:
        guess = takeoff_states(hop(warmup, system=system))[-1]
    pmap = PoincareMap(system, "liftoff", guess=guess, options=OPTIONS)
    fp = find_fixed_point(pmap)
    return fp, floquet_multipliers(pmap, fp), pmap


def return_map_iterates(
    pmap: PoincareMap, fixed_point: FixedPoint, perturbation: Mapping[str, float], n: int = 12
) -> np.ndarray:
    """``chi_k - chi*`` (rows ``k = 0..n``, reduced coordinates) of ``n`` returns from the
    fixed point shifted by ``perturbation`` (reduced-coordinate names -> offsets)."""
    z_star = fixed_point.z
    z = z_star.copy()
    for name, dz in perturbation.items():
        z[pmap.coordinates.index(name)] += dz
    out = [z - z_star]
    for _ in range(n):
        z = pmap(z, fixed_point.params)
        out.append(z - z_star)
    return np.array(out)


def convergence_run(
    pmap: PoincareMap,
    fixed_point: FixedPoint,
    start: Mapping[str, float],
    hops: int = 10,
    *,
    system: HybridSystem | None = None,
) -> tuple[Trajectory, np.ndarray]:
    """The simulation behind Figs. 8-9: the closed loop (``system``, default the map's)
    started at takeoff from the full state ``start`` (state names -> values; missing ones
    from ``fixed_point``) for about ``hops`` hops. Returns the run and ``chi_k - chi*``
    (rows ``k = 0, 1, ...``: the start and every later takeoff, reduced coordinates of
    ``pmap``), i.e. the iterates of the return map computed by one simulation."""
    system = system or pmap.system
    if hops < 1:
        raise ValueError(f"hops must be at least 1, got {hops}")
    x0 = fixed_point.state_dict()
    unknown = set(start) - set(x0)
    if unknown:
        from eigengait.errors import unknown_name

        raise unknown_name("state", sorted(unknown)[0], x0)
    x0.update({n: float(v) for n, v in start.items()})
    mode = system.transitions[system.events_named("liftoff")[0]].target
    traj = simulate(
        system, x0, mode=mode, t_final=(hops + 0.5) * fixed_point.period, options=OPTIONS
    )
    chi = [pmap.reduce(np.array([x0[n] for n in system.state_names]))]
    chi += [pmap.reduce(x) for x in takeoff_states(traj)]
    return traj, np.array(chi) - fixed_point.z


@dataclass(frozen=True)
class ReturnMapRun:
    """One case of Figs. 8-9: the fixed point at takeoff, its multipliers, a run started
    near it and the deviations ``chi_k - chi*`` at its takeoffs (from
    :func:`convergence_run`)."""

    fixed_point: FixedPoint
    floquet: Floquet
    trajectory: Trajectory
    deviations: np.ndarray

    @property
    def coordinates(self) -> tuple[str, ...]:
        return self.fixed_point.coordinates

"""Studies of the modal bang-bang controller with Oja's rule on the compliant jumping leg
(Stratmann et al. 2017, section V-A1 and Fig. 3).

* :func:`drop_state`: the paper's start, the foot 2 cm above the ground, joints at rest;
* :func:`run_bang_bang`: one closed-loop run (Rosenbrock for the stiff ground);
* :func:`peak_states`, :func:`is_converged`: states at the trunk peaks and the paper's
  convergence test (two consecutive peaks of ``(x_b2, q1, q2, q1d, q2d)`` differ by less
  than ``1e-3 (10 cm, pi, pi, pi, pi)``);
* :func:`fixed_weight_run`, :func:`jump_height_screening`: jumping height over
  ``(c, alpha)`` with fixed weights (Fig. 3A) as plain arrays (:func:`screening_arrays`),
  :func:`refine_grid` around the peak;
* :func:`oja_trial`, :func:`oja_monte_carlo`: random ``(c, alpha0)`` trials with Oja's
  rule (Fig. 3A/B), :func:`monte_carlo_draws`;
* :func:`principal_component_check`: converged weights vs an offline PCA of the same run;
* :func:`switch_energy_check`: eq. (7) against the simulated jump of the spring potential.

ASSUMPTIONS (the paper is silent or we depart from it): jumping height is the peak trunk
height ``x_b2`` minus the trunk height of the leg standing at rest (``theta = theta0``),
the reference the paper's experiment uses; a run counts as "fallen silent" if no
switch happens in its last ``silent_window`` seconds; the Monte Carlo draws ``c`` over
the screened energies with persistent motion and ``alpha0`` uniformly over the span of
the screened angles alive at both screened energies that bracket ``c``
(:func:`live_interval`); "improving" means the fixed-weight height at the converged
angle exceeds that at ``alpha0``; it runs Oja's rule with a configurable ``gamma``
(the converged weights are a fixed point of the slow, averaged Oja dynamics, which
does not depend on ``gamma`` when ``gamma`` is small against the jumping frequency; a
larger ``gamma`` shortens the transient; the paper's 0.1 1/s needs several hundred
seconds per trial; checked: from ``alpha0 = 1.70 pi`` at c = 0.4 J, 1.7501 pi after 400 s
at 0.1 1/s, 1.7507 pi after 60 s at 1 1/s).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from eigengait.control.bangbang import (
    amplitude_for_energy,
    check_weights,
    energy_per_switch,
    modal_bang_bang,
    weight_angle,
)
from eigengait.errors import ModelError
from eigengait.model.hybrid import HybridSystem
from eigengait.sim import SimOptions, Trajectory, simulate

OPTIONS = SimOptions(method="rosenbrock", rtol=1e-6, atol=1e-7, dense_dt=None, max_events=10**6)
PEAK_SCALE = np.array([0.1, math.pi, math.pi, math.pi, math.pi]) * 1e-3  # section V-A1
PEAK_STATES = ("x_b2", "q1", "q2", "q1d", "q2d")
DROP = 0.02  # m, section V-A1


def drop_state(system: HybridSystem, height: float = DROP) -> dict[str, float]:
    """Foot ``height`` above the ground, joints at the rest motor positions, at rest."""
    names = system.parameter_names
    p = system.parameter_vector()
    q1 = p[names.index("theta0_1")] if "theta0_1" in names else -0.5
    q2 = p[names.index("theta0_2")] if "theta0_2" in names else 0.5
    l1, l2 = p[names.index("l_1")], p[names.index("l_2")]
    return {"x_b2": l1 * math.cos(q1) + l2 * math.cos(q2) + height, "q1": q1, "q2": q2}


def run_bang_bang(
    closed: HybridSystem,
    t_final: float,
    *,
    init: dict[str, float] | None = None,
    params: dict[str, float] | None = None,
    options: SimOptions = OPTIONS,
    dense: bool = False,
) -> Trajectory:
    """Simulate the closed loop from :func:`drop_state` (or ``init``) for ``t_final`` s."""
    init = drop_state(closed) if init is None else init
    check_weights(closed, init)
    return simulate(closed, init, params=params, t_final=t_final, options=options, dense=dense)


def peak_states(traj: Trajectory, names: Sequence[str] = PEAK_STATES) -> tuple[np.ndarray, ...]:
    """``(times, states)`` at the ``apex`` events; states have the columns ``names``."""
    sys = traj.system
    cols = [sys.state_names.index(n) for n in names]
    times = traj.event_times("apex")
    idx = np.searchsorted(traj.t, times)  # the pre-event sample of each event
    return times, traj.x[idx][:, cols]


def is_converged(peaks: np.ndarray, scale: np.ndarray = PEAK_SCALE) -> bool:
    """Section V-A1: the last two peaks differ by less than ``scale`` in every entry."""
    if len(peaks) < 2:
        return False
    return bool(np.all(np.abs(peaks[-1] - peaks[-2]) < scale))


@functools.lru_cache(maxsize=8)
def standing_height(plant: HybridSystem, rest: tuple[float, float] = (-0.5, 0.5)) -> float:
    """Trunk height of the leg standing at rest with ``theta = rest`` (settled drop)."""
    closed = modal_bang_bang(plant, gamma=0.0, rest=rest)
    init = drop_state(closed)
    traj = simulate(
        plant,
        init,
        inputs={"theta1": rest[0], "theta2": rest[1]},
        t_final=4.0,
        options=OPTIONS,
        dense=False,
    )
    return float(traj.final_state[plant.state_names.index("x_b2")])


@dataclass(frozen=True)
class RunSummary:
    """Outcome of one run: final peak height above standing [m], silent, converged,
    final weight angle [rad], and whether the foot is off the ground at the last peak
    (jumping rather than oscillating on the ground)."""

    height: float
    silent: bool
    converged: bool
    alpha: float
    liftoff: bool = False


def summarize(traj: Trajectory, standing: float, silent_window: float = 2.0) -> RunSummary:
    sys = traj.system
    on = traj.event_times("switch_on")
    silent = not (on.size and on[-1] > traj.t_final - silent_window)
    _, peaks = peak_states(traj)
    n = sys.state_names.index("w1")
    alpha = weight_angle(traj.final_state[n : n + 2])
    height = float(peaks[-1, 0] - standing) if len(peaks) else float("nan")
    liftoff = False
    if len(peaks) and "foot_z" in sys.output_names():
        e = next(e for e in reversed(traj.events) if e.name == "apex")
        i = int(np.searchsorted(traj.t, e.time))
        foot = sys.output_function("foot_z", e.source)(e.time, traj.x[i], traj.params, traj.inputs)
        liftoff = float(foot) > 0.0
    return RunSummary(height, silent, is_converged(peaks) and not silent, alpha, liftoff)


@functools.lru_cache(maxsize=8)
def _fixed_loop(plant: HybridSystem, eps_tau: float) -> HybridSystem:
    """The bang-bang loop with fixed weights (``gamma = 0``), built once per plant."""
    return modal_bang_bang(plant, eps_tau=eps_tau, energy=0.3, gamma=0.0)


@functools.lru_cache(maxsize=8)
def _oja_loop(plant: HybridSystem, eps_tau: float) -> HybridSystem:
    """The bang-bang loop with Oja's rule (``gamma`` set per run), built once per plant."""
    return modal_bang_bang(plant, eps_tau=eps_tau, energy=0.3, gamma=1.0)


def _amplitude(plant: HybridSystem, energy: float, eps_tau: float) -> float:
    k = float(plant.parameter_vector()[plant.parameter_names.index("k")])
    return amplitude_for_energy(energy, eps_tau, k)


def fixed_weight_run(
    plant: HybridSystem,
    energy: float,
    alpha: float,
    *,
    eps_tau: float = 0.5,
    t_final: float = 8.0,
) -> RunSummary:
    """One point of the screening of Fig. 3A: the drop of section V-A1 with fixed weights
    at angle ``alpha`` [rad] and energy per switch ``energy`` [J] (eq. 7), run for
    ``t_final`` s and summarized (:func:`summarize`)."""
    closed = _fixed_loop(plant, eps_tau)
    init = {**drop_state(closed), "w1": math.sin(alpha), "w2": math.cos(alpha)}
    amp = _amplitude(plant, energy, eps_tau)
    traj = run_bang_bang(closed, t_final, init=init, params={"theta_hat": amp})
    return summarize(traj, standing_height(plant))


def oja_trial(
    plant: HybridSystem,
    energy: float,
    alpha0: float,
    *,
    gamma: float = 1.0,
    t_final: float = 60.0,
    eps_tau: float = 0.5,
) -> dict[str, float]:
    """One Monte Carlo trial of section V-A1: the drop with Oja's rule from ``alpha0`` at
    ``energy``; then the fixed-weight jumping heights at ``alpha0`` and at the converged
    angle (:func:`fixed_weight_run`, 0 where the motion falls silent). Returns
    ``alpha_final``, ``height0``, ``height_final`` [m] and ``converged``."""
    closed = _oja_loop(plant, eps_tau)
    init = {**drop_state(closed), "w1": math.sin(alpha0), "w2": math.cos(alpha0)}
    amp = _amplitude(plant, energy, eps_tau)
    traj = run_bang_bang(closed, t_final, init=init, params={"theta_hat": amp, "gamma": gamma})
    res = summarize(traj, standing_height(plant))
    heights = []
    for a in (alpha0, res.alpha):
        s = fixed_weight_run(plant, energy, a, eps_tau=eps_tau)
        heights.append(0.0 if s.silent else s.height)
    return {
        "alpha_final": res.alpha,
        "height0": heights[0],
        "height_final": heights[1],
        "converged": res.converged,
    }


def screening_arrays(
    energies: Sequence[float], alphas: Sequence[float], runs: Sequence[RunSummary]
) -> dict[str, np.ndarray]:
    """The screening of Fig. 3A as arrays from its runs (``runs`` row-major over
    ``energies`` x ``alphas``): ``energy (nc,)``, ``alpha (na,)``, ``height (nc, na)``
    [m above standing, NaN where the motion falls silent], ``silent``, ``converged``,
    ``liftoff`` (bool, ``(nc, na)``) and ``peak_alpha (nc,)`` (angle of the highest jump,
    NaN if all silent)."""
    energies, alphas = np.asarray(energies, float), np.asarray(alphas, float)
    shape = (energies.size, alphas.size)
    if len(runs) != energies.size * alphas.size:
        raise ModelError(f"screening: {len(runs)} runs for a {shape} grid")
    silent = np.array([r.silent for r in runs]).reshape(shape)
    height = np.array([np.nan if r.silent else r.height for r in runs]).reshape(shape)
    conv = np.array([r.converged for r in runs]).reshape(shape)
    lift = np.array([r.liftoff for r in runs]).reshape(shape)
    peak = np.array([alphas[np.nanargmax(r)] if np.isfinite(r).any() else np.nan for r in height])
    return {
        "energy": energies,
        "alpha": alphas,
        "height": height,
        "silent": silent,
        "converged": conv,
        "liftoff": lift & ~silent,
        "peak_alpha": peak,
    }


def jump_height_screening(
    plant: HybridSystem,
    energies: Sequence[float],
    alphas: Sequence[float],
    *,
    eps_tau: float = 0.5,
    t_final: float = 8.0,
) -> dict[str, np.ndarray]:
    """Fig. 3A: jumping height with fixed weights over ``energies`` (J, eq. 7) x
    ``alphas`` (rad), one :func:`fixed_weight_run` after the other (a process pool maps
    the same function in :mod:`eigengait.papers.oja`); arrays of
    :func:`screening_arrays` and ``theta_hat (nc,)``."""
    runs = [
        fixed_weight_run(plant, c, a, eps_tau=eps_tau, t_final=t_final)
        for c in energies
        for a in alphas
    ]
    out = screening_arrays(energies, alphas, runs)
    out["theta_hat"] = np.array([_amplitude(plant, c, eps_tau) for c in out["energy"]])
    return out


def refine_grid(alphas: Sequence[float], heights, n: int = 20) -> np.ndarray:
    """Section V-A1: ``n`` angles over the sub-interval between the neighbours of the
    screened maximum of ``heights`` over ``alphas`` (the paper: 20)."""
    heights = np.asarray(heights, float)
    j = int(np.nanargmax(heights))
    lo, hi = alphas[max(j - 1, 0)], alphas[min(j + 1, len(alphas) - 1)]
    return np.linspace(lo, hi, n)


def refine_peak(
    plant: HybridSystem,
    energy: float,
    alphas: Sequence[float],
    heights,
    *,
    n: int = 20,
    eps_tau: float = 0.5,
    t_final: float = 8.0,
) -> float:
    """The peak angle on the :func:`refine_grid` of ``n`` angles; returns the angle of the
    highest jump."""
    fine = refine_grid(alphas, heights, n)
    scr = jump_height_screening(plant, [energy], fine, eps_tau=eps_tau, t_final=t_final)
    return float(scr["peak_alpha"][0])


def live_interval(screening: dict[str, np.ndarray], energy: float) -> np.ndarray:
    """Screened angles that keep the motion alive at ``energy``: those alive at both
    screened energies that bracket it (at the nearest one outside the screened range).
    The paper derives this interval empirically for each drawn energy (section V-A1)."""
    energies, alphas, height = screening["energy"], screening["alpha"], screening["height"]
    alive = np.isfinite(height)
    hi = int(np.clip(np.searchsorted(energies, energy), 0, energies.size - 1))
    lo = max(hi - 1, 0) if energies[hi] > energy else hi
    return alphas[alive[lo] & alive[hi]]


def monte_carlo_draws(
    screening: dict[str, np.ndarray], trials: int, seed: int = 0
) -> list[tuple[float, float]]:
    """The ``(c, alpha0)`` tuples of the Monte Carlo of section V-A1: ``c`` uniform over
    the screened energies with persistent motion (the paper's interval "which we found
    to induce stable jumping"), ``alpha0`` uniform over the :func:`live_interval` at
    ``c`` (between its smallest and largest angle)."""
    rng = np.random.default_rng(seed)
    energies, height = screening["energy"], screening["height"]
    alive = np.isfinite(height).any(axis=1)
    if not alive.any():
        raise ModelError("the screening has no energy with persistent motion to draw from")
    draws = []
    while len(draws) < trials:
        c = float(rng.uniform(energies[alive].min(), energies[alive].max()))
        ok = live_interval(screening, c)
        if ok.size == 0:
            continue  # no screened angle alive at both neighbours: draw again
        draws.append((c, float(rng.uniform(ok.min(), ok.max()))))
    return draws


def oja_monte_carlo(
    plant: HybridSystem,
    screening: dict[str, np.ndarray],
    *,
    trials: int = 40,
    gamma: float = 1.0,
    t_final: float = 60.0,
    eps_tau: float = 0.5,
    seed: int = 0,
) -> dict[str, np.ndarray]:
    """Monte Carlo of section V-A1: ``trials`` random ``(c, alpha0)``
    (:func:`monte_carlo_draws`), one :func:`oja_trial` after the other (a process pool maps
    the same function in :mod:`eigengait.papers.oja`). Returns :func:`monte_carlo_arrays`."""
    draws = monte_carlo_draws(screening, trials, seed)
    runs = [
        oja_trial(plant, c, a0, gamma=gamma, t_final=t_final, eps_tau=eps_tau) for c, a0 in draws
    ]
    return monte_carlo_arrays(draws, runs)


def monte_carlo_arrays(draws: Sequence[tuple[float, float]], runs: Sequence[dict]) -> dict:
    """Arrays ``energy``, ``alpha0``, ``alpha_final``, ``height0``, ``height_final`` [m],
    ``converged`` and ``improved`` (``height_final > height0``) of a Monte Carlo."""
    out = {
        "energy": np.array([c for c, _ in draws]),
        "alpha0": np.array([a for _, a in draws]),
        **{k: np.array([r[k] for r in runs]) for k in ("alpha_final", "height0", "height_final")},
        "converged": np.array([bool(r["converged"]) for r in runs]),
    }
    out["improved"] = out["height_final"] > out["height0"]
    return out


def principal_component_check(traj: Trajectory, t_from: float) -> dict[str, float]:
    """Dominant principal component of the joint motion ``q - theta0`` after ``t_from``
    (time-uniform resampling) vs the weights at the end of the run. Oja's rule (eq. 5)
    without a mean term converges to the dominant eigenvector of the *uncentred* second
    moment ``E[q q^T]``; the centred PCA (Matlab's ``pca`` default) is reported too.
    Angles in rad, modulo pi as :func:`weight_angle`."""
    sys = traj.system
    p = dict(zip(sys.parameter_names, traj.params, strict=True))
    cols = [sys.state_names.index(n) for n in ("q1", "q2")]
    t = np.linspace(t_from, traj.t_final, 20000)
    tt, keep = np.unique(traj.t, return_index=True)
    Q = np.column_stack([np.interp(t, tt, traj.x[keep, c]) for c in cols])
    Q -= np.array([p["theta0_1"], p["theta0_2"]])
    angles = {}
    for name, data in (("uncentred", Q), ("centred", Q - Q.mean(axis=0))):
        _, vecs = np.linalg.eigh(data.T @ data / len(data))
        angles[f"pca_{name}"] = weight_angle(vecs[:, -1])
    n = sys.state_names.index("w1")
    angles["oja"] = weight_angle(traj.final_state[n : n + 2])
    angles["w_norm"] = float(np.linalg.norm(traj.final_state[n : n + 2]))
    return angles


def switch_energy_check(traj: Trajectory) -> dict[str, np.ndarray]:
    """Eq. (7) vs the simulated jump of the SEA spring potential at every ``switch_on``:
    arrays ``predicted`` and ``simulated`` [J] (post- minus pre-switch potential)."""
    sys = traj.system
    p = dict(zip(sys.parameter_names, traj.params, strict=True))
    c = energy_per_switch(p["eps_tau"], p["theta_hat"], p["k"])
    sim = []
    for e in traj.events:
        if e.name != "switch_on":
            continue
        i = int(np.searchsorted(traj.t, e.time))  # pre-event sample, then post-event
        before = sys.output_function("spring_potential", e.source)
        after = sys.output_function("spring_potential", e.target)
        u = traj.inputs
        sim.append(
            float(after(e.time, traj.x[i + 1], traj.params, u))
            - float(before(e.time, traj.x[i], traj.params, u))
        )
    return {"predicted": np.full(len(sim), c), "simulated": np.array(sim)}

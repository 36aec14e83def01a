"""The periodic flip-flop of spec B5: periodic OCP, monodromy spectrum, stability
optimisation (Mombaur's two-level method, spec M2-M3; issue 7, acceptance 5).

The model is the zoo's ``flipflop`` (:mod:`eigengait.robots.flipflop`). With its damping
(``b``, ``b_tors``) and constant inputs it has no periodic motion, so the open-loop
controls are time-varying: each of the leg torque, the arm torque and the SEA length is a
quintic in the time since touchdown ``tau`` (Legendre coefficients ``ul0..ul5``,
``ua0..ua5``, ``us0..us5`` on ``0 <= tau <= 0.3 s``, model parameters), i.e. a
feed-forward that restarts at every touchdown, as the book's controls do with every
period.

Inner problem (:func:`periodic_flipflop_ocp`; the book's periodic multi-phase OCP):

    min  int_0^T  u_tors_l^2 + u_tors_a^2 + (u_SEA / 1 cm)^2 dt   over the 18 coefficients
         and the state,
    s.t. contact (0.15 s) and flight (0.15 s) of the spec, the arm touching down at the
         end of the flight (then the limbs swap: the zoo's touchdown reset), F_n >= 0 in
         contact, the axial leg force above 20 N (1 - tau / 0.15 s) (one push per
         contact), the leg tip above the ground in flight, periodicity.

The OCP's phases are ``flight, stance, flight``: the period is cut one mesh interval after
liftoff (the builder compares the first and the last node, and a phase sequence ending in
the touchdown reset needs a following phase), so the touchdown with its impact and
relabelling lies inside the period; the spec's initial values are the state at the start
of the ``stance`` phase (just after the touchdown impact), the OCP's guess.

The monodromy matrix (spec M2) is that of the liftoff-to-liftoff return map with the
controls as feed-forward, :class:`~eigengait.orbits.PoincareMap` on ``"liftoff"`` (exact
sensitivities through touchdown and liftoff), and its spectrum via
:func:`~eigengait.orbits.floquet_multipliers`. The transcription (RK4 multiple shooting)
is approximate, so the exact periodic solution for the optimal coefficients is re-found
by Newton on that map (:func:`polish`) before the spectrum is taken.

Outer problem (:func:`optimise_stability`): ``min rho`` over chosen parameters by
:func:`~eigengait.ocp.stability.minimize_spectral_radius`, which re-finds the periodic
solution (Newton on the return map) for each trial; the feed-forward coefficients stay
fixed at the OCP's optimum unless named as free, so the motion drifts with the
parameters (the book re-solves the inner OCP per trial instead; a ``period_bounds``
motion-type constraint keeps the period near 0.3 s).

:data:`STABLE_DESIGN` stores the open-loop stable flip-flop that the documented outer
optimisation found (spectral radius 0.932); :func:`stable_flipflop` re-analyses it.

ASSUMPTIONS: the quintic feed-forward; the 1 cm weight of ``u_SEA``; the period cut; the
mesh (30 + 30 intervals, 4 RK4 steps each); everything in :mod:`eigengait.robots.flipflop`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from eigengait import robots
from eigengait.errors import ModelError
from eigengait.model.hybrid import HybridSystem
from eigengait.ocp.builder import OCPBuilder
from eigengait.ocp.guess import OCPGuess
from eigengait.ocp.problem import OCP
from eigengait.ocp.solution import OCPSolution, Resimulation
from eigengait.ocp.solve import SolverOptions, solve_ocp
from eigengait.ocp.transcription import MultipleShooting
from eigengait.orbits import (
    FixedPoint,
    Floquet,
    NewtonOptions,
    PoincareMap,
    find_fixed_point,
    floquet_multipliers,
)
from eigengait.sim import SimOptions, simulate

_ZOO = robots.module("flipflop")
COEFFICIENTS = tuple(f"{p}{j}" for p in _ZOO.FEEDFORWARD for j in range(_ZOO.DEGREE + 1))
CONTACT, FLIGHT = 0.15, 0.15  # s, spec B5
FORCE_MARGIN = 20.0  # N, axial leg force kept above FORCE_MARGIN (1 - tau / T_contact)
SEA_SCALE = 0.01  # m: 1 cm of SEA length costs as much as 1 Nm of torque
TORQUE_BOUND, SEA_BOUND = 60.0, 0.2  # Nm, m (bounds of each coefficient)
PERIODIC_EXCLUDE = ("x_b", "x_foot")  # forward position and the stale contact point


def flipflop_system() -> HybridSystem:
    return robots.get("flipflop")


def periodic_flipflop_ocp(
    *,
    intervals: int = 30,
    free_durations: bool = False,
    params: dict | None = None,
) -> OCP:
    """The inner periodic OCP (module docstring); ``intervals`` per phase;
    ``free_durations``: contact and flight within +-30 % of 0.15 s instead of fixed."""
    if not (isinstance(intervals, int) and intervals >= 2):
        raise ModelError(
            f"flipflop: intervals must be an integer >= 2 (the first flight phase has "
            f"intervals - 1 of them), got {intervals!r}"
        )
    b = OCPBuilder(flipflop_system(), params=params, name="flipflop")
    for name in COEFFICIENTS:
        bound = SEA_BOUND if name.startswith("us") else TORQUE_BOUND
        b.free_parameter(name, bounds=(-bound, bound), guess=0.0)
    h = FLIGHT / intervals

    def dur(value):
        return (0.7 * value, 1.3 * value) if free_durations else value

    b.phase("flight", duration=dur(FLIGHT - h), intervals=intervals - 1)
    b.phase("stance", duration=dur(CONTACT), intervals=intervals)
    b.phase("flight", duration=h, intervals=1)
    b.initial_state({"x_b": 0.0})
    b.periodic(exclude=PERIODIC_EXCLUDE)
    b.contact_force("F_n", phases=[1])
    # motion type: one push per contact. Without it the optimum lets the leg force touch
    # zero early in the contact between two nodes (a grazing second touchdown), which the
    # event-exact replay takes as the liftoff; the margin shrinks to zero at liftoff
    t_zero = 0.7 * CONTACT if free_durations else CONTACT
    ramp = ca.fmax(0, 1 - b.state("tau") / t_zero)
    b.path_constraint(
        "leg force margin", b.output("F_s", "stance") - FORCE_MARGIN * ramp, 0.0, phases=[1]
    )
    b.path_constraint("leg tip above ground", b.output("leg_tip_z"), 0.0, phases=[0, 2])
    b.bound_state("y_b", 0.05, 2.0)
    effort = (
        b.output("torque_l") ** 2
        + b.output("torque_a") ** 2
        + (b.output("u_SEA_total") / SEA_SCALE) ** 2
    )
    b.lagrange(effort)
    return b.build()


def spec_guess(ocp: OCP, statics=None) -> OCPGuess:
    """The guess from the spec's initial values: a simulation with the OCP's static
    guesses (default: controls off) from the spec's post-touchdown state, sliced into the
    OCP's phases: the contact from the spec's state to liftoff is the ``stance`` guess,
    the flight after it the two ``flight`` guesses (the first from one mesh interval after
    liftoff to the touchdown); each slice is resampled onto its phase's mesh."""
    sys_ = ocp.system
    st = np.array(ocp.static_guess if statics is None else statics, dtype=float)
    params = dict(zip(sys_.parameter_names, np.asarray(ocp.params).tolist(), strict=True))
    params.update(zip(ocp.static_names, st.tolist(), strict=True))
    tr = simulate(
        sys_,
        _ZOO.SPEC_STATE,
        params=params,
        mode="stance",
        until="touchdown",
        t_max=1.0,
        options=SimOptions(dense_dt=0.002),
    )
    lo, td = tr.events[0].time, tr.events[-1].time
    h = (td - lo) / ocp.phases[0].intervals
    windows = [(lo + h, td, "flight"), (0.0, lo, "stance"), (lo, lo + h, "flight")]
    xs = []
    for (t0, t1, mode), ph in zip(windows, ocp.phases, strict=True):
        grid = np.linspace(t0, t1, ph.intervals + 1)
        inside = np.array([m == mode for m in tr.mode]) & (tr.t >= t0 - 1e-12)
        inside &= tr.t <= t1 + 1e-12
        t, x = tr.t[inside], tr.x[inside]
        xs.append(np.column_stack([np.interp(grid, t, x[:, j]) for j in range(x.shape[1])]))
    vs = tuple(np.zeros((ph.intervals, ocp.nv)) for ph in ocp.phases)
    return OCPGuess(tuple(xs), vs, tuple(ph.duration_guess for ph in ocp.phases), st)


@dataclass(frozen=True)
class FlipflopResult:
    """The periodic flip-flop: the OCP ``solution`` and its event-exact ``replay``, the
    exact periodic solution of the feed-forward (``fixed_point`` of the touchdown map
    ``pmap`` at ``params``) and its ``floquet`` analysis."""

    solution: OCPSolution
    replay: Resimulation
    params: dict
    pmap: PoincareMap
    fixed_point: FixedPoint
    floquet: Floquet

    @property
    def touchdown_state(self) -> dict:
        """The OCP's state just after the touchdown (the spec's initial values)."""
        names = self.solution.ocp.system.state_names
        return dict(zip(names, self.solution.phases[1].x[0].tolist(), strict=True))

    def as_dict(self) -> dict:
        spec = robots.module("flipflop").SPEC_STATE
        td = self.touchdown_state
        return {
            **self.solution.as_dict(),
            "replay": self.replay.as_dict(),
            "touchdown_state": td,
            "spec_initial_values": dict(spec),
            "period": self.fixed_point.period,
            "fixed_point": self.fixed_point.as_dict(),
            "floquet": self.floquet.as_dict(),
            "spectral_radius": self.floquet.spectral_radius,
        }


def liftoff_map(
    params: dict, guess: dict | np.ndarray, options: SimOptions | None = None
) -> PoincareMap:
    """The liftoff-to-liftoff return map (one period: flight, touchdown with the swap,
    contact) with the feed-forward in ``params``. Liftoff, not touchdown, is the section:
    a flight state has no consistency conditions, whereas a contact state off the contact
    manifold (tip not on the contact point) is not a state of the DAE."""
    opts = options or SimOptions(rtol=1e-11, atol=1e-11)
    return PoincareMap(
        flipflop_system(), "liftoff", guess=guess, params=params, t_max=2.0, options=opts
    )


def polish(pmap: PoincareMap, state, params=None) -> tuple[FixedPoint, Floquet]:
    """Newton on the exact return map from ``state`` (a liftoff state), then the
    multipliers of the fixed point."""
    fp = find_fixed_point(pmap, pmap.reduce(state), params=params, options=NewtonOptions(tol=1e-11))
    return fp, floquet_multipliers(pmap, fp)


def solve_periodic_flipflop(
    *,
    intervals: int = 30,
    steps: int = 4,
    free_durations: bool = False,
    options: SolverOptions | None = None,
) -> FlipflopResult:
    """Solve the inner OCP from :func:`spec_guess`, replay it, re-find the exact periodic
    solution of its feed-forward and compute the monodromy spectrum."""
    ocp = periodic_flipflop_ocp(intervals=intervals, free_durations=free_durations)
    sol = solve_ocp(
        ocp,
        spec_guess(ocp),
        method=MultipleShooting(steps=steps),
        options=options or SolverOptions(tol=1e-10, max_iter=500),
    )
    replay = sol.resimulate()
    sys_ = ocp.system
    params = dict(zip(sys_.parameter_names, np.asarray(ocp.params).tolist(), strict=True))
    params.update(zip(ocp.static_names, sol.statics.tolist(), strict=True))
    lo = sol.phases[2].x[0]
    pmap = liftoff_map(params, lo)
    fp, fl = polish(pmap, lo)
    return FlipflopResult(sol, replay, params, pmap, fp, fl)


# the spec's mechanical parameters and the leading feed-forward shapes (P_0, P_1 of both
# torques, P_0 of the SEA)
STABILITY_FREE = ("k_tors", "b_tors", "dphi", "k", "b", "ul0", "ua0", "us0", "ul1", "ua1")


@dataclass(frozen=True)
class FlipflopStability:
    """Stability optimisation of the periodic flip-flop: the Nelder-Mead ``optimum``
    (:class:`~eigengait.ocp.stability.StabilityOptimum`, spectral radius before and after)
    and the robustness ``before`` and ``after``
    (:class:`~eigengait.ocp.stability_robustness.Robustness`)."""

    optimum: object
    before: object
    after: object

    def as_dict(self) -> dict:
        return {
            **self.optimum.as_dict(),
            "robustness_before": self.before.as_dict(),
            "robustness_after": self.after.as_dict(),
        }


def optimise_stability(
    periodic: FlipflopResult,
    *,
    free: tuple[str, ...] = STABILITY_FREE,
    spread: float = 0.3,
    max_evaluations: int = 60,
    restarts: int = 1,
    amplitude: float = 0.01,
    samples: int = 16,
    max_steps: int = 20,
    period_bounds: tuple[float, float] = (0.285, 0.315),
) -> FlipflopStability:
    """Spec M3's outer problem on the periodic flip-flop: minimise the spectral radius of
    the monodromy matrix over the parameters ``free`` (model parameters within
    ``+-spread`` of their value, feed-forward coefficients within ``+-spread * 20 Nm`` or
    ``+-spread * 4 cm``) with the other feed-forward coefficients fixed, the periodic
    solution re-found for every trial and its period kept within ``period_bounds`` (a
    motion-type constraint; default 0.3 s +- 5 %); then the robustness check, ``samples`` random
    perturbations of relative size ``amplitude`` run for ``max_steps`` periods, before
    and after."""
    from eigengait.ocp.stability import SpectralRadius, minimize_spectral_radius
    from eigengait.ocp.stability_robustness import perturbed_runs

    pmap = periodic.pmap
    start = {n: float(periodic.params[n]) for n in free}
    bounds = {n: _box(n, v, spread) for n, v in start.items()}
    objective = SpectralRadius(
        pmap, free, params=periodic.params, guess=periodic.fixed_point, period_bounds=period_bounds
    )
    opt = minimize_spectral_radius(
        objective, start, bounds, restarts=restarts, max_evaluations=max_evaluations
    )
    runs = dict(amplitude=amplitude, samples=samples, max_steps=max_steps, tol=1e-6)
    before = perturbed_runs(pmap, opt.initial.fixed_point, **runs)
    after = perturbed_runs(pmap, opt.optimum.fixed_point, **runs)
    return FlipflopStability(opt, before, after)


def _box(name: str, value: float, spread: float) -> tuple[float, float]:
    """Search box of a free parameter: relative for model parameters, absolute for the
    feed-forward coefficients (which may be near zero)."""
    if name in COEFFICIENTS:
        half = spread * (0.04 if name.startswith("us") else 20.0)
        return value - half, value + half
    lo, hi = sorted((value * (1 - spread), value * (1 + spread)))
    return lo, hi


# The open-loop stable flip-flop of the third stability optimisation of docs/ocp-flipflop.md
# (the OCP optimum at intervals=20, steps=3, then 200 Nelder-Mead evaluations over
# STABILITY_FREE, spread 0.5, period 0.285-0.315 s): all parameters that differ from the
# zoo defaults, and its liftoff state. A stored design, re-analysed by stable_flipflop().
STABLE_DESIGN = {
    "ul0": 16.750449386551708,
    "ul1": -6.967170746121232,
    "ul2": -32.47704286443987,
    "ul3": -12.384417596608852,
    "ul4": 55.29548844908389,
    "ul5": 18.030609777803473,
    "ua0": -18.119288476795973,
    "ua1": 8.546415704290586,
    "ua2": 0.8086839638811884,
    "ua3": 0.4334193070517169,
    "ua4": 4.391403921512553,
    "ua5": 2.48679669477965,
    "us0": 0.01499071584238119,
    "us1": 0.048176457272599,
    "us2": -0.10586937779359813,
    "us3": 0.0379541322058082,
    "us4": 0.11441495727551952,
    "us5": -0.09184985935844545,
    "k_tors": 6.6102022385229064,
    "b_tors": 10.065875007416068,
    "dphi": 1.0718574219614871,
    "k": 469.1211608851877,
    "b": 11.791424951685023,
}
STABLE_STATE = {
    "x_b": 1.2763443578268532,
    "y_b": 0.3599922091606509,
    "phi_b": -1.793869188410954,
    "phi_l": -0.747053023536334,
    "phi_a": 2.159477402934369,
    "xd_b": 4.070346696872488,
    "yd_b": 0.9756912534095752,
    "phid_b": -11.285266193862931,
    "phid_l": -4.735343288741469,
    "phid_a": -12.644815309847807,
    "x_foot": 0.9633409968061536,
    "s_l": 0.4906568438913068,
    "s_a": 0.5000179180700774,
    "tau": 0.17017874305507993,
}


def stable_flipflop() -> tuple[PoincareMap, FixedPoint, Floquet]:
    """Re-analyse :data:`STABLE_DESIGN`: its liftoff map, the periodic solution re-found by
    Newton from :data:`STABLE_STATE`, and its multipliers."""
    pmap = liftoff_map(dict(STABLE_DESIGN), STABLE_STATE)
    fp, fl = polish(pmap, flipflop_system().state_vector(STABLE_STATE))
    return pmap, fp, fl

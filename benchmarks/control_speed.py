"""Closed-loop simulation throughput of every eigengait controller against the same loop
written with scipy ``solve_ivp`` and Python callbacks, measured in one run.

For each registered controller (``eigengait controllers``) the same closed-loop run is
timed three ways with eigengait and once as the baseline, in one process, at the same
tolerances:

* eigengait ``simulate``: the controller composed into the hybrid system, one
  :func:`eigengait.sim.simulate` call (``dense=False``; CasADi's event-aware integrator
  evaluated by the CasADi virtual machine, events located by CasADi);
* eigengait ``simulate`` compiled: the same call with ``SimOptions(compile=True)`` (the
  segment integrators as C code, :mod:`eigengait.sim.codegen`);
* eigengait ``FlowMap`` compiled: the closed loop as one :class:`eigengait.sim.FlowMap`
  to the final time, compiled to C; ``max_events`` is twice the event count of the
  ``simulate`` run plus 10.

* the baseline: the loop a scipy user writes (``benchmarks/control_speed_*.py``): the
  open-loop plant's CasADi right-hand side (and contact guards / resets where the plant
  has them) called per evaluation with the inputs a Python controller computes, the
  controller's state machine as a Python phase variable, its switch conditions as
  terminal events, its laws in numpy, one ``solve_ivp`` per phase. Each candidate scipy
  method is run once and the fastest is the baseline (non-stiff rigid / soft ground:
  DOP853, RK45, LSODA; the stiff compliant ground of the bang-bang leg: Radau, LSODA).

The compiled variants are built once and cached on disk; the build (or cache load) time is
printed separately and is not in the ratios.

Each ratio is (fastest baseline run) / (fastest eigengait run); its spread is the range of
the ratios of the paired repetitions. The runs must agree: the table prints the event
counts of both (events the baseline does not model, such as a closed loop's ``apex``
section, are left out of the count) and the largest final-state difference. Target of
issue 6: at least 20x.

Usage: ``python benchmarks/control_speed.py [--only NAME] [--repeat N] [--no-compile]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import warnings
from dataclasses import dataclass

import numpy as np

from callback_loop import timed
from eigengait.sim import FlowMap, SimOptions, simulate


@dataclass(frozen=True)
class Case:
    """One controller's benchmark run."""

    name: str
    description: str
    make: object  # () -> CallbackLoop
    t_final: float
    options: SimOptions
    methods: tuple[str, ...]
    mode: str | None = None


def _bangbang():
    from control_speed_bangbang import BangBangLoop

    return BangBangLoop()


def _jumping():
    from control_speed_modal import ModalJumpingLoop

    return ModalJumpingLoop()


def _hopping():
    from control_speed_modal import ModalHoppingLoop

    return ModalHoppingLoop()


def _trot():
    from control_speed_eigenmanifold import EigenmanifoldLoop

    return EigenmanifoldLoop("trot")


def _pronk():
    from control_speed_eigenmanifold import EigenmanifoldLoop

    return EigenmanifoldLoop("pronk")


def _opts(**kw) -> SimOptions:
    return SimOptions(dense_dt=None, max_events=10**5, **kw)


NONSTIFF = ("DOP853", "RK45", "LSODA")
CASES = {
    "bangbang": Case(
        "bangbang",
        "bang-bang + Oja on jumping_leg (compliant ground), 2 cm drop, 1 s",
        _bangbang,
        1.0,
        _opts(method="rosenbrock", rtol=1e-6, atol=1e-7),
        ("Radau", "LSODA"),
    ),
    "modal_jumping": Case(
        "modal_jumping",
        "modal matching jumping on jumping_leg (rigid ground), DROP, 2 s",
        _jumping,
        2.0,
        _opts(rtol=1e-8, atol=1e-8),
        NONSTIFF,
    ),
    "modal_hopping": Case(
        "modal_hopping",
        "modal hopping on modal_quadruped (pitch locked, soft ground), 3 cm drop, 1 s",
        _hopping,
        1.0,
        _opts(rtol=1e-8, atol=1e-8),
        NONSTIFF,
    ),
    "eigenmanifold_trot": Case(
        "eigenmanifold_trot",
        "eigenmanifold trot on pslip_quadruped, E_d = 14 J, Fig. 8 start, 3 s",
        _trot,
        3.0,
        _opts(rtol=1e-8, atol=1e-8),
        NONSTIFF,
        "double",
    ),
    "eigenmanifold_pronk": Case(
        "eigenmanifold_pronk",
        "eigenmanifold pronk on pslip_quadruped, E_d = 14 J, Fig. 8 start, 3 s",
        _pronk,
        3.0,
        _opts(rtol=1e-8, atol=1e-8),
        NONSTIFF,
        "double",
    ),
}


VARIANTS = ("simulate", "simulate compiled", "FlowMap compiled")


@dataclass(frozen=True)
class Row:
    """Timings [s] of one controller: the baseline and each eigengait variant."""

    case: Case
    method: str
    scipy: list[float]
    ours: dict[str, list[float]]
    build: dict[str, float]
    events: dict[str, int]
    difference: dict[str, float]

    def ratio(self, variant: str) -> tuple[float, float, float]:
        """Best-to-best ratio and the range of the paired ratios."""
        fast = self.ours.get(variant)
        if not fast:
            return (float("nan"),) * 3
        pairs = [b / f for b, f in zip(self.scipy, fast, strict=False)]
        return min(self.scipy) / min(fast), min(pairs), max(pairs)


def run_case(case: Case, repeat: int, compile_: bool) -> Row:
    loop = case.make()
    phase, s0 = loop.start()
    closed, opts = loop.closed, case.options
    p, u = closed.parameter_vector(), closed.input_vector()
    kw = dict(mode=case.mode, t_final=case.t_final, dense=False)

    def baseline(method):
        return loop.run(phase, s0, case.t_final, rtol=opts.rtol, atol=opts.atol, method=method)

    traj = simulate(closed, s0, options=opts, **kw)  # warm-up: builds the integrators
    runs = {"simulate": lambda: simulate(closed, s0, options=opts, **kw)}
    build = {}
    if compile_:
        t0 = time.perf_counter()
        fast = dataclasses.replace(opts, compile=True)
        simulate(closed, s0, options=fast, **kw)
        build["simulate compiled"] = time.perf_counter() - t0
        runs["simulate compiled"] = lambda: simulate(closed, s0, options=fast, **kw)
        t0 = time.perf_counter()
        fm = FlowMap(
            closed,
            t_final=case.t_final,
            mode=case.mode,
            options=opts,
            compile=True,
            max_events=2 * len(traj.events) + 10,
        )
        fm_out = fm.function(s0, p, u)
        build["FlowMap compiled"] = time.perf_counter() - t0
        runs["FlowMap compiled"] = lambda: fm.function(s0, p, u)
    with warnings.catch_warnings():  # scipy's finite-difference Jacobians overflow on trial
        warnings.simplefilter("ignore", RuntimeWarning)  # steps into a stiff ground
        first = {}
        for m in case.methods:  # each candidate once; the fastest is the baseline
            dt, res = timed(lambda m=m: baseline(m), 1)
            first[m] = (dt[0], res)
        method = min(first, key=lambda m: first[m][0])
        scipy_t, res = [first[method][0]], first[method][1]
        ours = {v: [] for v in runs}
        for k in range(repeat):  # interleaved, so that load changes hit both sides
            for v, fn in runs.items():
                ours[v] += timed(fn, 1)[0]
            if k:
                scipy_t += timed(lambda: baseline(method), 1)[0]
    names = {n for n, _ in res.events}  # events the baseline models
    sim_c = runs["simulate compiled"]() if compile_ else None
    events = {"scipy": len(res.events), "simulate": _count(traj.events, names)}
    diff = {"simulate": float(np.abs(traj.final_state - res.state).max())}
    if compile_:
        events["simulate compiled"] = _count(sim_c.events, names)
        diff["simulate compiled"] = float(np.abs(sim_c.final_state - res.state).max())
        ev = [closed.transitions[int(e)] for e in np.array(fm_out[2]).ravel() if e >= 0]
        events["FlowMap compiled"] = _count(ev, names)
        reached = float(np.array(fm_out[4]).ravel()[0]) == 1.0
        x_fm = np.array(fm_out[0]).ravel()
        diff["FlowMap compiled"] = float(np.abs(x_fm - res.state).max()) if reached else np.inf
    return Row(case, method, scipy_t, ours, build, events, diff)


def _count(events, names) -> int:
    return sum(1 for e in events if e.name in names)


def print_rows(rows: list[Row], target: float = 20.0) -> None:
    head = f"{'controller':<20} {'scipy baseline':>15}" + "".join(f" {v:>29}" for v in VARIANTS)
    print(head)
    print("-" * len(head))
    for r in rows:
        line = f"{r.case.name:<20} {r.method:>6} {min(r.scipy) * 1e3:6.0f}ms"
        for v in VARIANTS:
            if v not in r.ours:
                line += f" {'-':>29}"
                continue
            best, lo, hi = r.ratio(v)
            line += f" {min(r.ours[v]) * 1e3:6.1f}ms {best:6.1f}x ({lo:5.1f}-{hi:5.1f})"
        print(line)
    print(
        "\nratio: fastest scipy run / fastest eigengait run (range of the paired runs); "
        f"target (issue 6): >= {target:g}x"
    )
    for r in rows:
        met = [f"{v} {'met' if r.ratio(v)[0] >= target else 'NOT met'}" for v in r.ours]
        built = ", ".join(f"{v} built in {t:.1f} s" for v, t in r.build.items())
        print(f"  {r.case.name}: {r.case.description}")
        print(f"    target: {', '.join(met)}" + (f"; {built}" if built else ""))
        agree = ", ".join(
            f"{v} {r.events[v]} events, |dx| {r.difference[v]:.1e}" for v in r.difference
        )
        print(f"    agreement with scipy ({r.events['scipy']} events): {agree}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--only", choices=sorted(CASES), action="append", help="run only this controller"
    )
    ap.add_argument("--repeat", type=int, default=3, help="timed repetitions of each side")
    ap.add_argument("--no-compile", action="store_true", help="skip the compiled variants")
    args = ap.parse_args()
    rows = []
    for n in args.only or list(CASES):
        rows.append(run_case(CASES[n], args.repeat, not args.no_compile))
        print(f"... {n} done", flush=True)
    print()
    print_rows(rows)


if __name__ == "__main__":
    main()

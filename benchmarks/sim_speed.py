"""Simulation speed of eigengait against scipy's solve_ivp, measured in one run.

Prints, at equal tolerance (rtol = atol = 1e-10):

* SLIP stride (apex to apex): eigengait compiled single call, eigengait compiled batch
  of 1000 strides (per stride), eigengait uncompiled (CasADi virtual machine), and scipy
  solve_ivp with hand-written numpy right-hand side and event functions (the baseline a
  scipy user would write), with its default RK45 (the same Dormand-Prince 5(4) pair as
  CasADi's erk) and with DOP853 (order 8, scipy's fastest at tight tolerance), with the
  ratios and each method's actual error;
* jumping-leg hop on rigid ground (drop, impact, stance, lift-off, flight: the
  ``rigid_drop`` scenario): eigengait compiled single call against scipy solve_ivp
  running the same model's CasADi right-hand side (the reference backend), with the ratio;
* the cost of the exact stride Jacobian (all initial states and parameters) relative to
  one stride, compiled.

Usage: ``python benchmarks/sim_speed.py [--repeat N]`` (``make bench``).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from eigengait import robots
from eigengait.robots.jumping_leg import SCENARIOS as JUMP_SCENARIOS
from eigengait.sim import FlowMap, SimOptions, simulate_reference

TOL = 1e-10


def best_of(fn, repeat: int) -> float:
    """Smallest wall time of ``repeat`` calls (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def scipy_slip_stride(x0, m, k, l0, alpha0, g, method="RK45", tol=TOL):
    """Apex-to-apex stride of the SLIP with solve_ivp and numpy callbacks."""
    y_td = l0 * math.sin(alpha0)

    def flight(t, s):
        return [s[2], s[3], 0.0, -g]

    def touchdown(t, s):
        return s[1] - y_td

    touchdown.terminal, touchdown.direction = True, -1

    def apex(t, s):
        return s[3]

    apex.terminal, apex.direction = True, -1
    opts = {"method": method, "rtol": tol, "atol": tol}
    s = solve_ivp(flight, (0, 5), x0[:4], events=touchdown, **opts)
    t, state = s.t_events[0][0], s.y_events[0][0]
    foot = state[0] + l0 * math.cos(alpha0)

    def stance(t, s):
        dx, y = s[0] - foot, s[1]
        leg = math.hypot(dx, y)
        f = k * (l0 - leg) / (leg * m)
        return [s[2], s[3], f * dx, f * y - g]

    def liftoff(t, s):
        return math.hypot(s[0] - foot, s[1]) - l0

    liftoff.terminal, liftoff.direction = True, 1
    s = solve_ivp(stance, (t, t + 5), state, events=liftoff, **opts)
    t, state = s.t_events[0][0], s.y_events[0][0]
    s = solve_ivp(flight, (t, t + 5), state, events=apex, **opts)
    return s.t_events[0][0], s.y_events[0][0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--batch", type=int, default=1000)
    args = parser.parse_args()
    opts = SimOptions(rtol=TOL, atol=TOL)

    slip = robots.get("slip")
    x0 = slip.state_vector({"y": 1.0, "vx": 5.0, "vy": -0.2})
    p = slip.parameter_vector()
    fm_vm = FlowMap(slip, until="apex", options=opts)
    fm = FlowMap(slip, until="apex", options=opts, compile=True)
    _, x_exact = scipy_slip_stride(x0, *p, method="DOP853", tol=1e-13)
    res = fm(x0)
    err = {"eigengait": np.abs(res.final_state[:4] - x_exact).max()}
    for method in ("RK45", "DOP853"):
        err[method] = np.abs(scipy_slip_stride(x0, *p, method=method)[1] - x_exact).max()
    X0 = np.tile(x0, (args.batch, 1))
    X0[:, 1] += np.linspace(-0.03, 0.03, args.batch)
    fm.batch(X0)  # compile the batched map once, outside the timing

    t_scipy = best_of(lambda: scipy_slip_stride(x0, *p), args.repeat)
    t_dop = best_of(lambda: scipy_slip_stride(x0, *p, method="DOP853"), args.repeat)
    t_vm = best_of(lambda: fm_vm(x0), args.repeat)
    t_single = best_of(lambda: fm(x0), args.repeat)
    t_batch = best_of(lambda: fm.batch(X0), max(3, args.repeat // 5)) / args.batch
    t_jac = best_of(lambda: fm.jacobian(x0), args.repeat)

    jump = robots.get("jumping_leg", ground="rigid")
    spec = JUMP_SCENARIOS["rigid_drop"]
    jx0 = jump.state_vector(spec["init"])
    ju = jump.input_vector(spec.get("inputs"))
    jp = jump.parameter_vector(spec.get("params"))
    jfm = FlowMap(
        jump, t_final=spec["t_final"], mode=spec["mode"], options=opts, max_events=12, compile=True
    )
    jres = jfm(jx0, jp, ju)
    ref = simulate_reference(
        jump,
        jx0,
        params=jp,
        inputs=ju,
        mode=spec["mode"],
        t_final=spec["t_final"],
        rtol=TOL,
        atol=TOL,
    )
    jmismatch = np.abs(jres.final_state - ref.final_state).max()
    t_jump = best_of(lambda: jfm(jx0, jp, ju), args.repeat)
    t_jump_scipy = best_of(
        lambda: simulate_reference(
            jump,
            jx0,
            params=jp,
            inputs=ju,
            mode=spec["mode"],
            t_final=spec["t_final"],
            rtol=TOL,
            atol=TOL,
        ),
        max(3, args.repeat // 5),
    )

    rows = [
        ("SLIP stride, scipy solve_ivp RK45 (default; numpy callbacks)", t_scipy, 1.0),
        ("SLIP stride, scipy solve_ivp DOP853 (order 8; numpy callbacks)", t_dop, t_scipy / t_dop),
        ("SLIP stride, eigengait CasADi VM", t_vm, t_scipy / t_vm),
        ("SLIP stride, eigengait compiled, single call", t_single, t_scipy / t_single),
        (
            f"SLIP stride, eigengait compiled, batch of {args.batch} (per stride)",
            t_batch,
            t_scipy / t_batch,
        ),
        (
            f"jumping-leg hop ({len(jres.events)} events), scipy solve_ivp DOP853 (CasADi rhs)",
            t_jump_scipy,
            1.0,
        ),
        ("jumping-leg hop, eigengait compiled, single call", t_jump, t_jump_scipy / t_jump),
    ]
    print(f"tolerance rtol = atol = {TOL:g}; best of {args.repeat} runs\n")
    print(f"{'case':72s} {'time':>12s} {'speed-up':>10s}")
    for name, t, ratio in rows:
        print(f"{name:72s} {t * 1e3:9.4f} ms {ratio:9.1f}x")
    print(
        f"\nexact stride Jacobian (d xf / d (x0, p), compiled): {t_jac * 1e3:.4f} ms = "
        f"{t_jac / t_single:.2f} x one stride"
    )
    print(
        "SLIP stride error against DOP853 at 1e-13: "
        + ", ".join(f"{k} {v:.1e}" for k, v in err.items())
    )
    print(f"jumping leg: eigengait vs scipy reference final state {jmismatch:.2e}")
    print(
        "\ntargets (against scipy's default RK45, the same 5(4) Runge-Kutta pair as CasADi's "
        "erk): batched >= 30x, single call >= 10x, Jacobian <= 4x one stride"
    )
    print(
        f"ratios vs RK45:   batched {t_scipy / t_batch:.1f}x, single "
        f"{t_scipy / t_single:.1f}x, Jacobian {t_jac / t_single:.2f}x, jumping leg "
        f"{t_jump_scipy / t_jump:.1f}x (scipy on the CasADi right-hand side)"
    )
    print(f"ratios vs DOP853: batched {t_dop / t_batch:.1f}x, single {t_dop / t_single:.1f}x")


if __name__ == "__main__":
    main()

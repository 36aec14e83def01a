"""Solve time and IPOPT iterations of the Stratmann et al. (2017) jumping-leg OCP against
the number of jumps (issue 7, acceptance 3).

The paper reports that 8 consecutive jumps were the most GPOPS-II would handle. Here the
total time limit is the paper's 6 s up to 8 jumps and 0.75 s per jump beyond (32 jumps of
the limit cycle, period about 0.38 s, do not fit into 6 s: IPOPT reports the problem
infeasible, as it should). The problem is solved for 1, 2, 4, 8, 16 and 32 jumps by
continuation (each solve starts from the previous solution extended by copies of its last
jump) with direct multiple shooting and IPOPT, and the script prints, per number of
jumps, the NLP size, the iterations, the wall and CPU time of the solve (build + IPOPT;
CPU time because the machine may be shared), the CPU time per iteration and both
relative to the 1-jump solve measured in the same run (ratios only: absolute times
depend on the machine).

    python benchmarks/ocp_scaling.py [--jumps 1,2,4,8,16,32] [--steps 1] [--warm]
        [--intervals 15,20,40] [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import time

from eigengait.ocp import MultipleShooting, SolverOptions, solve_ocp
from eigengait.ocp.jumping import (
    JumpSetup,
    extend_guess,
    first_guess,
    jump_summary,
    jumping_ocp,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jumps", default="1,2,4,8,16,32")
    ap.add_argument("--steps", type=int, default=2, help="RK4 steps per interval")
    ap.add_argument(
        "--intervals",
        default="15,10,40",
        help="mesh intervals (later stance, flight, first stance); the reference mesh of "
        "eigengait.ocp.jumping is 15,20,40 with --steps 1 (with 10 flight intervals one "
        "RK4 step per interval is outside RK4's stability region in flight, so the "
        "heights of --steps 1 at 15,10,40 are not converged; the timings still are "
        "those of the NLP)",
    )
    ap.add_argument("--out", help="write the per-jump summaries as JSON")
    ap.add_argument(
        "--seconds-per-jump",
        type=float,
        default=0.75,
        help="time limit max(6 s, this x jumps): the paper's 6 s hold 8 jumps; 32 jumps "
        "of the about 0.38 s limit cycle do not fit into 6 s (IPOPT: infeasible)",
    )
    ap.add_argument(
        "--warm",
        action="store_true",
        help="IPOPT warm-start settings for the continued solves (mu_init 1e-4, small "
        "bound push) instead of IPOPT's defaults",
    )
    args = ap.parse_args()
    ladder = [int(j) for j in args.jumps.split(",")]
    intervals = tuple(int(n) for n in args.intervals.split(","))
    method = MultipleShooting(args.steps)
    cold = SolverOptions(tol=1e-6, max_iter=1500, throw=False)
    warm = SolverOptions(
        tol=1e-6,
        max_iter=1500,
        throw=False,
        extra={"mu_init": 1e-4, "bound_push": 1e-6, "bound_frac": 1e-6},
    )
    rows, sol = [], None
    print(
        f"{'jumps':>5} {'vars':>6} {'iter':>5} {'wall s':>7} {'cpu s':>7} {'cpu/iter':>8} "
        f"{'cpu/cpu1':>8} {'per-iter ratio':>14}  status, alpha/pi, final height cm"
    )
    for jumps in ladder:
        limit = max(6.0, args.seconds_per_jump * jumps)
        ocp = jumping_ocp(JumpSetup(jumps, "constant", *intervals, max_time=limit))
        guess = first_guess(ocp) if sol is None else extend_guess(ocp, sol)
        t0, c0 = time.perf_counter(), time.process_time()
        options = warm if (args.warm and sol is not None) else cold
        sol = solve_ocp(ocp, guess, method=method, options=options)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        summ = jump_summary(sol)
        per_iter = cpu / max(sol.iterations, 1)
        rows.append(
            {
                "jumps": jumps,
                "variables": sol.stats["variables"],
                "iterations": sol.iterations,
                "solve_time": sol.stats["solve_time"],
                "build_time": sol.stats["build_time"],
                "wall_time": wall,
                "cpu_time": cpu,
                "time_per_iteration": per_iter,
                "status": sol.status,
                **summ,
            }
        )
        base = rows[0]
        print(
            f"{jumps:5d} {sol.stats['variables']:6d} {sol.iterations:5d} {wall:7.1f} "
            f"{cpu:7.1f} {per_iter:8.3f} {cpu / base['cpu_time']:8.1f} "
            f"{per_iter / base['time_per_iteration']:14.1f}  {sol.status}, "
            f"{summ.get('alpha_over_pi', float('nan')):.4f}, {summ['final_height_cm']:.3f}",
            flush=True,
        )
        if args.out:
            with open(args.out, "w") as fh:
                json.dump(rows, fh, indent=1, default=float)
    if len(rows) > 1:
        a, b = rows[1], rows[-1]
        growth = (b["cpu_time"] / a["cpu_time"]) / (b["jumps"] / a["jumps"])
        print(
            f"CPU time from {a['jumps']} to {b['jumps']} jumps grows {growth:.2f} x "
            f"linear (1 = linear); time per iteration "
            f"{b['time_per_iteration'] / a['time_per_iteration']:.1f} x "
            f"for {b['jumps'] / a['jumps']:.0f} x the jumps"
        )


if __name__ == "__main__":
    main()

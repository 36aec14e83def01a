"""MuJoCo beside eigengait's event-exact simulation, measured in one run (issue 17).

Prints, interleaved and repeated (best of ``--repeat``):

* MuJoCo steps per second of the exported jumping leg (Oja paper, compliant ground
  ``k_g = 1e6 N/m``, ``d_g = 2e3 N s/m``, ``mu = 1``; RK4, ``dt = 2e-5 s``, a stable step for
  this contact) on the paper's 2 cm drop, 0.1 s through impact and stance;
* the same drop with eigengait (``simulate``, Rosenbrock, rtol 1e-10) on the compliant
  model: the wall-time ratio and the agreement error at 0.1 s (frictionless, where both
  ground models are the same spring-damper, and with mu = 1, where MuJoCo's soft friction
  cone differs from our tanh friction);
* the real-time factor (simulated / wall time) of both, and of the closed loops of the
  trotting paper at E^d = 14 J, 1 s from z = 0.25 m at rest, interleaved: eigengait's
  event-exact trot of the reduced P-SLIP model against the segmented robot in MuJoCo
  (Section VI: 11 coordinates, implicitfast at dt = 1e-4 s, controller at 1 kHz in Python,
  polynomial springs through the compiled passive callback), with their ratio.

Usage: ``python benchmarks/mujoco_speed.py [--repeat N]`` (``make bench``).
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from eigengait import robots
from eigengait.robots.jumping_leg import SCENARIOS
from eigengait.sim import SimOptions, simulate
from eigengait.sim.mujoco_export import GroundContact, export_mujoco
from eigengait.sim.mujoco_run import run_mujoco

T = 0.1
DT = 2e-5


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sc = SCENARIOS["compliant_drop"]
    comp = robots.get("jumping_leg", ground="compliant")
    rigid = robots.get("jumping_leg", ground="rigid")
    p = {par.name: par.default for par in comp.parameters}
    x0 = rigid.state_vector(sc["init"])
    opts = SimOptions(method="rosenbrock", rtol=1e-10, atol=1e-12)
    results = {}
    for mu in (0.0, 1.0):
        contact = GroundContact(stiffness=p["k_g"], damping=p["d_g"], mu=max(mu, 1e-9))
        mj = export_mujoco(rigid, inputs=sc["inputs"], contact=contact, timestep=DT)
        t_ours, t_mj = [], []
        for _ in range(args.repeat):  # interleaved
            t0 = time.perf_counter()
            ours = simulate(
                comp,
                sc["init"],
                inputs=sc["inputs"],
                params={"mu": mu},
                mode="compliant",
                t_final=T,
                options=opts,
            )
            t_ours.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run = run_mujoco(mj, x0, T, record_every=run_steps(T))
            t_mj.append(time.perf_counter() - t0)
        err = np.abs(run.x[-1][:8] - ours.final_state)
        results[mu] = (min(t_ours), min(t_mj), err[:4].max(), err[4:].max(), run.steps)
    m, d = mj.model, mujoco.MjData(mj.model)
    d.qpos[:], d.qvel[:] = mj.to_mujoco(x0)
    n = 20000
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    raw = (time.perf_counter() - t0) / n
    print(f"MuJoCo {mujoco.__version__}, jumping leg, RK4, dt = {DT:g} s")
    print(
        f"  raw mj_step: {1 / raw:,.0f} steps/s ({raw * 1e6:.1f} us/step), real-time factor "
        f"{DT / raw:.3f}"
    )
    for mu, (to, tm, ep, ev, steps) in results.items():
        print(
            f"  2 cm drop, {T:g} s, mu = {mu:g}: eigengait {to * 1e3:.1f} ms, MuJoCo "
            f"{tm * 1e3:.1f} ms ({steps} steps); ratio eigengait/MuJoCo {to / tm:.2f}; "
            f"real-time factors {T / to:.3f} / {T / tm:.3f}; agreement |dq| {ep:.1e}, "
            f"|dqd| {ev:.1e}"
        )
    from eigengait.control.eigenmanifold_gaits import gait_controller, run_gait
    from eigengait.control.eigenmanifold_segmented import (
        PAPER_CONTACT,
        SegmentedGait,
        run_segmented_gait,
    )

    trot, plan, manifold = gait_controller("trot", energy=14.0)
    quad = export_mujoco(
        robots.get("segmented_quadruped"),
        contact=PAPER_CONTACT,
        timestep=1e-4,
        integrator="implicitfast",
    )
    run_gait(trot, {"z": 0.25}, mode="flight", params={"E_d": 14.0}, t_final=0.2)  # warm-up
    reduced, full = [], []
    for _ in range(args.repeat):  # interleaved
        t0 = time.perf_counter()
        run_gait(trot, {"z": 0.25}, mode="flight", params={"E_d": 14.0}, t_final=1.0)
        reduced.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        r = run_segmented_gait(quad, manifold, plan, SegmentedGait(energy=14.0), 1.0)
        full.append(time.perf_counter() - t0)
    tr, tf = min(reduced), min(full)
    print(
        f"  closed-loop trot, 14 J, 1 s: eigengait reduced model (event-exact) {tr * 1e3:.0f} "
        f"ms (real-time factor {1.0 / tr:.2f}); segmented robot in MuJoCo {tf * 1e3:.0f} ms "
        f"({r.steps} steps, real-time factor {1.0 / tf:.2f}); ratio MuJoCo/eigengait "
        f"{tf / tr:.2f} (different models: no agreement error)"
    )


def run_steps(t: float) -> int:
    return round(t / DT)


if __name__ == "__main__":
    main()

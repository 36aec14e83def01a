"""The scipy baselines of ``benchmarks/control_speed.py`` are the same closed loops.

Each Python-callback loop (``benchmarks/control_speed_*.py``: plant CasADi right-hand side,
controller in numpy, one ``solve_ivp`` per phase) is run for a short horizon and must take
the same events at the same times and end in the same state as
:func:`eigengait.sim.simulate` of the composed closed loop, at the benchmark's tolerances.
This is what makes the speed ratios a comparison of equal work. No wall times are checked.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from control_speed import CASES
from eigengait.sim import simulate

# name: (horizon [s], scipy method, absolute and relative final-state tolerance: two
# integrators at rtol 1e-8 (1e-6 for the bang-bang leg) through several events; a wrong
# law or gain shifts the events and the state by orders of magnitude more)
RUNS = {
    "bangbang": (0.25, "LSODA", 1e-4, 1e-3),  # stiff ground at rtol 1e-6: LSODA drifts most
    "modal_jumping": (0.4, "DOP853", 1e-5, 1e-5),
    "modal_hopping": (0.4, "DOP853", 1e-5, 1e-5),
    "eigenmanifold_trot": (0.8, "DOP853", 1e-5, 1e-5),
    "eigenmanifold_pronk": (0.8, "DOP853", 1e-5, 1e-5),
}
_LOOPS: dict = {}


def loop_of(name: str):
    if name not in _LOOPS:
        _LOOPS[name] = CASES[name].make()
    return _LOOPS[name]


@pytest.mark.parametrize("name", sorted(RUNS))
def test_callback_loop_agrees_with_simulate(name):
    case, (horizon, method, atol, rtol) = CASES[name], RUNS[name]
    loop = loop_of(name)
    phase, s0 = loop.start()
    traj = simulate(
        loop.closed, s0, mode=case.mode, t_final=horizon, options=case.options, dense=False
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # finite-difference Jacobians
        res = loop.run(
            phase, s0, horizon, rtol=case.options.rtol, atol=case.options.atol, method=method
        )
    modelled = {n for n, _ in res.events}
    ours = [(e.name, e.time) for e in traj.events if e.name in modelled]
    assert len(res.events) >= 2, "the horizon must include switches of the controller"
    assert [n for n, _ in ours] == [n for n, _ in res.events]
    np.testing.assert_allclose([t for _, t in res.events], [t for _, t in ours], atol=1e-5)
    np.testing.assert_allclose(res.state, traj.final_state, atol=atol, rtol=rtol)


def test_hopping_foot_height_is_the_plant_kinematics():
    loop = loop_of("modal_hopping")
    _, s = loop.start()
    s = s + np.random.default_rng(0).normal(scale=0.2, size=s.size)
    plant, x = loop.plant, s[: loop.plant.nx]
    u = plant.input_vector()
    heights = [float(plant.output_function(f"foot_{leg}_z")(0.0, x, loop.pp, u)) for leg in "hf"]
    assert loop.foot_z(s) == pytest.approx(np.mean(heights), abs=1e-14)


@pytest.mark.parametrize("name", ["eigenmanifold_trot", "eigenmanifold_pronk"])
def test_mode_controller_input_is_the_closed_loop_input(name):
    """The numpy eqs. 16-18 (chart, weighted pseudoinverse) give the closed loop's u_p."""
    loop = loop_of(name)
    _, s = loop.start()
    s = s + np.random.default_rng(1).normal(scale=0.01, size=s.size)
    s[loop.nx + 4] = 1.0  # stance controller on
    closed = loop.closed
    p, u = closed.parameter_vector(), closed.input_vector()
    want = [
        float(closed.output_function(f"u_p_{n}", "double")(0.0, s, p, u))
        for n in ("alpha_h", "r_h", "alpha_f", "r_f")
    ]
    got = loop.mode_input(s, loop.legs(s))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    F = [float(closed.output_function(f"F_z_{j}", "double")(0.0, s, p, u)) for j in "hf"]
    np.testing.assert_allclose(loop.total_normal_forces(s), F, rtol=1e-9)


@pytest.mark.parametrize(
    ("name", "gain"), [("modal_jumping", "k_y"), ("eigenmanifold_trot", "gamma")]
)
def test_a_changed_law_is_detected(name, gain):
    """The agreement check can fail: a 10 % error in one gain of the Python controller moves
    the final state far beyond the tolerances above."""
    case, (horizon, method, atol, rtol) = CASES[name], RUNS[name]
    loop = loop_of(name)
    phase, s0 = loop.start()
    traj = simulate(
        loop.closed, s0, mode=case.mode, t_final=horizon, options=case.options, dense=False
    )
    right = loop.c
    loop.c = {**right, gain: 1.1 * right[gain]}
    try:
        res = loop.run(
            phase, s0, horizon, rtol=case.options.rtol, atol=case.options.atol, method=method
        )
    finally:
        loop.c = right
    excess = np.abs(res.state - traj.final_state) / (atol + rtol * np.abs(traj.final_state))
    assert excess.max() > 100


def test_simulate_compiled_segments_equal_the_virtual_machine(tmp_path, monkeypatch):
    """``SimOptions(compile=True)`` (the benchmark's "simulate compiled") runs the same
    integrator: the same events and end state as the CasADi virtual machine."""
    from eigengait import robots
    from eigengait.sim import SimOptions

    monkeypatch.setenv("EIGENGAIT_CACHE", str(tmp_path))
    ball = robots.get("bouncing_ball")
    runs = [
        simulate(ball, {"z": 1.3}, t_final=2.0, options=SimOptions(compile=c), dense=False)
        for c in (False, True)
    ]
    assert [e.name for e in runs[1].events] == [e.name for e in runs[0].events]
    assert len(runs[0].events) == 3
    np.testing.assert_allclose(runs[1].event_times(), runs[0].event_times(), rtol=1e-13)
    np.testing.assert_allclose(runs[1].final_state, runs[0].final_state, rtol=1e-13, atol=1e-14)
    assert list(tmp_path.glob("*.so")), "the segments were compiled and cached"

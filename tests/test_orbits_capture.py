"""Capture points and N-step capture regions of the LIP (Pratt and Tedrake, Fast Motions
2006) against event-exact simulation of the stepping LIP (robots.lip)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eigengait import robots
from eigengait.errors import ModelError
from eigengait.orbits.capture import (
    capture_margins,
    capture_point,
    capture_region,
    lip_state,
    omega,
    pendulum_capture_distance,
    steps_to_stop,
)
from eigengait.sim import SimOptions, simulate

H, G = 0.9, 9.81
W = math.sqrt(G / H)
TIGHT = SimOptions(rtol=1e-11, atol=1e-12)


@pytest.fixture(scope="module")
def lip():
    return robots.get("lip")


def test_lip_state_is_the_closed_form_of_the_simulated_pendulum(lip):
    x0, v0 = -0.1, 0.5
    traj = simulate(
        lip,
        {"x": x0, "xd": v0, "p": 0.0},
        t_final=0.3,
        params={"trigger": 10.0},
        options=TIGHT,
    )
    x, v = lip_state(x0, v0, traj.t, h=H)
    assert np.abs(x - traj.state("x")).max() < 1e-9
    assert np.abs(v - traj.state("xd")).max() < 1e-9


def test_capture_point_brings_the_mass_to_rest(lip):
    """Eq. 13: with the foot (CoP) at x + v sqrt(h/g) the CoM comes to rest above it."""
    x0, v0 = 0.0, 0.6
    p = float(capture_point(x0, v0, h=H))
    assert p == pytest.approx(v0 / W)
    traj = simulate(
        lip, {"x": x0, "xd": v0, "p": p}, t_final=2.5, params={"trigger": 10.0}, options=TIGHT
    )
    # only the decaying mode is left: x - p = (x0 - p) e^{-wt}, no growing part
    decay = (x0 - p) * math.exp(-W * traj.t_final)
    assert abs(traj.final_state[0] - (p + decay)) < 1e-7
    assert abs(traj.final_state[1] + W * decay) < 1e-6
    late = simulate(lip, {"x": x0, "xd": v0, "p": p * 0.98}, t_final=2.5, params={"trigger": 10.0})
    assert late.final_state[0] > p + 0.05  # a foot 2 % short: the mass runs away


def test_the_two_capture_estimates_and_their_spread():
    """Eq. 10 (constant leg length) lies above eq. 13 (constant height) by
    sqrt(1 + v^2 / (4 g h0))."""
    v = np.linspace(0.2, 2.0, 10)
    ratio = pendulum_capture_distance(v, h0=H) / (v / W)
    assert np.allclose(ratio, np.sqrt(1 + v**2 / (4 * G * H)))
    assert ratio.max() < 1.15  # the chapter: within 15 % for typical human values


def test_steps_to_stop_is_the_simulated_step_to_step_velocity(lip):
    """Eq. 18: the velocity each time the CoM passes over the stance foot, simulated with
    the step taken when the CoM is r_accel beyond the foot and placed r_step ahead."""
    r_step, r_accel, v0 = 0.2, 0.05, 1.1
    n, v = steps_to_stop(v0, r_step=r_step, r_accel=r_accel, h=H)
    traj = simulate(
        lip,
        {"x": 0.0, "xd": v0, "p": 0.0},
        t_final=4.0,
        params={"trigger": r_accel, "step": r_accel + r_step},
        options=TIGHT,
    )
    over = [e.time for e in traj.events if e.name == "over_foot"]
    sim_v = [v0] + [float(np.interp(t, traj.t, traj.state("xd"))) for t in over]
    k = min(len(v), len(sim_v))
    assert k >= 3 and np.allclose(v[:k], sim_v[:k], atol=1e-6)
    assert n is not None and v[n - 1] / W <= r_step < v[n - 2] / W
    assert steps_to_stop(v0, r_step=0.05, r_accel=0.05, h=H)[0] is None  # r_step <= r_accel


def _greedy_stop(offset, margins, w):
    """Stop by the best strategy: CoP at the foot edge nearest the capture point, steps
    of l_max towards it after each shortest swing; True if captured within len(d)-1."""
    r = abs(offset)
    for _ in range(len(margins.d) - 1):
        if r <= margins.foot + 1e-12:
            return True
        r_swing = (r - margins.foot) * math.exp(w * margins.t_swing) + margins.foot
        r = max(r_swing - margins.l_max, 0.0)
    return r <= margins.foot + 1e-12


def test_capture_margins_grow_to_their_limit():
    m = capture_margins(h=H, foot=0.05, l_max=0.4, t_swing=0.3, n=30)
    assert m.d[0] == 0.05 and np.all(np.diff(m.d) > 0)
    assert m.d[-1] == pytest.approx(m.d_inf, rel=1e-9)
    assert m.steps_needed(0.04) == 0 and m.steps_needed(m.d[3] * 0.999) == 3
    assert m.steps_needed(m.d_inf * 1.01) is None


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 6),
    frac=st.floats(0.0, 0.999),
    foot=st.floats(0.0, 0.1),
    l_max=st.floats(0.1, 0.8),
    t_swing=st.floats(0.15, 0.6),
)
def test_margin_is_exactly_what_the_best_strategy_can_stop(n, frac, foot, l_max, t_swing):
    m = capture_margins(h=H, foot=foot, l_max=l_max, t_swing=t_swing, n=n)
    assert _greedy_stop(frac * m.d[n], m, W)
    beyond = m.d[n] * 1.001 + 1e-6
    assert not _greedy_stop(
        beyond, capture_margins(h=H, foot=foot, l_max=l_max, t_swing=t_swing, n=n), W
    )


def test_capture_region_grows_with_steps_and_vanishes_when_too_fast():
    kw = dict(h=H, foot=0.0, l_max=0.5, t_swing=0.3)
    one = capture_region(0.0, 0.5, n=1, **kw)
    two = capture_region(0.0, 0.5, n=2, **kw)
    assert one is not None and two is not None
    assert two[0] <= one[0] and two[1] >= one[1] and two[1] - two[0] > one[1] - one[0]
    xi_t = 0.5 / W * math.exp(W * 0.3)
    assert one == pytest.approx((xi_t, xi_t))  # a point foot: one point per step count
    assert capture_region(0.0, 3.0, n=1, **kw) is None
    with pytest.raises(ModelError, match="n must be >= 1"):
        capture_region(0.0, 1.0, n=0, **kw)
    with pytest.raises(ModelError, match="h must be a positive"):
        omega(-1.0)

"""Acceptance 5 (and 6 for matching): modal matching of the configuration (modal matching
paper, eqs. 14-18). The pinned two-segment leg of the eigenmodes paper (eq. 18 form, mode
of the hip point) and the stance of the jumping leg of Stratmann et al. 2017 (the leg
paper B's spec suggests; eq. 17 form with the contact constraint) converge to a mode
along the desired direction (residual < 1e-10), and the deflection motion simulated from
there follows that direction (Fig. 4a of the modal matching paper)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eigengait import robots
from eigengait.modes import (
    MatchingError,
    Stance,
    angle_between,
    linear_modes,
    match_mode,
    simulate_deflection,
)
from eigengait.papers.modes_reference import jumping_leg_stance_configuration
from eigengait.robots import two_segment_leg as two_seg
from eigengait.viz.modes_plots import plot_deflection
from test_modes_linear import two_leg_trunk

DOWN = (0.0, -1.0)


def turn(w, degrees):
    a = math.radians(degrees)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]) @ w


@pytest.fixture(scope="module")
def tsl():
    return two_seg.build(gravity=False)


@pytest.fixture(scope="module")
def jleg():
    return robots.get("jumping_leg")


START = {"q1": -0.6, "q2": 0.5}


def test_eq18_two_segment_leg_converges(tsl):
    """From a start whose compression mode is 20 deg off the target (default m_l = 0.05
    kg: the modes depend on the configuration), eq. 18 reaches |w - w_des| < 1e-10; the
    path, residual history and the mode at the end are consistent."""
    w0 = linear_modes(tsl, START, task="hip", target=DOWN).mode()
    target = turn(w0, 20.0)
    res = match_mode(tsl, target, START, task="hip")
    assert res.converged and res.form == "eq18"
    assert res.residual < 1e-10 and res.residuals[0] > 0.3
    assert res.path.shape == (res.iterations + 1, 2)
    m = linear_modes(tsl, res.best, task="hip", target=target)
    assert angle_between(m.mode(), target) < 1e-10
    assert res.stats["eigen_solves"] > res.iterations


def test_eq17_jumping_leg_stance_converges_and_keeps_the_foot(jleg):
    """Eq. 17 with z = (x_b, q_j) and the contact constraint: residual < 1e-10, the foot
    stays at its anchor (1e-12 m), and the nullspace term keeps the configuration near
    the desired one when the target is the current mode (no motion)."""
    start = jumping_leg_stance_configuration()
    w0 = linear_modes(jleg, start, stance="foot", target=DOWN).mode()
    res = match_mode(jleg, turn(w0, -15.0), start, stance="foot")
    assert res.converged and res.form == "eq17" and res.residual < 1e-10
    best = res.best
    foot = (
        best["x_b1"] + 0.08 * (-math.sin(best["q1"]) - math.sin(best["q2"])),
        best["x_b2"] - 0.08 * (math.cos(best["q1"]) + math.cos(best["q2"])),
    )
    np.testing.assert_allclose(foot, (0.0, 0.0), atol=1e-12)
    still = match_mode(jleg, w0, start, stance="foot")
    assert still.iterations == 0 and still.residual < 1e-12


def _deviation(d) -> float:
    return float(d.distance_q.max() / np.abs(d.amplitude).max())


def test_deflection_follows_the_matched_mode(tsl, jleg, tmp_path):
    """The trunk pushed along the desired direction (springs at rest at the configuration,
    no gravity) moves along it. Two-segment leg, one half period of the mode (compression
    and rebound): the perpendicular deviation is below 1 % of the amplitude at the
    matched configuration and halves with the amplitude (the mode is the tangent of the
    motion: ratio 0.4-0.6 for half the push speed), while at the start it stays above
    40 %. Jumping leg, until liftoff: below 1 % matched, above 10 % at the start. Written
    as a Fig. 4a-style figure."""
    w0 = linear_modes(tsl, START, task="hip", target=DOWN).mode()
    target = turn(w0, 20.0)
    res = match_mode(tsl, target, START, task="hip")
    half = math.pi / math.sqrt(res.eigenvalue)
    runs = {}
    for name, cfg, speed in (
        ("matched", res.best, 0.02),
        ("half", res.best, 0.01),
        ("start", START, 0.02),
        ("start_half", START, 0.01),
    ):
        th = {"theta1": cfg["q1"], "theta2": cfg["q2"]}
        runs[name] = simulate_deflection(
            tsl,
            cfg,
            target,
            speed=speed,
            t_final=half,
            task="hip",
            inputs=th,
            label=f"two-segment leg, {name}",
        )[1]
    dev = {k: _deviation(d) for k, d in runs.items()}
    assert dev["matched"] < 0.01 and 0.4 < dev["half"] / dev["matched"] < 0.6, dev
    assert min(dev["start"], dev["start_half"]) > 0.4, dev

    start = jumping_leg_stance_configuration()
    wj = linear_modes(jleg, start, stance="foot", target=DOWN).mode()
    tj = turn(wj, -15.0)
    bj = match_mode(jleg, tj, start, stance="foot").best
    jruns = {}
    for name, cfg in (("matched", bj), ("start", start)):
        traj, d = simulate_deflection(
            jleg,
            cfg,
            tj,
            speed=0.1,
            until="liftoff",
            t_max=1.0,
            stance="foot",
            mode="stance",
            params={"g": 0.0, "c": 0.0},
            inputs={"theta1": cfg["q1"], "theta2": cfg["q2"]},
            state={"x_foot": 0.0},
            label=f"jumping leg, {name}",
        )
        assert [e.name for e in traj.events] == ["liftoff"]
        jruns[name] = d
    jdev = {k: _deviation(d) for k, d in jruns.items()}
    assert jdev["matched"] < 0.01 < 0.1 < jdev["start"], jdev
    path = tmp_path / "deflection.png"
    plot_deflection([runs["matched"], runs["start"], jruns["matched"], jruns["start"]], path)
    assert path.stat().st_size > 20_000


def test_eq17_over_actuated_stance_with_artificial_coordinates():
    """Two legs on the ground (n_j = 4, x = (x, z, d1, d2), d relaxing the position of
    foot b relative to foot a): turn the vertical mode by 3 deg (more horizontal trunk
    motion and more d1); eq. 17 reaches a residual < 1e-10 and the iterate satisfies the
    constraint phi = 0 of eq. 3: foot a at its anchor, foot b at its anchor plus d
    (1e-12 m)."""
    import casadi as ca

    system = two_leg_trunk()
    stance = Stance(("foot_a", "foot_b"))
    m0 = linear_modes(system, None, stance=stance, target=(0.0, -1.0, 0.0, 0.0))
    target = m0.mode() + np.array([0.05, 0.0, 0.02, 0.0])
    assert angle_between(m0.mode(), target) > 0.04
    res = match_mode(system, target, None, stance=stance)
    assert res.residual < 1e-10 and res.form == "eq17"
    assert res.variables[:4] == ("x", "z", "d1", "d2")
    mech = system.mechanics
    feet = ca.Function("feet", [mech.q], [ca.vertcat(mech.points["foot_a"], mech.points["foot_b"])])
    q_of = lambda v: [v[n] for n in ("x", "z", "a1", "a2", "b1", "b2")]  # noqa: E731
    start = {
        n: system.default_state[system.state_names.index(n)]
        for n in ("x", "z", "a1", "a2", "b1", "b2")
    }
    f0, f1 = (np.array(feet(q_of(v))).ravel() for v in (start, res.best))
    np.testing.assert_allclose(f1[:2], f0[:2], atol=1e-12)
    shift = np.array([res.best["d1"], res.best["d2"]])
    np.testing.assert_allclose(f1[2:], f0[2:] + shift, atol=1e-12)
    assert abs(res.best["d1"]) > 1e-4  # the second foot was placed elsewhere


def test_unreachable_direction_is_reported_with_the_best_point(tsl):
    """The matched leg (m_l = 0, k1 = k2) has constant modes in polar coordinates (eq. 12):
    no configuration turns them to (1, 1). match_mode raises MatchingError (status
    singular_jacobian, a SimulationError) with the best point; throw=False returns it."""
    kw = dict(task="polar", params={"m_l": 0.0})
    with pytest.raises(MatchingError, match="unreachable") as info:
        match_mode(tsl, (1.0, 1.0), START, **kw)
    res = info.value.result
    assert info.value.status == res.status == "singular_jacobian"
    assert set(res.best) == {"q1", "q2"} and res.residual == pytest.approx(
        np.linalg.norm(np.array([1.0, 0.0]) - np.array([1.0, 1.0]) / math.sqrt(2)), rel=1e-9
    )
    again = match_mode(tsl, (1.0, 1.0), START, throw=False, **kw)
    assert not again.converged and again.residual == res.residual


def test_iteration_limit_is_reported(tsl):
    """max_iter = 2 from 20 deg off: status max_iterations, best point the last one."""
    w0 = linear_modes(tsl, START, task="hip", target=DOWN).mode()
    res = match_mode(tsl, turn(w0, 20.0), START, task="hip", max_iter=2, throw=False)
    assert res.status == "max_iterations" and res.iterations == 2
    assert res.residual == res.residuals.min() < res.residuals[0]


def test_match_result_plot_and_save(tsl, tmp_path):
    w0 = linear_modes(tsl, START, task="hip", target=DOWN).mode()
    res = match_mode(tsl, turn(w0, 10.0), START, task="hip")
    res.plot(tmp_path / "history.png")
    assert (tmp_path / "history.png").stat().st_size > 10_000
    doc = res.save(tmp_path / "match.json").read_text()
    assert '"status": "converged"' in doc


def test_match_result_best_feeds_linear_modes_with_d():
    """MatchResult.best (with the artificial coordinates d1, d2) is a valid configuration
    for linear_modes: the mode there is the matched one (1e-10)."""
    system = two_leg_trunk()
    stance = Stance(("foot_a", "foot_b"))
    m0 = linear_modes(system, None, stance=stance, target=(0.0, -1.0, 0.0, 0.0))
    target = m0.mode() + np.array([0.05, 0.0, 0.02, 0.0])
    res = match_mode(system, target, None, stance=stance)
    m = linear_modes(system, res.best, stance=stance, target=target)
    assert angle_between(m.mode(), target) < 1e-10

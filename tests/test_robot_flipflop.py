"""The flip-flop robot of spec B5 (robots/flipflop.py): coordinate readings against the spec's
initial values, the mass matrix, the contact constraint, the smooth liftoff, the touchdown
impact and the leg/arm swap symmetry. (The zoo-wide scipy, energy and sensitivity checks
run in test_sim_zoo.py.)"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eigengait import robots
from eigengait.sim import SimOptions, simulate

ZOO = robots.module("flipflop")
SPEC = ZOO.SPEC_STATE
OPTS = SimOptions(rtol=1e-11, atol=1e-11, dense_dt=0.002)


@pytest.fixture(scope="module")
def system():
    return robots.get("flipflop")


def _value(system, name, x, mode=None, params=None):
    fn = system.output_function(name, mode)
    return float(fn(0.0, x, system.parameter_vector(params), system.input_vector()))


def _at_event(tr, time, mode):
    """The sample of a trajectory at an event time in ``mode`` (before or after it)."""
    idx = [i for i in np.flatnonzero(tr.t == time) if tr.mode[i] == mode]
    assert idx, f"no sample in {mode} at t = {time}"
    return tr.x[idx[0]]


def _tip_velocity(system, limb, mode, x):
    """Velocity of a limb tip, d/dt of the tip outputs along the flow of ``mode``."""
    tip = ca.vertcat(system.outputs[f"{limb}_tip_x"], system.outputs[f"{limb}_tip_z"])
    vel = ca.jacobian(tip, system.x) @ system.modes[mode].flow
    fn = ca.Function("v", [system.t, system.x, system.p, system.u], [vel])
    return np.array(fn(0.0, x, system.parameter_vector(), system.input_vector())).ravel()


def test_registered_with_spec_parameters(system):
    assert "flipflop" in robots.names()
    p = dict(zip(system.parameter_names, system.parameter_vector(), strict=True))
    for name, ref in ZOO.REFERENCE.items():
        if isinstance(ref["value"], float) and name in p:
            assert p[name] == ref["value"]
    assert system.state_names[:5] == ("x_b", "y_b", "phi_b", "phi_l", "phi_a")


def test_spec_initial_values_are_a_post_touchdown_state(system):
    """The coordinate reading of the module docstring: at the spec's initial values the leg
    tip is on the ground (0.5 cos 0.5 = 0.4388 vs y_b = 0.439) and has no velocity across
    the leg (the touchdown impact removed it); it still compresses along the leg."""
    x = system.state_vector(SPEC)
    assert abs(_value(system, "leg_tip_z", x)) < 3e-4
    v = _tip_velocity(system, "leg", "flight", x)  # flight flow: the unconstrained tip
    phi = SPEC["phi_l"]
    across = v @ np.array([math.cos(phi), math.sin(phi)])
    assert abs(across) < 5e-3
    along = np.array([SPEC["xd_b"], SPEC["yd_b"]]) @ np.array([-math.sin(phi), math.cos(phi)])
    assert along == pytest.approx(-4.11, abs=0.01)  # hinge approaching the tip: compression
    # the relative limb rates are small (absolute angles), the arm sits near its spring rest
    assert abs(SPEC["phid_l"] - SPEC["phid_b"]) < 1.1
    rel_a = _value(system, "rel_a", x)
    assert rel_a - 0.969 == pytest.approx(-0.04, abs=0.01)


def test_mass_matrix_against_hand_derivation(system):
    mech = system.mechanics
    fn = ca.Function("M", [system.x, system.p], [mech.mass_matrix])
    x = system.state_vector(SPEC)
    M = np.array(fn(x, system.parameter_vector()))
    m_b, m_l, d, Th_b, Th_l = 2.0, 0.848, 0.24, 1.0, 0.0174
    assert M[0, 0] == pytest.approx(m_b + 2 * m_l)
    assert M[2, 2] == pytest.approx(Th_b)
    assert M[3, 3] == pytest.approx(Th_l + m_l * d**2)
    # coupling of the hinge's x motion and the leg rotation: m_l d cos(phi_l)
    assert M[0, 3] == pytest.approx(m_l * d * math.cos(SPEC["phi_l"]))
    assert M[3, 4] == pytest.approx(0.0)
    assert np.allclose(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0


def test_contact_holds_the_tip_and_lifts_off_smoothly(system):
    # start from a touchdown of the simulation (the spec's rounded values leave the tip
    # with 3 mm/s across the leg, which the index-1 contact keeps as a slow drift)
    x_td = simulate(system, SPEC, mode="stance", until="touchdown", t_max=1.0).final_state
    tr = simulate(system, x_td, mode="stance", t_final=0.25, options=OPTS)
    assert [e.name for e in tr.events][:1] == ["liftoff"]
    t_lo = tr.events[0].time
    inside = (tr.t < t_lo) & np.array([m == "stance" for m in tr.mode])
    slip, tip_z = tr.output("slip")[inside], tr.output("leg_tip_z")[inside]
    assert np.abs(slip).max() < 1e-8
    assert np.abs(tip_z - tip_z[0]).max() < 1e-8
    assert tr.output("F_s")[inside].min() > 0  # the spring pushes throughout
    # smooth liftoff: the tip is at rest in contact and leaves with zero velocity
    x_lo = _at_event(tr, t_lo, "flight")
    v = _tip_velocity(system, "leg", "flight", x_lo)
    assert np.abs(v).max() < 1e-6


def test_touchdown_impact_and_swap(system):
    """The arm's touchdown: angular momentum about the contact point and momentum along
    the arm are conserved, the new leg (the old arm) has no transverse tip velocity, the
    trunk angle turns by pi and the limbs swap."""
    tr = simulate(system, SPEC, mode="stance", until="touchdown", t_max=1.0, options=OPTS)
    ev = tr.events[-1]
    assert ev.name == "touchdown"
    x_minus, x_plus = _at_event(tr, ev.time, "flight"), tr.final_state
    names = system.state_names
    xm, xp = dict(zip(names, x_minus, strict=True)), dict(zip(names, x_plus, strict=True))
    assert xp["phi_b"] == pytest.approx(xm["phi_b"] + math.pi)
    assert xp["phi_l"] == pytest.approx(xm["phi_a"])
    assert xp["phi_a"] == pytest.approx(xm["phi_l"] + 2 * math.pi)
    assert abs(_value(system, "leg_tip_z", x_plus)) < 1e-9

    # momenta of the whole robot about the contact point c (the impulse acts there)
    mech = system.mechanics
    fn = ca.Function("M", [system.x, system.p], [mech.mass_matrix])
    p = system.parameter_vector()
    c = np.array([xp["x_foot"], 0.0])

    def momenta(xs, swap):
        q = [xs[n] for n in ("x_b", "y_b", "phi_b", "phi_l", "phi_a")]
        qd = np.array([xs[n] for n in ("xd_b", "yd_b", "phid_b", "phid_l", "phid_a")])
        M = np.array(fn(system.state_vector(xs), p))
        gen = M @ qd  # generalized momenta
        hinge = np.array(q[:2])
        contact_phi = q[3] if swap else q[4]
        r = hinge - c
        # angular momentum about c: sum of p_phi + (r x linear momentum)
        ang = gen[2] + gen[3] + gen[4] + r[0] * gen[1] - r[1] * gen[0]
        axis = np.array([math.sin(contact_phi), -math.cos(contact_phi)])
        return ang, axis @ gen[:2]

    ang_m, along_m = momenta(xm, swap=False)
    ang_p, along_p = momenta(xp, swap=True)
    assert ang_p == pytest.approx(ang_m, rel=1e-9)
    assert along_p == pytest.approx(along_m, rel=1e-9)
    v = _tip_velocity(system, "leg", "flight", x_plus)
    phi = xp["phi_l"]
    assert abs(v @ np.array([math.cos(phi), math.sin(phi)])) < 1e-9


def _swap(x: np.ndarray, names) -> np.ndarray:
    """The relabelling of the touchdown reset (without the impact)."""
    d = dict(zip(names, x, strict=True))
    out = dict(d)
    out.update(phi_b=d["phi_b"] + math.pi, phi_l=d["phi_a"], phi_a=d["phi_l"] + 2 * math.pi)
    out.update(phid_l=d["phid_a"], phid_a=d["phid_l"], s_l=d["s_a"], s_a=d["s_l"])
    return np.array([out[n] for n in names])


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.floats(-3, 3, allow_nan=False), min_size=5, max_size=5),
    st.lists(st.floats(-10, 10, allow_nan=False), min_size=5, max_size=5),
)
def test_flight_is_equivariant_under_the_swap(q, qd):
    """Leg and arm are interchangeable: with the controls off, the flight flow commutes
    with the relabelling, f(R x) = R f(x) (lengths at rest, so both limbs relax alike)."""
    system = robots.get("flipflop")
    names = system.state_names
    x = system.state_vector(
        dict(zip(("x_b", "y_b", "phi_b", "phi_l", "phi_a"), q, strict=True))
        | dict(zip(("xd_b", "yd_b", "phid_b", "phid_l", "phid_a"), qd, strict=True))
        | {"s_l": 0.5, "s_a": 0.5}
    )
    f = system.flow_function("flight")
    p, u = system.parameter_vector(), system.input_vector()
    fx = np.array(f(0.0, x, p, u)).ravel()
    f_swapped = np.array(f(0.0, _swap(x, names), p, u)).ravel()
    # R is affine: its linear part maps velocities
    expected = _swap(fx, names) - _swap(np.zeros_like(fx), names)
    assert np.allclose(f_swapped, expected, atol=1e-9)

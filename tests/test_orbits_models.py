"""The zoo models added with the orbits layer (rigid_slip: spec B3, lls: B4, bipedal_slip:
B1) and the swing-leg retraction controller: derivations, invariants, symmetry. The
generic zoo checks on their SCENARIOS run in tests/test_sim_zoo.py."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from eigengait.orbits import PoincareMap, find_fixed_point, swing_leg_retraction
from eigengait.robots import bipedal_slip, lls, rigid_slip, slip
from eigengait.sim import simulate
from helpers import assert_close_scaled


# -- rigid-body SLIP ----------------------------------------------------------------------------
def test_rigid_slip_touchdown_and_symmetric_stance():
    s = rigid_slip.build()
    fp = rigid_slip.NOMINAL_TOUCHDOWN
    p = s.parameter_vector()
    stride = simulate(
        s, {**fp, "theta": 0.002}, mode="stance", until="touchdown", t_max=1.0, dense=False
    )
    eta = float(s.output_function("leg_length", "stance")(0, stride.final_state, p, []))
    assert eta == pytest.approx(0.015, abs=1e-14)  # the foot is placed at rest length
    traj = simulate(s, fp, mode="stance", until="liftoff", t_max=1.0, dense=False)
    xl = traj.final_state
    beta_lo = float(s.output_function("beta_lo", "stance")(0, xl, p, []))
    assert beta_lo == pytest.approx(1.2, abs=1e-8)  # symmetric stance of the periodic gait


def test_rigid_slip_without_offset_has_no_pitch_torque():
    s = rigid_slip.build()
    init = {**rigid_slip.NOMINAL_TOUCHDOWN, "y": 0.015 * np.sin(1.2), "thetad": 0.3}
    traj = simulate(s, init, params={"d": 0.0}, mode="stance", t_final=0.2, dense=False)
    assert traj.final_state[5] == pytest.approx(0.3, abs=1e-12)


def test_rigid_slip_law_sets_the_next_touchdown_angle():
    s = rigid_slip.build()
    init = {**rigid_slip.NOMINAL_TOUCHDOWN, "theta": 0.002}
    c, c2 = 0.3, 0.2
    traj = simulate(
        s, init, params={"c": c, "c2": c2}, mode="stance", until="liftoff", t_max=1.0, dense=False
    )
    pre = traj.x[-2]  # the pre-event sample closes the stance segment
    p = s.parameter_vector({"c": c, "c2": c2})
    beta_lo = float(s.output_function("beta_lo", "stance")(0, pre, p, []))
    expected = beta_lo + c * (1.2 - beta_lo) + c2 * (pre[2] - init["theta_lo"])
    assert traj.final_state[7] == pytest.approx(expected, abs=1e-12)
    assert traj.final_state[8] == pytest.approx(pre[2], abs=1e-15)


# -- lateral leg spring -------------------------------------------------------------------------
def test_lls_flow_equals_hamiltons_equations_in_polar_coordinates():
    """Spec B4: H = p_zeta^2/2m + p_psi^2/(2 m zeta^2) + p_theta^2/2I + k (eta - l0)^2/2 in
    the polar coordinates of the centre of mass about the foot. Hamilton's equations of
    this H, derived symbolically, map to the model's Cartesian flow (left step, moving
    COP), at random states to 1e-10."""
    s = lls.build()
    zeta, psi, th = ca.SX.sym("zeta"), ca.SX.sym("psi"), ca.SX.sym("theta")
    pz, pp, pt = ca.SX.sym("p_zeta"), ca.SX.sym("p_psi"), ca.SX.sym("p_theta")
    fx, fy = ca.SX.sym("fx"), ca.SX.sym("fy")
    P = s.p
    m, inertia, k, l0 = (P[s.parameter_names.index(n)] for n in ("m", "I", "k", "l0"))
    b1, c1, b2, c2 = (P[s.parameter_names.index(n)] for n in ("b1", "c1", "b2", "c2"))
    x, y = fx + zeta * ca.cos(psi), fy + zeta * ca.sin(psi)
    e1 = ca.vertcat(-ca.sin(th), ca.cos(th))
    e2 = ca.vertcat(-ca.cos(th), -ca.sin(th))
    r = ca.vertcat(x - fx, y - fy)
    phi = ca.atan2(ca.dot(r, e1), -ca.dot(r, e2))
    # the chapter's eq. (1): d1 lateral (body x, away from the stance foot), d2 fore-aft
    cop = ca.vertcat(x, y) + (b2 + c2 * phi) * e1 - (b1 + c1 * phi) * e2
    eta = ca.norm_2(cop - ca.vertcat(fx, fy))
    H = (
        pz**2 / (2 * m)
        + pp**2 / (2 * m * zeta**2)
        + pt**2 / (2 * inertia)
        + k * (eta - l0) ** 2 / 2
    )
    q, mom = ca.vertcat(zeta, psi, th), ca.vertcat(pz, pp, pt)
    qd, md = ca.gradient(H, mom), -ca.gradient(H, q)
    # Cartesian velocity and accelerations implied by the polar motion
    xy = ca.vertcat(x, y)
    vel = ca.jacobian(xy, q) @ qd
    acc = ca.jacobian(vel, q) @ qd + ca.jacobian(vel, mom) @ md
    polar = ca.Function(
        "polar",
        [q, mom, fx, fy, P],
        [ca.vertcat(xy, th, vel, qd[2]), ca.vertcat(vel, qd[2], acc, md[2] / inertia)],
    )
    flow = s.flow_function("left")
    rng = np.random.default_rng(3)
    p = s.parameter_vector({"b1": 0.001, "c1": -0.002, "b2": 0.0005, "c2": 0.001})
    for _ in range(5):
        qv = [0.008 + 0.002 * rng.random(), -0.3 + 0.6 * rng.random(), 0.2 * rng.standard_normal()]
        mv = [
            0.0025 * 0.2 * rng.standard_normal(),
            0.0025 * 0.008 * 0.2 * rng.standard_normal(),
            2.04e-7 * rng.standard_normal(),
        ]
        f0 = rng.standard_normal(2) * 0.01
        state, expected = (np.array(v, dtype=float).ravel() for v in polar(qv, mv, f0[0], f0[1], p))
        xfull = np.concatenate([state, f0])
        got = np.array(flow(0, xfull, p, []), dtype=float).ravel()[:6]
        assert_close_scaled(got, expected, 1e-10, "Cartesian flow vs polar Hamilton")


def test_lls_right_step_is_the_mirror_of_the_left_step():
    """The reflection x -> -x (theta, vx, thetad flip) maps a left step onto a right step."""
    s = lls.build()
    init = {**lls.NOMINAL_TOUCHDOWN, "thetad": 0.4}
    p = {"b2": 0.001, "c2": -0.002}
    left = simulate(
        s, init, params=p, mode="left", until="right_touchdown", t_max=1.0, dense=False
    ).final_state
    M = np.diag([-1.0, 1, -1, -1, 1, -1, -1, 1])
    right = simulate(
        s,
        M @ s.state_vector(init),
        params=p,
        mode="right",
        until="left_touchdown",
        t_max=1.0,
        dense=False,
    ).final_state
    assert_close_scaled(right, M @ left, 1e-10, "mirrored step")


# -- bipedal spring-mass walking ----------------------------------------------------------------
def test_bipedal_slip_gait_is_symmetric_and_stable():
    pm = PoincareMap(bipedal_slip.build(), "apex", guess=bipedal_slip.NOMINAL_APEX, t_max=3.0)
    fp = find_fixed_point(pm, fix={"energy": bipedal_slip.NOMINAL_ENERGY})
    assert_close_scaled(fp.z, [0.985761645, 1.19944730, 0.0], 1e-8, "nominal apex")
    assert fp.events == ("touchdown", "liftoff", "apex")
    from eigengait.orbits import floquet_multipliers

    fl = floquet_multipliers(pm, fp)
    assert fl.stable and fl.nontrivial.size == 2
    assert np.abs(fl.nontrivial).max() == pytest.approx(0.963, abs=2e-3)
    # the same energy at 69 deg: a complex pair just outside the unit circle
    fp69 = find_fixed_point(
        pm, fp, params={"alpha0": np.radians(69)}, fix={"energy": bipedal_slip.NOMINAL_ENERGY}
    )
    fl69 = floquet_multipliers(pm, fp69)
    assert fl69.instability == "neimark_sacker"
    assert fl69.spectral_radius == pytest.approx(1.016, abs=2e-3)


def test_bipedal_slip_too_fast_becomes_running():
    """Too much energy: the stance leg regains its rest length in single support and the
    walking model ends with the terminal 'takeoff' event."""
    s = bipedal_slip.build()
    traj = simulate(s, {"y": 0.99, "vx": 2.5, "vy": 0.0}, mode="single", t_final=3.0, dense=False)
    assert traj.status == "terminated" and traj.events[-1].name == "takeoff"


# -- swing-leg retraction --------------------------------------------------------------------------
def test_swing_leg_retraction_controller():
    base = slip.build()
    s = swing_leg_retraction(base)
    assert s.state_names[-1] == "t_apex" and s.parameter_names[-1] == "omega_r"
    guess = {"y": 1.0, "vx": 5.0, "vy": 0.0}
    pm0 = PoincareMap(base, "apex", guess=guess)
    pm = PoincareMap(s, "apex", guess=guess)
    assert pm.coordinates == ("y", "vx") and pm.fixed_values["t_apex"] == 0.0
    # omega_r = 0 is the plain SLIP
    assert_close_scaled(pm([1.0, 5.0]), pm0([1.0, 5.0]), 1e-9, "no retraction")
    # with retraction the leg lands at alpha0 + omega_r t_apex
    om = 1.0
    traj = simulate(s, guess, params={"omega_r": om}, until="touchdown", t_max=2.0, dense=False)
    t_td = traj.events[-1].time
    x = traj.final_state
    alpha = base.parameter_vector()[base.parameter_names.index("alpha0")] + om * t_td
    assert x[4] - x[0] == pytest.approx(np.cos(alpha), abs=1e-12)  # foot placement
    assert x[1] == pytest.approx(np.sin(alpha), abs=1e-12)  # touchdown height
    # retraction stabilises a flatter angle of attack (Seyfarth et al. 2003)
    from eigengait.orbits import floquet_multipliers

    E0 = 80.0 * (0.5 * 25 + 9.81)
    fp = find_fixed_point(pm, params={"alpha0": np.radians(66), "omega_r": 0.5}, fix={"energy": E0})
    assert floquet_multipliers(pm, fp).stable
    with pytest.raises(Exception, match="unknown parameter"):
        swing_leg_retraction(base, angle="beta")

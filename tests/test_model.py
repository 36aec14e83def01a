"""Model layer: multibody mass matrix and bias against closed forms, contacts, elements."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eigengait.model import (
    PlanarMultibody,
    compliant_ground_force,
    constrained_dynamics,
    constraint_velocity_term,
    impact_map,
    polynomial_spring,
    stiffness_matrix,
)

angles = st.floats(-3.0, 3.0)
positive = st.floats(0.1, 3.0)


def _double_pendulum():
    q, qd = ca.SX.sym("q", 2), ca.SX.sym("qd", 2)
    m1, m2, l1, l2, I1, I2 = (ca.SX.sym(n) for n in ("m1", "m2", "l1", "l2", "I1", "I2"))
    tree = PlanarMultibody(q, qd, gravity=9.81)
    a = tree.world.revolute(q[0])
    tree.add_body("upper", a, mass=m1, com=(l1 / 2, 0), inertia=I1)
    b = a.translate((l1, 0)).revolute(q[1])
    tree.add_body("lower", b, mass=m2, com=(l2 / 2, 0), inertia=I2)
    tree.add_point("tip", b, (l2, 0))
    par = ca.vertcat(m1, m2, l1, l2, I1, I2)
    return tree, q, qd, par


@settings(max_examples=25, deadline=None)
@given(q1=angles, q2=angles, m1=positive, m2=positive, l1=positive, l2=positive)
def test_double_pendulum_mass_matrix_matches_closed_form(q1, q2, m1, m2, l1, l2):
    tree, q, _, par = _double_pendulum()
    I1, I2 = m1 * l1**2 / 12, m2 * l2**2 / 12
    M = ca.Function("M", [q, par], [tree.mass_matrix()])([q1, q2], [m1, m2, l1, l2, I1, I2])
    c2 = np.cos(q2)
    m11 = I1 + I2 + m1 * l1**2 / 4 + m2 * (l1**2 + l2**2 / 4 + l1 * l2 * c2)
    m12 = I2 + m2 * (l2**2 / 4 + l1 * l2 * c2 / 2)
    m22 = I2 + m2 * l2**2 / 4
    np.testing.assert_allclose(np.array(M), [[m11, m12], [m12, m22]], rtol=1e-12, atol=1e-12)


@settings(max_examples=15, deadline=None)
@given(q1=angles, q2=angles, v1=angles, v2=angles)
def test_bias_is_consistent_with_energy_balance(q1, q2, v1, v2):
    """Without forces, dE/dt = qd^T (M qdd + Md qd / 2 + dV/dq) = 0 along the flow."""
    tree, q, qd, par = _double_pendulum()
    M = tree.mass_matrix()
    qdd = -ca.solve(M, tree.bias())
    E = tree.kinetic_energy() + tree.gravity_potential()
    dE = ca.jtimes(E, ca.vertcat(q, qd), ca.vertcat(qd, qdd))
    f = ca.Function("dE", [q, qd, par], [dE])
    val = float(f([q1, q2], [v1, v2], [1.0, 0.7, 0.5, 0.4, 0.02, 0.01]))
    assert abs(val) < 1e-10


def test_point_jacobian_matches_finite_differences():
    tree, q, _, par = _double_pendulum()
    pos = ca.Function("p", [q, par], [tree.position("tip")])
    jac = ca.Function("J", [q, par], [tree.jacobian("tip")])
    p = [1.0, 1.0, 0.5, 0.4, 0.0, 0.0]
    q0 = np.array([0.3, -0.7])
    h = 1e-6
    fd = np.column_stack(
        [
            (np.array(pos(q0 + h * e, p)) - np.array(pos(q0 - h * e, p))).ravel() / (2 * h)
            for e in np.eye(2)
        ]
    )
    np.testing.assert_allclose(np.array(jac(q0, p)), fd, rtol=1e-8, atol=1e-9)


def test_constrained_point_mass_carries_its_weight():
    q, qd = ca.SX.sym("q", 2), ca.SX.sym("qd", 2)
    M = ca.SX.eye(2) * 3.0
    h = ca.vertcat(0, 3.0 * 9.81)
    J = ca.jacobian(q, q)
    qdd, lam = constrained_dynamics(M, h, ca.SX.zeros(2), J, constraint_velocity_term(J, q, qd))
    f = ca.Function("f", [q, qd], [qdd, lam])
    acc, force = (np.array(v).ravel() for v in f([0.2, 0.0], [0.0, 0.0]))
    np.testing.assert_allclose(acc, 0, atol=1e-14)
    np.testing.assert_allclose(force, [0, 3.0 * 9.81], rtol=1e-14)


def test_plastic_impact_removes_the_constrained_velocity_and_conserves_the_rest():
    tree, q, qd, par = _double_pendulum()
    M, J = tree.mass_matrix(), tree.jacobian("tip")[1, :]
    qd_plus = impact_map(M, J, qd)
    f = ca.Function("f", [q, qd, par], [qd_plus, J @ qd_plus, J @ qd])
    p = [1.0, 0.7, 0.5, 0.4, 0.02, 0.01]
    v_plus, tip_after, tip_before = f([0.4, 0.9], [1.0, -2.0], p)
    assert abs(float(tip_after)) < 1e-12 and abs(float(tip_before)) > 0.1
    # kinetic energy never increases in a plastic impact
    T = ca.Function("T", [q, qd, par], [tree.kinetic_energy()])
    assert float(T([0.4, 0.9], v_plus, p)) < float(T([0.4, 0.9], [1.0, -2.0], p))


def test_compliant_ground_never_pulls_and_is_zero_above_ground():
    z, xd, zd = ca.SX.sym("z"), ca.SX.sym("xd"), ca.SX.sym("zd")
    F = ca.Function("F", [z, xd, zd], [compliant_ground_force(z, xd, zd, k=1e6, d=2e3, mu=1)])
    assert np.allclose(np.array(F(0.01, 1.0, -1.0)), 0)
    fx, fz = np.array(F(-0.001, 0.5, 2.0)).ravel()  # leaving fast: damper would pull
    assert fz == 0
    fx, fz = np.array(F(-0.001, 0.5, -0.1)).ravel()
    assert fz == pytest.approx(1e6 * 0.001 + 2e3 * 0.1)
    assert fx == pytest.approx(-fz, rel=1e-6)


def test_polynomial_spring_force_and_stiffness():
    qq = ca.SX.sym("q")
    U = polynomial_spring((1.75, 0.5), qq)
    force = ca.Function("f", [qq], [ca.gradient(U, qq)])
    K = ca.Function("K", [qq], [stiffness_matrix(U, qq)])
    assert float(force(0.4)) == pytest.approx(1.75 * 0.4 + 0.5 * 0.4**3)
    assert float(K(0.4)) == pytest.approx(1.75 + 3 * 0.5 * 0.4**2)


def test_series_elastic_actuator_with_motor_inertia_and_pd_loop_settles_at_the_setpoint():
    """Modal matching paper, section III-B: a link driven through a spring by a motor of
    inertia B under a PD loop settles where link and motor both sit at the set point."""
    from eigengait.model import HybridSystemBuilder, motor_pd_dynamics, series_elastic_potential
    from eigengait.sim import simulate

    b = HybridSystemBuilder("sea_link")
    q, th, qd, thd = b.states("q theta qd thetad")
    k = b.parameter("k", 2.0)
    theta_des = b.input("theta_des", 0.4)
    U = series_elastic_potential(k, th, q)
    tau_s = ca.gradient(U, th)  # spring torque on the motor, k (theta - q)
    link_acc = -ca.gradient(U, q) / 0.01 - 0.05 * qd
    b.mode(
        "run",
        flow=[qd, thd, link_acc, motor_pd_dynamics(0.02, 5.0, 0.5, th, thd, theta_des, tau_s)],
    )
    sea = b.build()
    traj = simulate(sea, t_final=20.0)
    np.testing.assert_allclose(traj.final_state[:2], [0.4, 0.4], atol=1e-6)
    np.testing.assert_allclose(traj.final_state[2:], 0.0, atol=1e-6)

"""The jumping leg of Stratmann et al. (2017), section III-A1: mechanics, equilibria,
energy, and the event structure of drops on rigid and compliant ground.

Independent references: the hand-derived 4x4 mass matrix of the floating-base leg, the
stance inertia eq. (9) and eigenvalues eq. (13) of the eigenmodes paper (Lakatos et al.
2017) for the same pulley/belt kinematics, free fall ``t = sqrt(2 h / g)``, the static
sinking ``m g / k_g`` of the compliant ground and the switching work eq. (6).
"""

from __future__ import annotations

import itertools
import math

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq, root

from eigengait import robots
from eigengait.errors import ModelError
from eigengait.robots import jumping_leg as jl
from eigengait.sim import SimOptions, simulate

G = 9.81


@pytest.fixture(scope="module")
def rigid():
    return jl.build(ground="rigid")


@pytest.fixture(scope="module")
def compliant():
    return jl.build(ground="compliant")


def _mech_fn(system, name: str, expr) -> ca.Function:
    return ca.Function(name, [system.x, system.p, system.u], [expr])


def _mass_matrix_closed_form(q1, q2, m_t, m_1, m_2, l_1, l_2, I_1, I_2) -> np.ndarray:
    """Hand-derived M of the floating base (x_b1, x_b2) with absolute link angles
    (q1, q2), uniform links with the centre of mass at mid-length."""
    a1, a2 = l_1 / 2, l_2 / 2
    m = m_t + m_1 + m_2
    b1 = m_1 * a1 + m_2 * l_1
    b2 = m_2 * a2
    M = np.zeros((4, 4))
    M[0, 0] = M[1, 1] = m
    M[0, 2], M[1, 2] = -b1 * math.cos(q1), b1 * math.sin(q1)
    M[0, 3], M[1, 3] = -b2 * math.cos(q2), b2 * math.sin(q2)
    M[2, 2] = m_1 * a1**2 + I_1 + m_2 * l_1**2
    M[3, 3] = m_2 * a2**2 + I_2
    M[2, 3] = m_2 * l_1 * a2 * math.cos(q1 - q2)
    return np.triu(M) + np.triu(M, 1).T


# -- model definition ------------------------------------------------------------------
def test_defaults_are_the_published_values(rigid, compliant):
    """Stratmann et al. 2017, sections III-A1 and V-A1; uniform-rod inertias assumed."""
    for system in (rigid, compliant):
        p = system.as_dict("parameter", system.parameter_vector())
        for name, ref in jl.REFERENCE.items():
            if name in p:
                assert p[name] == ref["value"], name
        assert p["I_1"] == pytest.approx(p["m_1"] * p["l_1"] ** 2 / 12, rel=1e-15)
        assert p["I_2"] == pytest.approx(p["m_2"] * p["l_2"] ** 2 / 12, rel=1e-15)
    assert set(compliant.parameter_names) >= {"k_g", "d_g", "mu"}
    # the scenario drops start with the foot 2 cm above the ground (section V-A1)
    for name in ("rigid_drop", "compliant_drop"):
        spec = jl.SCENARIOS[name]
        system = jl.build(**spec["options"])
        x0 = system.state_vector(spec["init"])
        foot_z = float(
            system.output_function("foot_z")(
                0, x0, system.parameter_vector(), system.input_vector(spec["inputs"])
            )
        )
        assert foot_z == pytest.approx(jl.REFERENCE["drop_height"]["value"], abs=1e-15)


def test_build_options_and_registry(rigid, compliant):
    assert rigid.mode_names == ("flight", "stance")
    assert compliant.mode_names == ("compliant",)
    assert rigid.event_names == ("touchdown", "liftoff")
    assert rigid.input_names == compliant.input_names == ("theta1", "theta2")
    needed = {"energy", "z", "foot_x", "foot_z", "F_n", "F_t", "tau1", "tau2"}
    for system in (rigid, compliant):
        for mode in system.mode_names:
            assert needed <= set(system.output_names(mode))
        assert system.mechanics is not None and "mass_matrix" in system.checks
    with pytest.raises(ModelError, match="ground"):
        jl.build(ground="soft")
    info = robots.info("jumping_leg")
    assert info.options == {"ground": ("rigid", "compliant")}
    assert robots.get("jumping_leg", ground="compliant").name == "jumping_leg_compliant"


# -- mass matrix -----------------------------------------------------------------------
def test_mass_matrix_spd_and_equal_to_closed_form(rigid):
    """Random configurations and parameters: M symmetric, positive definite and equal to
    the hand-derived closed form (absolute error 1e-14 on entries of order 0.6)."""
    Mf = _mech_fn(rigid, "M", rigid.mechanics.mass_matrix)
    rng = np.random.default_rng(1)
    names = rigid.parameter_names
    for _ in range(50):
        pars = rigid.as_dict("parameter", rigid.parameter_vector())
        for key in ("m_t", "m_1", "m_2", "l_1", "l_2", "I_1", "I_2"):
            pars[key] *= rng.uniform(0.5, 2.0)
        p = np.array([pars[n] for n in names])
        x = rigid.state_vector(
            {
                "x_b1": rng.uniform(-1, 1),
                "x_b2": rng.uniform(0, 1),
                "q1": rng.uniform(-np.pi, np.pi),
                "q2": rng.uniform(-np.pi, np.pi),
            }
        )
        M = np.array(Mf(x, p, rigid.input_vector()))
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0
        ref = _mass_matrix_closed_form(
            x[2], x[3], *(pars[k] for k in ("m_t", "m_1", "m_2", "l_1", "l_2", "I_1", "I_2"))
        )
        np.testing.assert_allclose(M, ref, rtol=0, atol=1e-14)
        rigid.validate_point(x, p, rigid.input_vector())  # the registered PD check passes


def _stance_inertia(system, q1, q2, params):
    """Inertia of the two stance coordinates (q1, q2) with the foot pinned:
    ``T^T M T`` with ``xd_b = -J_q qd`` (the foot velocity ``xd_b + J_q qd`` is zero)."""
    mech = system.mechanics
    p = system.parameter_vector(params)
    x = system.state_vector({"q1": q1, "q2": q2})
    M = np.array(_mech_fn(system, "M", mech.mass_matrix)(x, p, system.input_vector()))
    J = np.array(_mech_fn(system, "J", mech.point_jacobian("foot"))(x, p, system.input_vector()))
    T = np.vstack([-J[:, 2:], np.eye(2)])
    return T.T @ M @ T


@pytest.mark.parametrize(("q1", "q2"), [(-0.5, 0.5), (0.2, 0.9), (-1.0, 0.1)])
def test_stance_inertia_is_eq9_of_the_eigenmodes_paper(rigid, q1, q2):
    """Lakatos et al. 2017 eq. (9): point masses m_l at the segment centres (I = 0)."""
    m_t, m_l, l = 0.49, 0.05, 0.08
    Mr = _stance_inertia(
        rigid,
        q1,
        q2,
        {"m_t": m_t, "m_1": m_l, "m_2": m_l, "l_1": l, "l_2": l, "I_1": 0.0, "I_2": 0.0},
    )
    c = math.cos(q2 - q1)
    ref = l**2 * np.array(
        [[m_t + m_l / 4, (m_t + m_l / 2) * c], [(m_t + m_l / 2) * c, m_t + 5 * m_l / 4]]
    )
    np.testing.assert_allclose(Mr, ref, rtol=1e-13, atol=1e-17)


@pytest.mark.parametrize("knee", [0.3, 1.0, 2.0])
def test_massless_links_give_eigenvectors_eq12_and_eigenvalues_eq13(rigid, knee):
    """Lakatos et al. 2017 eqs. (12)-(13) with m_l = 0 and k1 = k2 = k: constant
    eigenvectors (1, -1) and (1, 1) (the paper's alpha* = 1.75 pi is (1, -1)) and
    ``lambda = k / (m_t l^2 (1 -+ cos(q2 - q1)))``."""
    params = {"m_1": 0.0, "m_2": 0.0, "I_1": 0.0, "I_2": 0.0}
    q1, q2 = 0.2 - knee / 2, 0.2 + knee / 2
    Mr = _stance_inertia(rigid, q1, q2, params)
    p = rigid.as_dict("parameter", rigid.parameter_vector(params))
    K = np.array(
        _mech_fn(rigid, "K", rigid.mechanics.stiffness_matrix())(
            rigid.state_vector({"q1": q1, "q2": q2}),
            rigid.parameter_vector(params),
            rigid.input_vector(),
        )
    )
    np.testing.assert_allclose(K[2:, 2:], p["k"] * np.eye(2), rtol=1e-15)
    for w, sign in (((1.0, -1.0), -1), ((1.0, 1.0), +1)):
        w = np.array(w)
        lam = (w @ K[2:, 2:] @ w) / (w @ Mr @ w)
        np.testing.assert_allclose(K[2:, 2:] @ w, lam * Mr @ w, rtol=1e-12)  # eigenvector
        ref = p["k"] / (p["m_t"] * p["l_1"] ** 2 * (1 + sign * math.cos(q2 - q1)))
        assert lam == pytest.approx(ref, rel=1e-12)


def test_polar_task_map_is_eq11_of_the_eigenmodes_paper(rigid):
    """Leg angle (q1 + q2) / 2 and length l sqrt(2 (1 + cos(q2 - q1))) for equal links."""
    f = _mech_fn(rigid, "polar", rigid.mechanics.task["polar"])
    for q1, q2 in [(-0.5, 0.5), (0.1, 0.7), (-0.9, -0.2)]:
        val = np.array(
            f(
                rigid.state_vector({"q1": q1, "q2": q2}),
                rigid.parameter_vector(),
                rigid.input_vector(),
            )
        ).ravel()
        np.testing.assert_allclose(
            val, [(q1 + q2) / 2, 0.08 * math.sqrt(2 * (1 + math.cos(q2 - q1)))], rtol=1e-14
        )


# -- equilibria ------------------------------------------------------------------------
def _rigid_equilibrium(system, theta):
    """Static stance equilibrium (q1, q2) with the foot at the origin."""
    p, u = system.parameter_vector(), system.input_vector(theta)
    flow = system.flow_function("stance")

    def state(q):
        return system.state_vector(
            {
                "x_b1": 0.08 * (math.sin(q[0]) + math.sin(q[1])),
                "x_b2": 0.08 * (math.cos(q[0]) + math.cos(q[1])),
                "q1": q[0],
                "q2": q[1],
            }
        )

    def res(q):
        return np.array(flow(0, state(q), p, u)).ravel()[6:8]

    sol = root(res, [theta["theta1"], theta["theta2"]], tol=1e-14)
    return state(sol.x)


def _compliant_equilibrium(system, theta, guess):
    p, u = system.parameter_vector(), system.input_vector(theta)
    flow = system.flow_function("compliant")

    def state(v):
        return system.state_vector({"x_b2": v[0], "q1": v[1], "q2": v[2]})

    def res(v):
        return np.array(flow(0, state(v), p, u)).ravel()[5:8]

    return state(root(res, guess, tol=1e-14).x)


@pytest.mark.parametrize("bend", [0.0, 0.3])
def test_standing_height_rigid_and_compliant(rigid, compliant, bend):
    """Standing under gravity: the compliant ground sinks by m g / k_g (5.76e-6 m) and
    the joint angles are the same; the ground carries the weight, no tangential force.
    bend = 0 is theta = 0, the straight leg of height 2 l."""
    theta = {"theta1": -bend, "theta2": bend}
    xr = _rigid_equilibrium(rigid, theta)
    p, u = rigid.parameter_vector(), rigid.input_vector(theta)
    m = 0.49 + 0.059 + 0.038
    assert np.abs(np.array(rigid.flow_function("stance")(0, xr, p, u))).max() < 1e-12
    assert float(rigid.output_function("F_n", "stance")(0, xr, p, u)) == pytest.approx(
        m * G, rel=1e-12
    )
    assert abs(float(rigid.output_function("F_t", "stance")(0, xr, p, u))) < 1e-12
    if bend == 0.0:
        assert xr[1] == pytest.approx(0.16, abs=1e-15) and np.abs(xr[2:4]).max() < 1e-15
    else:  # gravity bends the knee beyond the spring rest position
        assert xr[3] - xr[2] > 2 * bend
    xc = _compliant_equilibrium(compliant, theta, [xr[1] - 1e-5, xr[2], xr[3]])
    pc, uc = compliant.parameter_vector(), compliant.input_vector(theta)
    assert np.abs(np.array(compliant.flow_function("compliant")(0, xc, pc, uc))).max() < 1e-7
    sink = m * G / 1e6
    assert xr[1] - xc[1] == pytest.approx(sink, rel=1e-6)
    np.testing.assert_allclose(xc[2:4], xr[2:4], rtol=0, atol=1e-9)
    assert float(compliant.output_function("F_n")(0, xc, pc, uc)) == pytest.approx(m * G, rel=1e-9)


# -- energy ----------------------------------------------------------------------------
def test_energy_conserved_in_flight_without_damping(rigid):
    """c = 0, gravity on, the leg swinging while the robot falls: |E - E0| < 1e-10 J
    (leg oscillation energy about 0.1 J, total about 20 J)."""
    init = {"x_b2": 3.0, "q1": 0.4, "q2": -0.3, "q1d": -3.0, "q2d": 5.0, "x_b1d": 0.2}
    traj = simulate(
        rigid,
        init,
        params={"c": 0.0},
        inputs={"theta1": 0.1, "theta2": 0.2},
        mode="flight",
        t_final=0.6,
        options=SimOptions(rtol=1e-12, atol=1e-12),
    )
    assert not traj.events
    energy = traj.output("energy")
    assert np.abs(energy - energy[0]).max() < 1e-10
    # with the paper's damping the energy decreases monotonically
    traj = simulate(rigid, init, inputs={"theta1": 0.1, "theta2": 0.2}, mode="flight", t_final=0.6)
    assert np.all(np.diff(traj.output("energy")) < 1e-12)


def test_energy_conserved_on_lossless_compliant_ground(compliant):
    """c = d_g = mu = 0: a bounce on the compliant ground conserves kinetic + gravity +
    SEA + ground spring energy (rosenbrock, rtol 1e-10: |dE| < 1e-7 J of 0.86 J)."""
    spec = jl.SCENARIOS["compliant_drop"]
    traj = simulate(
        compliant,
        spec["init"],
        params={"c": 0.0, "d_g": 0.0, "mu": 0.0},
        inputs=spec["inputs"],
        t_final=0.09,
        options=SimOptions(method="rosenbrock", rtol=1e-10, atol=1e-12),
    )
    # the foot bounces off the lossless ground many times (it is light); the contacts
    # have slowed the fall of the trunk: free fall would give x_b2d = -g t
    assert traj.final_state[5] > -G * 0.09 + 0.1
    energy = traj.output("energy")
    assert np.abs(energy - energy[0]).max() < 1e-7


# -- rigid ground: event structure -----------------------------------------------------
def test_rigid_drop_event_structure(rigid):
    """SCENARIOS['rigid_drop'] (c = 0): touchdown near sqrt(2 h / g), then alternating
    liftoff / touchdown; plastic impacts remove energy, liftoffs do not, energy is
    constant within every phase; the foot is at rest at x_foot during stance and F_n
    reaches zero at liftoff."""
    spec = jl.SCENARIOS["rigid_drop"]
    traj = simulate(
        rigid,
        spec["init"],
        params=spec["params"],
        inputs=spec["inputs"],
        mode="flight",
        t_final=spec["t_final"],
        options=SimOptions(rtol=1e-11, atol=1e-11, dense_dt=2e-3),
    )
    names = [e.name for e in traj.events]
    assert names == ["touchdown", "liftoff", "touchdown", "liftoff"]
    # the swinging leg shifts the touchdown slightly from the free fall time
    assert traj.events[0].time == pytest.approx(math.sqrt(2 * 0.02 / G), abs=1e-4)
    assert np.all(np.diff(traj.event_times()) > 0.05)  # no chattering
    energy, mode = traj.output("energy"), np.array(traj.mode)
    t = traj.t
    cuts = [0, *[int(np.flatnonzero(t == e.time)[0]) + 1 for e in traj.events], len(t)]
    levels = []
    for a, b in itertools.pairwise(cuts):  # one phase between events
        phase = energy[a:b]
        assert np.ptp(phase) < 1e-8
        levels.append(phase[0])
    jumps = np.diff(levels)
    assert np.all(jumps[0::2] < -1e-3)  # touchdowns: plastic impact losses
    np.testing.assert_allclose(jumps[1::2], 0.0, atol=1e-8)  # liftoffs: no loss
    stance = mode == "stance"
    fn, ft = traj.output("F_n"), traj.output("F_t")
    assert np.all(fn[stance] > -1e-6) and fn[stance].max() > 10.0
    # the documented dip of the released foot (no-slip liftoff with F_t != 0) stays small
    assert traj.output("foot_z")[~stance].min() > -5e-4
    assert np.abs(traj.output("slip")[stance]).max() < 1e-9
    np.testing.assert_allclose(traj.output("foot_z")[stance], -1e-9, atol=1e-11)
    for e in traj.events:
        i = int(np.flatnonzero(t == e.time)[0])  # pre-event sample, then post-event
        xpre, xpost = traj.x[i], traj.x[i + 1]
        if e.name == "liftoff":
            assert fn[i] == pytest.approx(0.0, abs=1e-8)
            np.testing.assert_array_equal(xpre, xpost)
        else:
            foot_v = _foot_velocity(rigid, xpost, traj.params)
            np.testing.assert_allclose(foot_v, 0.0, atol=1e-13)
            assert xpost[-1] == pytest.approx(traj.output("foot_x")[i], abs=1e-15)
    assert np.all(np.isfinite(ft))


def _foot_velocity(system, x, p):
    mech = system.mechanics
    J = np.array(_mech_fn(system, "J", mech.point_jacobian("foot"))(x, p, system.input_vector()))
    return J @ x[4:8]


def test_drop_with_damping_settles_and_a_motor_push_lifts_off(rigid):
    """With the paper's damping c the 2 cm drop only touches down and settles at the
    static equilibrium (F_n -> m g). Switching the motors at the lowest trunk point from
    the bent to the straight leg (a bang-bang switch, section III-B) injects the work of
    eq. (6), sum (tau_1^2 - tau_0^2) / (2 k), and the leg lifts off and lands again."""
    drop = jl._DROP  # the paper's drop (section V-A1): foot 2 cm up, joints at rest
    theta_a, theta_b = jl._THETA, {"theta1": 0.0, "theta2": 0.0}
    settle = simulate(rigid, drop, inputs=theta_a, t_final=5.0, dense=False)
    assert [e.name for e in settle.events] == ["touchdown"]
    xr = _rigid_equilibrium(rigid, theta_a)
    np.testing.assert_allclose(settle.final_state[1:4], xr[1:4], atol=1e-6)
    assert np.abs(settle.final_state[4:8]).max() < 1e-6
    fn = float(
        rigid.output_function("F_n", "stance")(0, settle.final_state, settle.params, settle.inputs)
    )
    assert fn == pytest.approx((0.49 + 0.059 + 0.038) * G, rel=1e-6)

    td = simulate(rigid, drop, inputs=theta_a, until="touchdown")
    x_td = td.final_state
    # from rest the leg stays at its spring rest in free fall: t = sqrt(2 h / g)
    assert td.t_final == pytest.approx(math.sqrt(2 * 0.02 / G), rel=1e-10)

    def trunk_velocity(T):
        return simulate(
            rigid, x_td, inputs=theta_a, mode="stance", t_final=T, dense=False
        ).final_state[5]

    T = brentq(trunk_velocity, 0.02, 0.2, xtol=1e-12)
    low = simulate(rigid, x_td, inputs=theta_a, mode="stance", t_final=T, dense=False)
    assert not low.events
    x_low = low.final_state
    p = low.params
    energy = rigid.output_function("energy", "stance")
    e_before = float(energy(0, x_low, p, rigid.input_vector(theta_a)))
    e_after = float(energy(0, x_low, p, rigid.input_vector(theta_b)))
    tau0 = [
        float(rigid.output_function(n)(0, x_low, p, rigid.input_vector(theta_a)))
        for n in ("tau1", "tau2")
    ]
    tau1 = [
        float(rigid.output_function(n)(0, x_low, p, rigid.input_vector(theta_b)))
        for n in ("tau1", "tau2")
    ]
    work = sum(b**2 - a**2 for a, b in zip(tau0, tau1, strict=True)) / (2 * 1.46)
    assert e_after - e_before == pytest.approx(work, rel=1e-12)
    assert work > 0.05
    push = simulate(rigid, x_low, inputs=theta_b, mode="stance", t_final=0.4)
    assert [e.name for e in push.events] == ["liftoff", "touchdown"]
    assert push.events[1].time - push.events[0].time > 0.1  # a real flight phase
    z = push.output("z")
    assert z.max() > 2 * 0.08 + 0.03  # trunk above the straight standing height + 3 cm


# -- compliant ground --------------------------------------------------------------------
def test_compliant_drop_follows_the_rigid_drop(rigid, compliant):
    """The 2 cm drop on the stiff compliant ground (rosenbrock): the same flight, contact
    force rising at the rigid touchdown time, then a stance close to the rigid stance
    (trunk height within 1e-4 m, joint angles within 3e-3 rad over 40 ms), the foot
    sinking by micrometres and hardly sliding."""
    spec = jl.SCENARIOS["compliant_drop"]
    opts = SimOptions(method="rosenbrock", rtol=1e-9, atol=1e-11, dense_dt=1e-4)
    tc = simulate(
        compliant,
        spec["init"],
        params=spec["params"],
        inputs=spec["inputs"],
        t_final=0.105,
        options=opts,
    )
    tr = simulate(
        rigid, spec["init"], inputs=spec["inputs"], t_final=0.105, options=SimOptions(dense_dt=1e-4)
    )
    t_td = tr.events[0].time
    fn = tc.output("F_n")
    first = tc.t[np.flatnonzero(fn > 0)[0]]
    assert t_td <= first < t_td + 2e-4
    assert fn.max() > 10.0 and fn.min() >= 0.0
    grid = np.linspace(t_td + 0.001, 0.104, 30)
    for k in (1, 2, 3):
        a = np.interp(grid, tc.t, tc.x[:, k])
        b = np.interp(grid, tr.t, tr.x[:, k])
        assert np.abs(a - b).max() < (1e-4 if k == 1 else 3e-3)
    foot_z = tc.output("foot_z")[tc.t > t_td + 0.005]
    assert foot_z.min() > -3e-5 and foot_z.max() < 0
    foot_x = tc.output("foot_x")[tc.t > t_td + 0.005]
    assert np.ptp(foot_x) < 1e-5

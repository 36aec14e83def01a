"""Reduced-order sagittal quadruped (Calzolari et al. 2023, sections II-III, Table I):
equilibrium, eqs. 5, 8, 10-12, linear modes, hybrid phases of Fig. 2."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from eigengait import robots
from eigengait.errors import ModelError
from eigengait.robots import pslip_quadruped as pq
from eigengait.sim import SimOptions, simulate, simulate_reference

M_, I_B, K_ALPHA, K_R, A, R0, G = 4.3, 0.1, 10.0, 650.0, 0.165, 0.21, 9.81
Z_EQ = R0 - M_ * G / (2 * K_R)  # vertical force balance of eq. 7 at x = phi = 0
OPTS = SimOptions(rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def system():
    return pq.build()


def _out(system, name, mode, x):
    return float(
        system.output_function(name, mode)(0.0, x, system.parameter_vector(), system.input_vector())
    )


def _random_states(system, n, seed=0):
    """Double-support states near the equilibrium with arbitrary anchors and pitch."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append(
            system.state_vector(
                {
                    "x": rng.uniform(-0.05, 0.05),
                    "z": Z_EQ + rng.uniform(-0.03, 0.03),
                    "phi": rng.uniform(-0.3, 0.3),
                    "xd": rng.uniform(-1, 1),
                    "zd": rng.uniform(-1, 1),
                    "phid": rng.uniform(-2, 2),
                    "x_foot_h": -A + rng.uniform(-0.03, 0.03),
                    "x_foot_f": A + rng.uniform(-0.03, 0.03),
                }
            )
        )
    return out


def _accel(system, mode, x):
    f = system.flow_function(mode)(0.0, x, system.parameter_vector(), system.input_vector())
    return np.array(f, dtype=float).ravel()[3:6]


# -- equilibrium (section V-C) --------------------------------------------------------
def test_equilibrium_reproduces_published_height():
    eq = pq.equilibrium()
    ref = pq.REFERENCE["equilibrium_height"]
    assert abs(eq["z"] - 0.17755) <= 1e-5  # brief; paper prints 17.76 cm
    assert abs(eq["z"] - ref["value"]) <= ref["tolerance"]
    assert eq["z"] == pytest.approx(Z_EQ, abs=1e-12)
    assert abs(eq["x"]) <= 1e-12 and abs(eq["phi"]) <= 1e-12
    # each leg carries half the weight
    assert eq["F_z_h"] == pytest.approx(M_ * G / 2, rel=1e-10)
    assert eq["F_z_f"] == pytest.approx(M_ * G / 2, rel=1e-10)


def test_equilibrium_follows_parameters_and_is_a_rest_point(system):
    eq = pq.equilibrium(m=5.0, k_r=800.0)
    assert eq["z"] == pytest.approx(R0 - 5.0 * G / 1600.0, abs=1e-12)
    # the default state is the equilibrium and the double-support flow vanishes there
    x0 = system.state_vector()
    assert x0[system.state_names.index("z")] == pytest.approx(pq.equilibrium()["z"], abs=1e-12)
    assert np.abs(_accel(system, "double", x0)).max() <= 1e-12
    traj = simulate(system, mode="double", t_final=1.0, options=OPTS)
    assert np.abs(traj.final_state - x0).max() <= 1e-10


def test_bad_names_and_options_raise():
    with pytest.raises(ModelError, match="mass"):
        pq.equilibrium(mass=1.0)
    with pytest.raises(ModelError, match="liftoff"):
        pq.build(liftoff="spring")
    assert robots.info("pslip_quadruped").citation == pq.CITATION


# -- kinematics and forces (eqs. 5, 8, 10, 11) -----------------------------------------
def test_polar_coordinates_match_eq5(system):
    p_task = ca.Function("p", [system.x, system.p], [system.mechanics.task["p"]])
    for x in _random_states(system, 5):
        x[6], x[7] = -A, A  # eq. 5 places the feet at -a and +a
        xx, z, phi = x[:3]
        sxh, szh = xx + A * (1 - np.cos(phi)), z - A * np.sin(phi)
        sxf, szf = xx - A * (1 - np.cos(phi)), z + A * np.sin(phi)
        expected = [
            -np.arctan(sxh / szh),
            np.hypot(sxh, szh),
            -np.arctan(sxf / szf),
            np.hypot(sxf, szf),
        ]
        got = [_out(system, n, "double", x) for n in ("alpha_h", "r_h", "alpha_f", "r_f")]
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14)
        p_num = np.array(p_task(x, system.parameter_vector())).ravel()
        np.testing.assert_allclose(p_num, expected, rtol=0, atol=1e-14)
        U = 0.5 * K_ALPHA * (expected[0] ** 2 + expected[2] ** 2) + 0.5 * K_R * (
            (expected[1] - R0) ** 2 + (expected[3] - R0) ** 2
        )  # eq. 10
        assert _out(system, "U_k", "double", x) == pytest.approx(U, rel=1e-13)


def test_pitch_torque_matches_eq11(system):
    """Eq. 11 as printed equals I_b phidd (the spring torque on the trunk, -dU_k/dphi)."""
    for x in _random_states(system, 6, seed=1):
        o = {
            n: _out(system, n, "double", x)
            for n in ("alpha_h", "r_h", "alpha_f", "r_f", "tau_k_h", "tau_k_f", "f_k_h", "f_k_f")
        }
        phi = x[2]
        tau = A * (
            np.sin(o["alpha_h"] - phi) / o["r_h"] * o["tau_k_h"]
            - np.sin(o["alpha_f"] - phi) / o["r_f"] * o["tau_k_f"]
            - np.cos(o["alpha_h"] - phi) * o["f_k_h"]
            + np.cos(o["alpha_f"] - phi) * o["f_k_f"]
        )
        assert I_B * _accel(system, "double", x)[2] == pytest.approx(tau, rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("mode", ["double", "single_hind", "single_front"])
def test_ground_forces_balance_trunk_momentum(system, mode):
    """Eq. 8: massless legs pass the ground reaction forces to the hips, so their sum is
    m (xdd, zdd + g) and their moment about the CoM is I_b phidd."""
    legs = {"double": "hf", "single_hind": "h", "single_front": "f"}[mode]
    for x in _random_states(system, 4, seed=2):
        acc = _accel(system, mode, x)
        force, moment = np.zeros(2), 0.0
        for j in "hf":
            F = np.array([_out(system, f"F_x_{j}", mode, x), _out(system, f"F_z_{j}", mode, x)])
            if j not in legs:
                assert np.all(F == 0.0)
                continue
            arm = np.array(
                [
                    _out(system, f"hip_{j}_x", mode, x) - x[0],
                    _out(system, f"hip_{j}_z", mode, x) - x[1],
                ]
            )
            force += F
            moment += arm[0] * F[1] - arm[1] * F[0]
        weight = np.array([0.0, M_ * G])
        np.testing.assert_allclose(force, M_ * acc[:2] + weight, rtol=1e-12, atol=1e-10)
        assert moment == pytest.approx(I_B * acc[2], rel=1e-10, abs=1e-10)


# -- linear modes and pitch decoupling (section III) -----------------------------------
def test_linear_modes_at_equilibrium(system):
    mech = system.mechanics
    M = np.array(
        ca.Function("M", [system.x, system.p], [mech.mass_matrix])(
            system.state_vector(), system.parameter_vector()
        )
    )
    K = np.array(
        ca.Function("K", [system.x, system.p], [mech.stiffness_matrix(with_gravity=True)])(
            system.state_vector(), system.parameter_vector()
        )
    )
    np.testing.assert_allclose(M, np.diag([M_, M_, I_B]), atol=0)
    w2, V = np.linalg.eig(np.linalg.solve(M, K))
    order = np.argsort(w2)
    w, V = np.sqrt(w2[order]), V[:, order]
    # swing mode tangent to v = (1, 0, 0) (section III-C); vertical mode (0, 1, 0)
    for k, axis in ((0, 0), (1, 1)):
        v = V[:, k] / np.linalg.norm(V[:, k])
        np.testing.assert_allclose(np.abs(v), np.eye(3)[axis], atol=1e-9)
    assert np.allclose(np.abs(V[:, 0]), pq.REFERENCE["swing_eigenvector"]["value"], atol=1e-9)
    w_x = np.sqrt(2 * (K_ALPHA / Z_EQ**2 + K_R * (1 - R0 / Z_EQ)) / M_)
    assert w[0] == pytest.approx(w_x, rel=1e-10)
    assert w[1] == pytest.approx(np.sqrt(2 * K_R / M_), rel=1e-10)  # vertical modal dynamics
    assert w[2] > 0  # the pitch mode is stable too (upright stable equilibrium)


def test_vertical_mode_is_exactly_harmonic(system):
    """Section III-C: with x = phi = 0 the double-support motion is zdd = -g - 2 k_r (z -
    r0)/m (the paper prints the spring term with the opposite sign)."""
    dz = 0.01
    traj = simulate(system, {"z": Z_EQ + dz}, mode="double", t_final=1.0, options=OPTS)
    w = np.sqrt(2 * K_R / M_)
    np.testing.assert_allclose(traj.state("z"), Z_EQ + dz * np.cos(w * traj.t), atol=1e-9)
    assert np.abs(traj.state("x")).max() == 0.0
    assert np.abs(traj.state("phi")).max() == 0.0


def test_pitch_decoupling_eq12(system):
    """Started with phi = phid = 0 and symmetric feet, double support keeps phi = 0 for
    arbitrary (x, z, xd, zd); moving one anchor breaks the symmetry and pitch appears."""
    init = {"x": 0.03, "z": Z_EQ - 0.005, "xd": 0.2, "zd": -0.1}
    traj = simulate(system, init, mode="double", t_final=3.0, options=OPTS)
    assert not traj.events
    assert np.ptp(traj.state("x")) > 0.05  # it does swing
    assert np.abs(traj.state("phi")).max() <= 1e-12
    assert np.abs(traj.state("phid")).max() <= 1e-12
    skew = simulate(
        system, {**init, "x_foot_f": A + 0.01}, mode="double", t_final=3.0, options=OPTS
    )
    assert np.abs(skew.state("phi")).max() > 1e-3


def test_swing_scenario_conserves_energy_for_ten_periods(system):
    spec = pq.SCENARIOS["swing"]
    traj = simulate(system, spec["init"], mode=spec["mode"], t_final=spec["t_final"], options=OPTS)
    assert not traj.events
    x = traj.state("x")
    assert np.sum(np.diff(np.sign(x)) != 0) >= 19  # about ten periods
    E = traj.output("energy")
    assert np.ptp(E) / abs(E).max() <= 1e-10
    assert traj.output("F_z_h").min() > 0 and traj.output("F_z_f").min() > 0


# -- hybrid phases (Fig. 2) ------------------------------------------------------------
@pytest.mark.parametrize("liftoff", ["force", "length"])
def test_symmetric_drop_hops_in_place(liftoff):
    """Dropped from z = 0.25 m at rest: both feet touch down and lift off together (the
    simultaneous events pass through a single-support phase of ~1e-9 s), the stance is
    the harmonic vertical mode, and the hop returns to the drop height."""
    system = pq.build(liftoff=liftoff)
    traj = simulate(system, {"z": 0.25}, mode="flight", until="apex", t_max=2.0, options=OPTS)
    names = [e.name for e in traj.events]
    assert set(names[:2]) == {"touchdown_h", "touchdown_f"}
    assert set(names[2:4]) == {"liftoff_h", "liftoff_f"}
    assert names[4:] == ["apex"]
    t = traj.event_times()
    assert t[1] - t[0] <= 1e-8 and t[3] - t[2] <= 1e-6
    h = 0.25 - R0
    v0 = np.sqrt(2 * G * h)
    w = np.sqrt(2 * K_R / M_)
    theta = np.arctan2(v0 / w, R0 - Z_EQ)
    assert t[0] == pytest.approx(np.sqrt(2 * h / G), abs=1e-9)
    assert t[2] - t[0] == pytest.approx((2 * np.pi - 2 * theta) / w, abs=1e-8)
    assert traj.final_state_dict()["z"] == pytest.approx(0.25, abs=1e-8)
    assert np.abs(traj.state("phi")).max() <= 1e-12
    assert np.ptp(traj.output("energy")) <= 1e-7
    ref = simulate_reference(system, {"z": 0.25}, mode="flight", until="apex", t_max=2.0)
    np.testing.assert_allclose(np.sort(ref.event_times()), np.sort(t), atol=1e-8)


def test_drop_scenario_phases_resets_and_unilateral_forces(system):
    spec = pq.SCENARIOS["drop"]
    traj = simulate(
        system,
        spec["init"],
        mode=spec["mode"],
        until=spec["until"],
        t_max=spec["t_max"],
        options=OPTS,
    )
    assert [e.name for e in traj.events] == [
        "touchdown_h",
        "touchdown_f",
        "liftoff_h",
        "liftoff_f",
        "apex",
    ]
    assert [e.target for e in traj.events] == [
        "single_hind",
        "double",
        "single_front",
        "flight",
        "flight",
    ]
    assert len(traj.events) >= spec["min_events"]
    t, x = traj.t, traj.x
    names = system.state_names
    for ev in traj.events:
        k = np.flatnonzero((t == ev.time) & (np.array(traj.mode) == ev.source))[-1]
        pre, post = x[k], x[k + 1] if k + 1 < len(t) else traj.final_state
        # C1: massless legs, no impact: the trunk velocities do not jump (eq. 2 -> identity)
        np.testing.assert_array_equal(pre[3:6], post[3:6])
        if ev.name.startswith("touchdown"):
            j = ev.name[-1]
            assert abs(_out(system, f"foot_{j}_z", ev.source, pre)) <= 2e-9
            anchor = post[names.index(f"x_foot_{j}")]
            assert anchor == pytest.approx(_out(system, f"foot_{j}_x", ev.source, pre), abs=1e-15)
    # unilateral contact: the normal forces never pull (up to the guard shift)
    for j in "hf":
        assert traj.output(f"F_z_{j}").min() >= -2 * pq.EPS_LIFTOFF
    # energy is conserved inside every mode (it jumps when a loaded leg is released)
    E, modes = traj.output("energy"), np.array(traj.mode)
    start = 0
    for k in range(1, len(t) + 1):
        if k == len(t) or modes[k] != modes[start] or t[k] == t[k - 1]:
            assert np.ptp(E[start:k]) <= 1e-9
            start = k
    assert traj.final_state_dict()["phi"] != 0.0  # the pitched drop does rotate


def test_mechanics_of_double_support(system):
    mech = system.mechanics
    assert mech.nq == 3
    U = mech.elastic_potential + mech.gravity_potential
    qdd = ca.Function(
        "qdd", [system.x, system.p], [-ca.solve(mech.mass_matrix, ca.gradient(U, mech.q))]
    )
    for x in _random_states(system, 3, seed=3):
        np.testing.assert_allclose(
            np.array(qdd(x, system.parameter_vector())).ravel(),
            _accel(system, "double", x),
            rtol=1e-12,
            atol=1e-12,
        )
    feet = ca.Function("feet", [system.x], [mech.points["foot_h"], mech.points["foot_f"]])
    x0 = system.state_vector()
    np.testing.assert_allclose(
        np.hstack([np.array(v).ravel() for v in feet(x0)]), [-A, 0.0, A, 0.0]
    )
    assert set(system.conservative_modes) == set(system.mode_names)

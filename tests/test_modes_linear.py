"""Linear modes (eigenmodes paper eqs. 3-6, modal matching paper eqs. 10-12 and Appendix A):
the numeric solver on random pencils, task coordinates against joint coordinates, the
constrained stance against the Appendix A block formulas, a numerical inverse kinematics
and the linearised stance flow of the jumping leg, the mode field and result files."""

from __future__ import annotations

import json
import math

import casadi as ca
import numpy as np
import pytest

from eigengait import robots
from eigengait.model.builder import HybridSystemBuilder
from eigengait.model.mechanics import Mechanics
from eigengait.model.multibody import PlanarMultibody
from eigengait.modes import (
    ModeOptions,
    Stance,
    appendix_a_blocks,
    generalized_modes,
    linear_modes,
    modal_pencil,
    mode_field,
    select_mode,
)
from eigengait.papers.modes_reference import jumping_leg_stance_configuration
from eigengait.robots import two_segment_leg as two_seg

RNG = 3


def random_spd(rng, n, cond=50.0):
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return Q @ np.diag(np.geomspace(1.0, cond, n) * rng.uniform(0.5, 2.0)) @ Q.T


def two_leg_trunk():
    """A translating trunk with two two-segment legs (absolute link angles), q = (x, z,
    a1, a2, b1, b2): over-actuated in stance (4 joints, 2 base coordinates, d in R^2)."""
    b = HybridSystemBuilder("two_leg_trunk")
    qs = b.states("x z a1 a2 b1 b2", defaults=(0.0, 0.14, -0.4, 0.5, -0.5, 0.4))
    qds = b.states("xd zd a1d a2d b1d b2d")
    q, qd = ca.vertcat(*qs), ca.vertcat(*qds)
    m_t = b.parameter("m_t", 1.0)
    m_l = b.parameter("m_l", 0.06)
    k = b.parameter("k", 2.0)
    l, a = 0.08, 0.1
    mb = PlanarMultibody(q, qd, gravity=9.81)
    base = mb.floating_base(x=qs[0], z=qs[1])
    mb.add_body("trunk", base, mass=m_t)
    for side, (i, sign) in {"a": (2, -1), "b": (4, 1)}.items():
        hip = base.translate((sign * a, 0.0))
        thigh = hip.revolute(-qs[i], absolute=True)
        knee = thigh.translate((0, -l))
        shank = knee.revolute(-qs[i + 1], absolute=True)
        mb.add_body(f"thigh_{side}", thigh, mass=m_l, com=(0, -l / 2), inertia=m_l * l**2 / 12)
        mb.add_body(f"shank_{side}", shank, mass=m_l, com=(0, -l / 2), inertia=m_l * l**2 / 12)
        mb.add_point(f"foot_{side}", shank, (0, -l))
    U_e = 0.5 * k * ca.sumsqr(q[2:] - ca.DM([-0.4, 0.5, -0.5, 0.4]))
    M = mb.mass_matrix()
    b.mode("flight", flow=[qd, ca.solve(M, -mb.bias(U_e))])
    b.mechanics(
        Mechanics(
            q=q,
            qd=qd,
            mass_matrix=M,
            elastic_potential=U_e,
            gravity_potential=mb.gravity_potential(),
            points=dict(mb.points),
        )
    )
    return b.build()


# -- the numeric solver --------------------------------------------------------------------
@pytest.mark.parametrize("n", [2, 3, 5])
def test_generalized_modes_random_pencils(n):
    """lambda M w = K w to 1e-12 (scaled), ascending, |w| = 1 or w^T M w = 1, and the
    sign convention (largest component positive) is the same for -K, -M inputs."""
    rng = np.random.default_rng(RNG + n)
    for _ in range(5):
        K, M = random_spd(rng, n), random_spd(rng, n, 10.0)
        for norm in ("unit", "mass"):
            lam, W = generalized_modes(K, M, options=ModeOptions(normalize=norm))
            assert np.all(np.diff(lam) > 0)
            res = K @ W - M @ W * lam
            assert np.abs(res).max() <= 1e-12 * np.abs(K).max() * np.abs(W).max()
            scale = np.linalg.norm(W, axis=0) if norm == "unit" else np.diag(W.T @ M @ W)
            np.testing.assert_allclose(scale, 1.0, rtol=1e-13)
            for i in range(n):
                a = np.abs(W[:, i])
                assert W[np.flatnonzero(a >= (1 - 1e-9) * a.max())[0], i] > 0


def test_select_mode_picks_closest_direction_and_sign():
    W = np.array([[1.0, 1.0], [1.0, -1.0]]) / math.sqrt(2)
    k, w = select_mode(W, (-1.0, 0.9))
    assert k == 1 and w @ np.array([-1.0, 0.9]) > 0
    k, w = select_mode(W, (2.0, 2.1))
    assert k == 0 and np.allclose(w, W[:, 0])


def test_task_space_modes_are_mapped_joint_modes():
    """Task coordinates x = f(q): same eigenvalues as joint coordinates (1e-10 relative)
    and w_x parallel to J w_q (polar map eq. 11, and the hip point)."""
    system = two_seg.build()
    q = {"q1": -0.45, "q2": 0.7}
    joint = linear_modes(system, q)
    f = ca.Function(
        "f",
        [system.mechanics.q, system.p],
        [ca.jacobian(system.mechanics.task["polar"], system.mechanics.q)],
    )
    J = np.array(f([q["q1"], q["q2"]], system.parameter_vector()))
    for task in ("polar", "hip"):
        m = linear_modes(system, q, task=task)
        np.testing.assert_allclose(m.eigenvalues, joint.eigenvalues, rtol=1e-10)
        if task == "polar":
            for i in range(2):
                v = J @ joint.eigenvectors[:, i]
                w = m.eigenvectors[:, i]
                assert abs(v[0] * w[1] - v[1] * w[0]) / np.linalg.norm(v) < 1e-12
    assert m.component_names == ("hip_x", "hip_z")


def test_gravity_hessian_option():
    """with_gravity adds d2U_g/dq2 to K: the pantograph's eigenvalues change, and equal
    those of (M, K + H_g) built by hand."""
    system = robots.get("pantograph_leg")
    q = {"q1": -0.3, "q2": 0.4}
    m0 = linear_modes(system, q)
    m1 = linear_modes(system, q, options=ModeOptions(with_gravity=True))
    mech = system.mechanics
    Hg = ca.Function("H", [mech.q, system.p], [ca.hessian(mech.gravity_potential, mech.q)[0]])
    K = m0.stiffness_matrix + np.array(Hg([-0.3, 0.4], system.parameter_vector()))
    lam, _ = generalized_modes(K, m0.mass_matrix)
    np.testing.assert_allclose(m1.eigenvalues, lam, rtol=1e-12)
    assert np.abs(m1.eigenvalues - m0.eigenvalues).max() > 1e-3 * m0.eigenvalues.max()


# -- constrained stance (modal matching paper, Appendix A) -------------------------------
def _stance_blocks(system, stance, q, d=None):
    """(Mbar, Kbar) of the pencil and of the literal Appendix A block formulas."""
    pen = modal_pencil(system, stance=stance)
    st = pen.stance
    mech = system.mechanics
    _, P_b, P_d = st.constrained_jacobians()
    K_jj = ca.hessian(mech.elastic_potential, mech.q)[0][list(st.joints), list(st.joints)]
    Mb, Kb = appendix_a_blocks(mech.mass_matrix, K_jj, P_b, P_d, st.base, st.joints)
    syms = [mech.q, st.d, system.p, system.u]
    lit = ca.Function("lit", syms, [Mb, Kb])
    z = pen.configuration(q, d)
    rest, p, u = pen.arguments()
    qv = pen.as_q(z)
    dv = np.zeros(st.d.numel()) if d is None else d
    return pen, pen.evaluate(z, rest, p, u), tuple(np.array(a) for a in lit(qv, dv, p, u))


@pytest.mark.parametrize("which", ["jumping_leg", "two_leg_trunk"])
def test_stance_pencil_equals_appendix_a_blocks(which):
    """T^T M T and T^T K T equal the block formulas of Appendix A (1e-12 relative) for the
    one-contact jumping leg (d empty) and a two-leg trunk with d in R^2."""
    if which == "jumping_leg":
        system, stance = robots.get("jumping_leg"), "foot"
        q = jumping_leg_stance_configuration(0.9, 0.1)
    else:
        system, stance = two_leg_trunk(), Stance(("foot_a", "foot_b"))
        q = None
    pen, (M, K), (Ml, Kl) = _stance_blocks(system, stance, q)
    n_d = 0 if which == "jumping_leg" else 2
    assert pen.stance.d.numel() == n_d and M.shape == (2 + n_d, 2 + n_d)
    np.testing.assert_allclose(M, Ml, rtol=0, atol=1e-12 * np.abs(M).max())
    np.testing.assert_allclose(K, Kl, rtol=0, atol=1e-12 * np.abs(K).max())


def test_stance_transform_matches_numerical_inverse_kinematics():
    """dq/dx of the two-leg stance (the Appendix A Phi_jb, Phi_jd) equals central
    differences of a Newton solve of phi(q_b, d, q_j) = 0 for q_j (1e-7)."""
    system = two_leg_trunk()
    pen = modal_pencil(system, stance=Stance(("foot_a", "foot_b")))
    st = pen.stance
    rest, p, _ = pen.arguments()
    z0 = pen.configuration(None)
    anchor = pen.anchor_at(z0, rest, p)
    T = np.array(pen.velocity_map_function()(z0, rest, p))
    nb, nd = len(st.base), st.d.numel()

    def solve(x):
        z = np.concatenate([x, z0[nb + nd :]])
        for _ in range(30):
            phi, dphi = pen.constraint(z, anchor, rest, p)
            z[nb + nd :] -= np.linalg.solve(dphi[:, nb + nd :], phi)
        return pen.as_q(z)

    x0, h = z0[: nb + nd], 1e-5
    for i in range(nb + nd):
        e = np.zeros_like(x0)
        e[i] = h
        fd = (solve(x0 + e) - solve(x0 - e)) / (2 * h)
        np.testing.assert_allclose(T[:, i], fd, atol=1e-7)


def test_stance_modes_are_the_linearised_stance_flow_of_the_jumping_leg():
    """The frequencies of the constrained pencil (Mbar, Kbar) equal the oscillation
    frequencies of the linearised rigid-stance flow of the jumping leg (contact.py's
    constrained dynamics; g = c = 0, springs at rest) to 1e-9, and the trunk part of the
    flow's eigenvectors is along w (1e-9)."""
    system = robots.get("jumping_leg")
    q = jumping_leg_stance_configuration(1.1, -0.15)
    params, inputs = {"g": 0.0, "c": 0.0}, {"theta1": q["q1"], "theta2": q["q2"]}
    m = linear_modes(system, q, stance="foot", params=params, inputs=inputs)
    x = system.state_vector(q)
    flow = system.modes["stance"].flow
    A = ca.Function("A", [system.x, system.p, system.u], [ca.jacobian(flow, system.x)])
    Av = np.array(A(x, system.parameter_vector(params), system.input_vector(inputs)))
    ev, V = np.linalg.eig(Av)
    osc = np.argsort(-ev.imag)[:2][::-1]  # the two largest positive imaginary parts
    np.testing.assert_allclose(ev.imag[osc], m.omega, rtol=1e-9)
    np.testing.assert_allclose(ev.real[osc], 0.0, atol=1e-9 * m.omega.max())
    for k, idx in enumerate(osc):
        v = V[:4, idx]
        v = (v * np.conj(v[np.argmax(abs(v))])).real  # remove the complex phase
        base = v[:2] / np.linalg.norm(v[:2])
        w = m.eigenvectors[:, k]
        assert abs(base[0] * w[1] - base[1] * w[0]) < 1e-9


# -- mode field and result objects --------------------------------------------------------
def test_mode_field_grid_and_sign_continuity(tmp_path):
    system = two_seg.build()
    axes = {"q1": np.linspace(-0.9, -0.3, 5), "q2": np.linspace(0.3, 0.9, 4)}
    field = mode_field(system, axes, task="polar")
    assert field.eigenvalues.shape == (5, 4, 2) and field.eigenvectors.shape == (5, 4, 2, 2)
    ref = linear_modes(system, {"q1": -0.6, "q2": 0.5}, task="polar")
    np.testing.assert_allclose(
        field.eigenvalues[2, 1],
        linear_modes(system, {"q1": axes["q1"][2], "q2": axes["q2"][1]}, task="polar").eigenvalues,
    )
    W = field.eigenvectors
    assert np.all(np.sum(W[:, 1:] * W[:, :-1], axis=2) > 0)  # neighbours agree in sign
    fig = field.plot(tmp_path / "field.png")
    assert (tmp_path / "field.png").stat().st_size > 10_000 and fig.axes
    assert ref.n == 2


def test_linear_modes_result_saves_json(tmp_path):
    m = linear_modes(two_seg.build(), {"q1": -0.5, "q2": 0.6}, target=(1.0, 1.0))
    path = m.save(tmp_path / "modes.json")
    doc = json.loads(path.read_text())
    assert doc["kind"] == "LinearModes" and doc["selected"] == m.selected
    np.testing.assert_allclose(doc["eigenvectors"], m.eigenvectors)
    np.testing.assert_allclose(doc["frequency_hz"], np.sqrt(m.eigenvalues) / (2 * np.pi))
    with pytest.raises(ValueError, match=r"\.json"):
        m.save(tmp_path / "modes.txt")


def test_mode_field_marks_singular_points():
    """A grid through the stretched knee of the matched leg (M singular at q1 = q2): NaN
    there, numbers elsewhere; a grid with only bad points is an error."""
    from eigengait.errors import ModelError

    system = two_seg.build()
    axes = {"q1": np.array([-0.3, 0.0, 0.3]), "q2": np.array([0.0, 0.5])}
    field = mode_field(system, axes, params={"m_l": 0.0})
    assert np.isnan(field.eigenvalues[1, 0]).all()
    assert np.isfinite(field.eigenvalues[0]).all() and np.isfinite(field.eigenvalues[1, 1]).all()
    with pytest.raises(ModelError, match="any point"):
        mode_field(system, {"q1": [0.1], "q2": [0.1]}, params={"m_l": 0.0})


def test_pslip_swing_mode_and_anchor_states():
    """P-SLIP quadruped in double support at its equilibrium: the slowest mode is the
    swing mode (1, 0, 0) of Calzolari et al. 2023 III-C (REFERENCE, 1e-9 rad); its
    potential depends on the foot anchor states, which `state=` moves (the mode then
    tilts by more than 1e-2 rad)."""
    from eigengait.modes import angle_between
    from eigengait.robots import pslip_quadruped

    ref = pslip_quadruped.REFERENCE["swing_eigenvector"]
    system = robots.get("pslip_quadruped")
    m = linear_modes(system, target=ref["value"])
    assert m.selected == 0 and angle_between(m.mode(), ref["value"]) < ref["tolerance"]
    moved = linear_modes(system, target=ref["value"], state={"x_foot_h": -0.2})
    assert angle_between(moved.mode(), ref["value"]) > 1e-2

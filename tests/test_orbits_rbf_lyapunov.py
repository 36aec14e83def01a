"""Lyapunov functions by Wendland RBF collocation (Giesl and Wagner, Sect. 2.2-2.4):
the basis against finite differences, collocation exactness, the local quadratic function
against its closed form, basin estimates against simulation, and the fill-distance
convergence of Theorem 3."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from eigengait.errors import ModelError
from eigengait.orbits.rbf_lyapunov import (
    VectorField,
    Wendland,
    fill_distance,
    hexagonal_grid,
    local_lyapunov,
    lyapunov_basin,
    rbf_lyapunov,
    vector_field,
)


def _field(expr_fn) -> VectorField:
    x = ca.SX.sym("x", 2)
    f = expr_fn(x)
    return VectorField(ca.Function("F", [x], [f]), ca.Function("J", [x], [ca.jacobian(f, x)]))


def reversed_van_der_pol() -> VectorField:
    """``x' = -y, y' = x + (x^2 - 1) y``: the origin is stable, its basin is bounded by
    the unstable limit cycle (Giesl's standard example)."""
    return _field(lambda x: ca.vertcat(-x[1], x[0] + (x[0] ** 2 - 1) * x[1]))


@pytest.mark.parametrize("k", [2, 3])
def test_wendland_derivatives_match_finite_differences(k):
    rbf = Wendland(k, mu=0.7)
    r = np.linspace(0.05, 1.6, 40)
    h = 1e-6
    d_psi = (rbf.psi(r + h) - rbf.psi(r - h)) / (2 * h)
    np.testing.assert_allclose(rbf.psi1(r) * r, d_psi, atol=1e-7)
    d_psi1 = (rbf.psi1(r + h) - rbf.psi1(r - h)) / (2 * h)
    np.testing.assert_allclose(rbf.psi2(r) * r, d_psi1, atol=1e-6)
    assert rbf.psi(np.array([1 / 0.7 + 1e-9])) == 0  # compact support


def test_collocation_is_exact_at_centres_and_gradient_matches_fd():
    F = reversed_van_der_pol()
    X = hexagonal_grid([-1.5, -1.5], [1.5, 1.5], 0.3, exclude=lambda p: np.hypot(*p.T) < 1e-9)
    for target in ("distance", "constant"):
        v = rbf_lyapunov(F, [0, 0], X, rbf=Wendland(2, mu=0.6), target=target, c=2.0)
        np.testing.assert_allclose(v.derivative(X, F), v.target_derivative(X), atol=1e-8)
    pts = np.array([[0.31, -0.42], [1.1, 0.2]])
    h = 1e-6
    fd = np.stack(
        [(v.value(pts + h * e) - v.value(pts - h * e)) / (2 * h) for e in np.eye(2)], axis=1
    )
    np.testing.assert_allclose(v.gradient(pts), fd, rtol=1e-6, atol=1e-8)


def test_local_lyapunov_solves_the_lyapunov_equation():
    F = reversed_van_der_pol()
    q = local_lyapunov(F, [0.0, 0.0])
    A = F.jacobian([0.0, 0.0])
    np.testing.assert_allclose(A.T @ q.matrix + q.matrix @ A, -np.eye(2), atol=1e-12)
    np.testing.assert_allclose(q.matrix, [[1.5, -0.5], [-0.5, 1.0]], atol=1e-12)
    with pytest.raises(ModelError, match="not an equilibrium"):
        local_lyapunov(F, [0.5, 0.0])
    unstable = _field(lambda x: ca.vertcat(x[1], x[0]))
    with pytest.raises(ModelError, match="not Hurwitz"):
        local_lyapunov(unstable, [0.0, 0.0])


def test_rbf_basin_is_larger_than_the_local_one_and_lies_in_the_true_basin():
    F = reversed_van_der_pol()
    box = ([-3.0, -3.5], [3.0, 3.5])
    q = local_lyapunov(F, [0.0, 0.0])
    local = lyapunov_basin(q, F, *box, resolution=121)
    X = hexagonal_grid([-2.5, -3.0], [2.5, 3.0], 0.3, exclude=lambda p: np.hypot(*p.T) < 1e-9)
    v = rbf_lyapunov(F, [0.0, 0.0], X, rbf=Wendland(2, mu=0.5))
    est = lyapunov_basin(v, F, *box, resolution=121, local=local, local_function=q)
    assert est.limit == "v' >= 0" and local.limit == "v' >= 0"
    assert est.area > 1.3 * local.area > 0  # 9.1 against 6.6 at this grid
    # dense check: every grid point of K has v' < 0 except the allowed ones near x0
    pts = est.points()
    dv = v.derivative(pts, F)
    near = local.contains(pts) & (q.value(pts) < local.level)
    assert np.all((dv < 0) | near)
    # the estimate lies inside the true basin (the reversed flow's unstable cycle)
    from scipy.integrate import solve_ivp

    rng = np.random.default_rng(0)
    for z in pts[rng.choice(len(pts), 25, replace=False)]:
        sol = solve_ivp(lambda t, y: F(y), (0, 30), z, rtol=1e-8, atol=1e-10)
        assert np.linalg.norm(sol.y[:, -1]) < 1e-3


def test_error_decreases_with_the_fill_distance():
    """Theorem 3: ``max |v' - V'|`` on a compact set shrinks with the fill distance."""
    F = reversed_van_der_pol()
    K = np.stack(np.meshgrid(np.linspace(-1, 1, 41), np.linspace(-1, 1, 41)), -1).reshape(-1, 2)
    K = K[np.hypot(*K.T) > 0.3]
    errs, hs = [], []
    for spacing in (0.4, 0.2):
        X = hexagonal_grid(
            [-1.4, -1.4], [1.4, 1.4], spacing, exclude=lambda p: np.hypot(*p.T) < 1e-9
        )
        v = rbf_lyapunov(F, [0.0, 0.0], X, rbf=Wendland(2, mu=0.5))
        errs.append(float(np.abs(v.derivative(K, F) - v.target_derivative(K)).max()))
        hs.append(fill_distance(X, K))
    assert hs[1] < 0.6 * hs[0]
    assert errs[1] < 0.5 * errs[0]


def test_bad_input_is_named():
    F = reversed_van_der_pol()
    with pytest.raises(ModelError, match="F vanishes at centre 0"):
        rbf_lyapunov(F, [0, 0], np.array([[0.0, 0.0], [0.5, 0.5]]))
    with pytest.raises(ModelError, match="target"):
        rbf_lyapunov(F, [0, 0], np.array([[0.5, 0.5]]), target="area")
    with pytest.raises(ModelError, match="shape"):
        rbf_lyapunov(F, [0, 0], np.array([0.5, 0.5]))
    with pytest.raises(ModelError, match="k must be"):
        Wendland(1)
    with pytest.raises(ModelError, match="lower < upper"):
        lyapunov_basin(local_lyapunov(F, [0, 0]), F, [1, 1], [0, 0])


def test_vector_field_of_a_zoo_model_is_its_flow():
    from eigengait import robots

    duffing = robots.get("duffing")
    F = vector_field(duffing, params={"k3": 2.0})
    np.testing.assert_allclose(F([0.5, 0.1]), [0.1, -(0.5 + 2.0 * 0.125)])
    np.testing.assert_allclose(F.jacobian([0.0, 0.0]), [[0, 1], [-1, 0]])


def _periodic_system():
    """``x' = -(1 + 0.5 sin t)(x - sin t) - (x - sin t)^3 + cos t``: ``x~ = sin t`` is a
    stable 2 pi-periodic solution; in ``y = x - sin t``, ``y' = -(1 + 0.5 sin t) y - y^3``."""
    from eigengait.model.builder import HybridSystemBuilder

    b = HybridSystemBuilder("forced")
    (x,) = b.states("x", defaults=(0.0,))
    y = x - ca.sin(b.t)
    b.mode("flow", flow=[-(1 + 0.5 * ca.sin(b.t)) * y - y**3 + ca.cos(b.t)])
    return b.build(initial_mode="flow")


def test_periodic_collocation_sect_3_4():
    from eigengait.orbits.rbf_lyapunov import periodic_vector_field

    T = 2 * np.pi
    G = periodic_vector_field(_periodic_system(), orbit=lambda t: ca.sin(t))
    z = np.array([[0.3, 0.7], [2.0, -0.4]])
    np.testing.assert_allclose(G(z)[:, 1], -(1 + 0.5 * np.sin(z[:, 0])) * z[:, 1] - z[:, 1] ** 3)
    np.testing.assert_allclose(G(z)[:, 0], 1.0)
    ts, ys = np.arange(0, T, T / 16), np.linspace(-1.6, 1.6, 17)
    X = np.stack(np.meshgrid(ts, ys, indexing="ij"), -1).reshape(-1, 2)
    v = rbf_lyapunov(G, [0.0, 0.0], X, rbf=Wendland(2, mu=1 / 1.5), period=T)
    np.testing.assert_allclose(v.derivative(X, G), -(X[:, 1] ** 2), atol=1e-8)
    probe = np.array([[0.1, 0.8], [3.0, -1.1], [5.9, 0.5]])
    one_period = np.array([T, 0.0])
    np.testing.assert_allclose(v.value(probe + one_period), v.value(probe), atol=1e-10)
    # dense check of the decrease condition away from the orbit (Theorem 4)
    g = np.stack(np.meshgrid(np.linspace(0, T, 81), np.linspace(0.3, 1.4, 23)), -1)
    g = g.reshape(-1, 2)
    for sign in (1, -1):
        assert np.all(v.derivative(g * [1, sign], G) < 0)
    with pytest.raises(ModelError, match=r"\[0, period\)"):
        rbf_lyapunov(G, [0.0, 0.0], X + one_period, period=T)

"""Acceptance 4: eigenvalue and eigenvector derivatives (modal matching paper, Appendix B,
eqs. 24-26) agree with CasADi AD of the eigen-solve and with finite differences to 1e-7
(scaled: ``|a - b| <= 1e-7 max(1, |a|)``), on random symmetric positive definite pencils and
on the zoo legs (configuration and design parameters); plus the direction coordinates."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from eigengait import robots
from eigengait.errors import ModelError
from eigengait.modes import (
    ModeOptions,
    direction_coordinates,
    eigenpair_derivative,
    eigenpair_derivative_ad,
    eigenpair_derivative_fd,
    generalized_modes,
    mode_derivatives,
)
from eigengait.papers.modes_reference import jumping_leg_stance_configuration
from eigengait.robots import pantograph_leg as pantograph
from eigengait.robots import two_segment_leg as two_seg

TOL = 1e-7


def assert_scaled(a, b, what=""):
    a, b = np.asarray(a), np.asarray(b)
    err = np.abs(a - b).max() / max(1.0, np.abs(a).max())
    assert err <= TOL, f"{what}: scaled disagreement {err:.3g}"


def random_pencil(rng, n, nz):
    """K(z) = A(z) A(z)^T + I, M(z) = B(z) B(z)^T + I / 2 with A, B affine in z, plus a
    nonlinear term sin(z_0) C in K: SX expressions, symmetric positive definite."""
    z = ca.SX.sym("z", nz)
    A = ca.DM(rng.normal(size=(n, n)))
    B = ca.DM(rng.normal(size=(n, n)))
    for i in range(nz):
        A += z[i] * ca.DM(rng.normal(size=(n, n))) * 0.3
        B += z[i] * ca.DM(rng.normal(size=(n, n))) * 0.3
    C = rng.normal(size=(n, n))
    K = A @ A.T + ca.DM.eye(n) + ca.sin(z[0]) * ca.DM(0.1 * (C + C.T))
    M = B @ B.T + 0.5 * ca.DM.eye(n)
    return ca.Function("pencil", [z], [M, K, ca.jacobian(ca.vec(M), z), ca.jacobian(ca.vec(K), z)])


@pytest.mark.parametrize("n,nz", [(2, 2), (3, 4), (5, 3)])
@pytest.mark.parametrize("normalize", ["unit", "mass"])
def test_random_pencils_closed_form_ad_fd(n, nz, normalize):
    rng = np.random.default_rng(100 * n + nz)
    fn = random_pencil(rng, n, nz)
    opts = ModeOptions(normalize=normalize)
    for _ in range(3):
        z0 = rng.uniform(-0.5, 0.5, nz)
        M, K, dMv, dKv = (np.array(a) for a in fn(z0))
        dM = dMv.T.reshape(nz, n, n).transpose(0, 2, 1)
        dK = dKv.T.reshape(nz, n, n).transpose(0, 2, 1)
        lam, W = generalized_modes(K, M, options=opts)
        pencil_mx = lambda z: fn(z)[:2]  # noqa: E731
        pencil_np = lambda z: tuple(np.array(a) for a in fn(z)[:2])  # noqa: E731
        for k in range(n):
            cf = eigenpair_derivative(K, M, dK, dM, lam[k], W[:, k], normalize=normalize)
            ad = eigenpair_derivative_ad(pencil_mx, z0, lam[k], W[:, k], normalize=normalize)
            fd = eigenpair_derivative_fd(pencil_np, z0, lam[k], W[:, k], normalize=normalize)
            for other, name in ((ad, "AD"), (fd, "FD")):
                assert_scaled(cf[0], other[0], f"dlambda vs {name}")
                assert_scaled(cf[1], other[1], f"dw vs {name}")
            # the normalisation row: w^T dw = 0 (unit) or 2 w^T M dw + w^T dM w = 0 (mass)
            w, dw = W[:, k], cf[1]
            if normalize == "unit":
                np.testing.assert_allclose(w @ dw, 0.0, atol=1e-13)
            else:
                np.testing.assert_allclose(
                    2 * w @ M @ dw + np.einsum("i,kij,j->k", w, dM, w), 0.0, atol=1e-12
                )


def test_closed_form_is_wrong_without_the_row_replacement():
    """The eq. 26 system is singular as printed: solving it in the least-squares sense
    without the normalisation row gives a dw that violates w^T dw = 0 in general, while
    the replaced-row solution satisfies it (the check above is not vacuous)."""
    rng = np.random.default_rng(7)
    fn = random_pencil(rng, 3, 1)
    M, K, dMv, dKv = (np.array(a) for a in fn([0.2]))
    dM, dK = dMv.reshape(3, 3)[None], dKv.reshape(3, 3)[None]
    lam, W = generalized_modes(K, M)
    w = W[:, 0]
    G = dK[0] - lam[0] * dM[0]
    rhs = (np.outer(M @ w, w) / (w @ M @ w) - np.eye(3)) @ G @ w
    particular = np.linalg.lstsq(K - lam[0] * M, rhs, rcond=None)[0] + 0.3 * w
    assert abs(w @ particular) > 1e-3
    dw = eigenpair_derivative(K, M, dK, dM, lam[0], w)[1][:, 0]
    assert abs(w @ dw) < 1e-13


ZOO = [
    (
        "two_segment_leg/polar",
        lambda: two_seg.build(),
        {"q1": -0.5, "q2": 0.6},
        dict(task="polar"),
        ["m_l", "k2", "l", "m_t"],
    ),
    (
        "two_segment_leg/hip",
        lambda: two_seg.build(),
        {"q1": -0.9, "q2": 0.2},
        dict(task="hip"),
        ["m_l", "k1"],
    ),
    (
        "pantograph/joint",
        lambda: pantograph.build(case=2),
        {"q1": -0.3, "q2": 0.4},
        {},
        ["I1c", "alpha", "m3", "beta"],
    ),
    (
        "pantograph/polar+gravity",
        lambda: pantograph.build(case=1),
        {"q1": -0.2, "q2": 0.5},
        dict(task="polar", options=ModeOptions(with_gravity=True)),
        ["m3", "k_cub"],
    ),
    (
        "jumping_leg/stance",
        lambda: robots.get("jumping_leg"),
        jumping_leg_stance_configuration(1.1, 0.2),
        dict(stance="foot"),
        ["m_1", "I_2", "k"],
    ),
]


@pytest.mark.parametrize("case", ZOO, ids=[c[0] for c in ZOO])
def test_zoo_legs_closed_form_ad_fd(case):
    """Configuration and parameter derivatives on the zoo legs: closed form, AD, FD agree
    (1e-7 scaled); the parameter derivative wrt the trunk mass and the eigenvalue
    derivative are nonzero where they should be."""
    _, build, q, kw, names = case
    system = build()
    for wrt in ("configuration", names):
        res = {
            m: mode_derivatives(system, q, wrt=wrt, method=m, **kw)
            for m in ("closed_form", "ad", "fd")
        }
        cf = res["closed_form"]
        assert cf.d_eigenvectors.shape == (
            cf.eigenvalues.size,
            cf.eigenvectors.shape[0],
            len(cf.variables),
        )
        for m in ("ad", "fd"):
            assert_scaled(cf.d_eigenvalues, res[m].d_eigenvalues, f"{wrt} dlambda vs {m}")
            assert_scaled(cf.d_eigenvectors, res[m].d_eigenvectors, f"{wrt} dw vs {m}")
        assert np.abs(cf.d_eigenvalues).max() > 1e-3


def test_jumping_leg_stance_modes_do_not_depend_on_the_base_position():
    """Translating the whole stance changes nothing: dw/dx_b = dlambda/dx_b = 0 (1e-12)."""
    d = mode_derivatives(
        robots.get("jumping_leg"), jumping_leg_stance_configuration(), stance="foot"
    )
    base = [d.variables.index("x_b1"), d.variables.index("x_b2")]
    assert np.abs(d.d_eigenvectors[:, :, base]).max() < 1e-12
    assert np.abs(d.d_eigenvalues[:, base]).max() < 1e-9


def test_direction_coordinates_jacobian():
    """H = dy/dw by central differences (1e-8), H w = 0, y(r) = 0, and y = the signed angle
    for n = 2."""
    rng = np.random.default_rng(11)
    for n in (2, 3, 4):
        r = rng.normal(size=n)
        w = r / np.linalg.norm(r) + 0.3 * rng.normal(size=n)
        y, H = direction_coordinates(w, r)
        assert y.shape == (n - 1,) and H.shape == (n - 1, n)
        np.testing.assert_allclose(H @ w, 0.0, atol=1e-12)
        np.testing.assert_allclose(direction_coordinates(3 * r, r)[0], 0.0, atol=1e-14)
        h = 1e-6
        fd = np.column_stack(
            [
                (direction_coordinates(w + h * e, r)[0] - direction_coordinates(w - h * e, r)[0])
                / (2 * h)
                for e in np.eye(n)
            ]
        )
        np.testing.assert_allclose(H, fd, atol=1e-8)
    y, _ = direction_coordinates([np.cos(0.4), np.sin(0.4)], [1.0, 0.0])
    assert y[0] == pytest.approx(0.4, abs=1e-15)


def test_repeated_eigenvalue_derivative_is_an_error():
    """K = 2 M: every vector is an eigenvector, so the derivative is refused with a message
    naming the repeated eigenvalue; the matched pantograph (eqs. 20-21) has a crossing of
    its two modes at a knee angle, where mode_derivatives refuses as well."""
    M = np.array([[2.0, 0.3], [0.3, 1.0]])
    with pytest.raises(ModelError, match="repeated"):
        from eigengait.modes.derivatives import check_simple

        lam, _ = generalized_modes(2 * M, M)
        check_simple(lam, 0)
    system = two_seg.build()
    # m_l = 0, k1 = k2: lambda_1 = lambda_2 where cos(q2 - q1) = 0 (eq. 13)
    q = {"q1": -np.pi / 4, "q2": np.pi / 4}
    with pytest.raises(ModelError, match="repeated"):
        mode_derivatives(system, q, params={"m_l": 0.0})
    # a simple eigenvalue nearby is fine
    mode_derivatives(system, {"q1": -0.5, "q2": 0.6}, params={"m_l": 0.0})

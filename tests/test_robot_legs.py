"""The two-segment and pantograph legs of the eigenmodes paper (Lakatos et al., RA-L 2017)
against its closed forms: eq. 9 (inertia), eqs. 12-13 and 18-19 (matched two-segment
leg), eqs. 20-24 (pantograph design families, constant eigenvectors, decoupled elastic
force, gravity invariance) and the simulation of section V-A (Fig. 4)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from eigengait.robots import pantograph_leg as pantograph
from eigengait.robots import two_segment_leg as two_seg
from eigengait.sim import SimOptions, simulate

RNG_SEED = 20170


class Evaluator:
    """Numeric M(q), K(q), dU_e/dq, dU_g/dq and outputs of a leg model."""

    def __init__(self, system) -> None:
        mech, p, u = system.mechanics, system.p, system.u
        q = mech.q
        self.system = system
        self._M = ca.Function("M", [q, p], [mech.mass_matrix])
        self._K = ca.Function("K", [q, p, u], [mech.stiffness_matrix()])
        self._dUe = ca.Function("dUe", [q, p, u], [ca.gradient(mech.elastic_potential, q)])
        self._dUg = ca.Function("dUg", [q, p], [ca.gradient(mech.gravity_potential, q)])

    def p(self, params=None):
        return self.system.parameter_vector(params)

    def M(self, q, params=None):
        return np.array(self._M(q, self.p(params)))

    def K(self, q, params=None):
        return np.array(self._K(q, self.p(params), self.system.input_vector()))

    def dUe(self, q, params=None, inputs=None):
        u = self.system.input_vector(inputs)
        return np.array(self._dUe(q, self.p(params), u)).ravel()

    def dUg(self, q, params=None):
        return np.array(self._dUg(q, self.p(params))).ravel()

    def output(self, name, q, qd=(0.0, 0.0), params=None, inputs=None):
        f = self.system.output_function(name, "stance")
        x = np.concatenate([q, qd])
        return float(f(0.0, x, self.p(params), self.system.input_vector(inputs)))


def _sin_angle(a, b) -> float:
    """|sin| of the angle between two vectors of the plane."""
    return abs(a[0] * b[1] - a[1] * b[0]) / (np.linalg.norm(a) * np.linalg.norm(b))


def _assert_eigvecs_are_columns(K, M, W, tol=1e-9, what=""):
    """The generalized eigenvectors of ``K w = lambda M w`` are the columns of ``W``."""
    lam, vecs = scipy.linalg.eigh(K, M)
    assert abs(lam[1] - lam[0]) > 1e-2 * abs(lam).max(), "degenerate sample"
    for i in range(2):
        err = min(_sin_angle(vecs[:, i], W[:, j]) for j in range(2))
        assert err < tol, f"{what}: eigenvector {vecs[:, i]} not along a column of W ({err:.2g})"
    return lam


# -- two-segment leg (section IV-A) ----------------------------------------------------


@pytest.fixture(scope="module")
def tsl():
    return Evaluator(two_seg.build())


def _random_two_segment(rng, *, matched=False):
    k1 = rng.uniform(0.5, 5.0)
    return {
        "m_t": rng.uniform(0.1, 3.0),
        "m_l": 0.0 if matched else rng.uniform(0.0, 0.5),
        "l": rng.uniform(0.02, 0.5),
        "k1": k1,
        "k2": k1 if matched else rng.uniform(0.5, 5),
    }


def test_two_segment_mass_matrix_is_eq9(tsl):
    """PlanarMultibody's M(q) equals eq. 9 as printed, to 1e-12 relative (random
    parameters and configurations)."""
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(50):
        par = _random_two_segment(rng)
        q = rng.uniform(-math.pi, math.pi, 2)
        M_eq9 = two_seg.mass_matrix_eq9(*q, **par)
        err = np.abs(tsl.M(q, par) - M_eq9).max() / np.abs(M_eq9).max()
        assert err < 1e-12, f"M differs from eq. 9 by {err:.2g} at q={q}, {par}"


def test_mass_matrix_eq9_rejects_unknown_parameter():
    with pytest.raises(ValueError, match="m_t"):
        two_seg.mass_matrix_eq9(0.1, 0.2, mt=1.0)


def test_matched_two_segment_leg_constant_eigenvectors_eq12_eigenvalues_eq13(tsl):
    """m_l = 0, k1 = k2: the eigenvectors of (M, K) are the columns of eq. 12 at every
    configuration and the eigenvalues are eq. 13 (rel. 1e-10)."""
    rng = np.random.default_rng(RNG_SEED + 1)
    W = two_seg.MODAL_MATRIX_EQ12
    checked = 0
    while checked < 40:
        par = _random_two_segment(rng, matched=True)
        q = rng.uniform(-math.pi, math.pi, 2)
        if not 0.1 < abs(math.cos(q[1] - q[0])) < 0.95:  # degenerate / near-singular M
            continue
        lam = _assert_eigvecs_are_columns(tsl.K(q, par), tsl.M(q, par), W, what="eq. 12")
        ref = np.sort(two_seg.eigenvalues_eq13(*q, m_t=par["m_t"], l=par["l"], k1=par["k1"]))
        np.testing.assert_allclose(lam, ref, rtol=1e-10)
        checked += 1


@pytest.mark.parametrize("change", [{"m_l": 0.05}, {"k2": 2.4}])
def test_two_segment_eigenvectors_vary_off_the_matched_design(tsl, change):
    """Away from zeta_1 = (m_l, k2/k1) = (0, 1) (REFERENCE) the eigenvectors depend on
    the configuration: the direction changes by more than 1 deg over the knee range."""
    assert two_seg.REFERENCE["matched_m_l"]["value"] == 0.0
    assert two_seg.REFERENCE["matched_k2_over_k1"]["value"] == 1.0
    par = {"m_l": 0.0, "k1": 2.0, "k2": 2.0, **change}
    first = []
    for knee in np.radians([20.0, 60.0, 120.0]):
        q = np.array([-knee / 2, knee / 2])
        _, vecs = scipy.linalg.eigh(tsl.K(q, par), tsl.M(q, par))
        first.append(vecs[:, 0])
    spread = max(_sin_angle(first[0], v) for v in first[1:])
    assert spread > math.sin(math.radians(1.0)), f"eigenvector spread only {spread:.2g}"


def test_matched_two_segment_modal_inertia_eq18_elastic_force_eq19(tsl):
    """W^T M W = diag(1 - cos 2 z1, 1 + cos 2 z1) 2 m_t l^2 (eq. 18) and
    W^T dU_e/dq(W z) = 2 k1 z with the springs at rest at q = 0 (eq. 19)."""
    rng = np.random.default_rng(RNG_SEED + 2)
    W = two_seg.MODAL_MATRIX_EQ12
    for _ in range(20):
        par = _random_two_segment(rng, matched=True)
        z = rng.uniform(-1.5, 1.5, 2)
        q = W @ z
        scale = 2 * par["m_t"] * par["l"] ** 2
        ref = np.diag([1 - math.cos(2 * z[0]), 1 + math.cos(2 * z[0])]) * scale
        np.testing.assert_allclose(W.T @ tsl.M(q, par) @ W, ref, rtol=0, atol=1e-12 * scale)
        force = W.T @ tsl.dUe(q, par, {"theta1": 0.0, "theta2": 0.0})
        np.testing.assert_allclose(force, 2 * par["k1"] * z, rtol=1e-12, atol=1e-14)


def test_two_segment_polar_map_eq11_and_points(tsl):
    """Foot pinned at the origin; eq. 11 is the angle and length of the hip-foot axis."""
    rng = np.random.default_rng(RNG_SEED + 3)
    for _ in range(10):
        q = rng.uniform(-1.5, 1.5, 2)
        hip = np.array([tsl.output("hip_x", q), tsl.output("hip_z", q)])
        foot = np.array([tsl.output("foot_x", q), tsl.output("foot_z", q)])
        np.testing.assert_allclose(foot, 0.0, atol=1e-15)
        axis = foot - hip
        assert tsl.output("leg_length", q) == pytest.approx(np.linalg.norm(axis), rel=1e-12)
        angle = math.atan2(axis[0], -axis[1])  # from the downward vertical
        assert tsl.output("leg_angle", q) == pytest.approx(angle, abs=1e-12)


def test_two_segment_ground_force_is_the_weight_at_an_equilibrium(tsl):
    """At rest in a static equilibrium (spring rest chosen to balance gravity at q) the
    ground force is (0, (m_t + 2 m_l) g) (1e-12)."""
    par = {"m_t": 0.7, "m_l": 0.08, "k1": 2.0, "k2": 3.0}
    q = np.array([-0.3, 0.6])
    G = tsl.dUg(q, par)
    inputs = {"theta1": q[0] + G[0] / 2.0, "theta2": q[1] + G[1] / 3.0}
    np.testing.assert_allclose(tsl.dUe(q, par, inputs) + G, 0.0, atol=1e-14)
    assert tsl.output("F_n", q, params=par, inputs=inputs) == pytest.approx(
        (0.7 + 2 * 0.08) * 9.81, rel=1e-12
    )
    assert tsl.output("F_t", q, params=par, inputs=inputs) == pytest.approx(0.0, abs=1e-12)


def _run(system, spec, t_final=None):
    return simulate(
        system,
        spec["init"],
        params=spec.get("params"),
        t_final=t_final or spec["t_final"],
        options=SimOptions(rtol=1e-11, atol=1e-11),
    )


def test_two_segment_radial_mode_invariant_only_when_matched():
    """Started at rest on the radial mode (z = (15 deg, 0)), the matched leg keeps the leg
    angle z2 = 0 for ten periods (1e-9 rad); with m_l = 0.05 kg it does not (> 0.1 deg)."""
    system = two_seg.build()
    spec = two_seg.SCENARIOS["radial_matched"]
    matched = _run(system, spec)
    assert np.abs(matched.output("z2")).max() < 1e-9
    assert len(matched.events) >= 9  # ten oscillations of the radial mode
    unmatched = _run(system, {**spec, "params": {"m_l": 0.05}})
    assert np.abs(unmatched.output("z2")).max() > math.radians(0.1)


# -- pantograph leg (sections IV-B and V-A) --------------------------------------------


@pytest.fixture(scope="module")
def pl():
    return Evaluator(pantograph.build(case=1))


def _random_pantograph(rng):
    """Random fixed parameters and the matched family eqs. 20 (random split) and 21."""
    while True:
        par = {
            "m_t": rng.uniform(0.2, 2.0),
            "m1": rng.uniform(0.05, 0.5),
            "m2": rng.uniform(0.05, 0.5),
            "m3": rng.uniform(0.05, 0.5),
            "l1": rng.uniform(0.03, 0.15),
            "l3": rng.uniform(0.03, 0.15),
            "k_lin": rng.uniform(0.5, 5.0),
            "k_cub": 0.0,
            "beta": rng.uniform(0.4, 1.6),
        }
        par["I2c"] = par["m2"] * (par["l1"] + par["l3"]) ** 2 / 12 * rng.uniform(0.5, 2.0)
        total = pantograph.inertia_sum_eq20(
            par["m1"], par["m2"], par["m3"], par["l1"], par["l3"], par["I2c"]
        )
        if total > 1e-6:
            split = rng.uniform(0.2, 0.8)
            par.update(
                I1c=split * total, I3c=(1 - split) * total, alpha=pantograph.alpha_eq21(par["beta"])
            )
            return par


def test_pantograph_reference_values_section_va():
    """m3 from eq. 24 = 0.1 kg, I1c + I3c from eq. 20 = 5.4167e-4 kg m^2 (I2c read as
    m2 l2^2/12), alpha = 1 (case 1) and 1.5 (case 2)."""
    ref = pantograph.REFERENCE
    for case, key in ((1, "alpha_case1"), (2, "alpha_case2")):
        par = pantograph.section_va_parameters(case)
        assert par["alpha"] == pytest.approx(ref[key]["value"], abs=1e-15)
        system = pantograph.build(case=case)
        defaults = system.as_dict("parameter", system.parameter_vector())
        assert defaults == pytest.approx({**par, "g": 9.81}, rel=1e-15)
    par = pantograph.section_va_parameters(1)
    assert par["m3"] == pytest.approx(ref["m3"]["value"], abs=ref["m3"]["tolerance"])
    assert par["I1c"] + par["I3c"] == pytest.approx(
        ref["I1c_plus_I3c"]["value"], abs=ref["I1c_plus_I3c"]["tolerance"]
    )
    assert par["I1c"] == par["I3c"]
    assert par["I2c"] == pytest.approx(0.2 * 0.1**2 / 12, rel=1e-14)


def test_pantograph_matched_family_constant_eigenvectors_eq22(pl):
    """Eqs. 20-21 (linear springs): the eigenvectors of (M, K) are the columns of eq. 22
    at every configuration; W^T M W and W^T K W are diagonal (1e-12 relative)."""
    rng = np.random.default_rng(RNG_SEED + 4)
    checked = 0
    while checked < 40:
        par = _random_pantograph(rng)
        q = rng.uniform(-1.2, 1.2, 2)
        M, K = pl.M(q, par), pl.K(q, par)
        W = pantograph.modal_matrix_eq22(par["beta"])
        Mz, Kz = W.T @ M @ W, W.T @ K @ W
        assert abs(Mz[0, 1]) < 1e-12 * np.abs(Mz).max()
        assert abs(Kz[0, 1]) < 1e-12 * np.abs(Kz).max()
        lam = scipy.linalg.eigvalsh(K, M)
        if abs(lam[1] - lam[0]) < 1e-2 * lam.max():  # degenerate: any vector is one
            continue
        _assert_eigvecs_are_columns(K, M, W, what=f"eq. 22 at q={q}")
        checked += 1


@pytest.mark.parametrize("change", ["alpha", "I1c"])
def test_pantograph_eigenvectors_not_constant_off_the_family(pl, change):
    """alpha 1.5 times eq. 21 (case 2) or I1c + I3c 20 % off eq. 20: W of eq. 22 no longer
    diagonalises (M, K): coupling above 1e-3 of the diagonal (matched: 1e-16)."""
    par = dict(pantograph.section_va_parameters(1), k_cub=0.0)
    par[change] *= 1.5 if change == "alpha" else 1.4
    W = pantograph.modal_matrix_eq22(1.0)
    q = W @ np.array([0.1, math.radians(40.0)])
    Mz, Kz = W.T @ pl.M(q, par) @ W, W.T @ pl.K(q, par) @ W
    coupling = max(
        abs(Mz[0, 1]) / math.sqrt(Mz[0, 0] * Mz[1, 1]),
        abs(Kz[0, 1]) / math.sqrt(Kz[0, 0] * Kz[1, 1]),
    )
    assert coupling > 1e-3


def test_pantograph_modal_elastic_force_eq23(pl):
    """W^T dU_e/dq (W z) = (2 k_lin z1/(2 - beta), 2 beta k_lin z2/(2 - beta)^2) for the
    linear matched leg with the springs at rest at q = 0 (1e-12)."""
    rng = np.random.default_rng(RNG_SEED + 5)
    for _ in range(20):
        par = _random_pantograph(rng)
        z = rng.uniform(-1.0, 1.0, 2)
        W = pantograph.modal_matrix_eq22(par["beta"])
        force = W.T @ pl.dUe(W @ z, par, {"theta1": 0.0, "theta2": 0.0})
        ref = pantograph.modal_elastic_force_eq23(z, k_lin=par["k_lin"], beta=par["beta"])
        np.testing.assert_allclose(force, ref, rtol=1e-12, atol=1e-14)


def test_pantograph_eigenvalues_structure_remark3(pl):
    """Remark 3: lambda_1 = k_lin/((2 - beta)(Th1 + Th2 cos q3)), lambda_2 =
    k_lin/(beta (Th1 - Th2 cos q3)) with the same constants Th1 > Th2 > 0: both inverse
    eigenvalues are affine in cos q3 (fit residual 1e-12) with matching coefficients."""
    rng = np.random.default_rng(RNG_SEED + 6)
    for _ in range(5):
        par = _random_pantograph(rng)
        beta, k = par["beta"], par["k_lin"]
        W = pantograph.modal_matrix_eq22(beta)
        cos_q3, a1, a2 = [], [], []
        for q in rng.uniform(-1.2, 1.2, (12, 2)):
            M, K = pl.M(q, par), pl.K(q, par)
            lam = [(w @ K @ w) / (w @ M @ w) for w in W.T]  # Rayleigh quotients
            cos_q3.append(math.cos(beta * (q[1] - q[0])))
            a1.append(k / ((2 - beta) * lam[0]))  # Th1 + Th2 c
            a2.append(k / (beta * lam[1]))  # Th1 - Th2 c
        A = np.column_stack([np.ones(len(cos_q3)), cos_q3])
        (th1, th2), *_ = np.linalg.lstsq(A, np.array(a1), rcond=None)
        np.testing.assert_allclose(A @ [th1, th2], a1, rtol=1e-11)
        np.testing.assert_allclose(A @ [th1, -th2], a2, rtol=1e-11)
        assert th1 > th2 > 0


def test_pantograph_cubic_elastic_force_bidirectionally_invariant(pl):
    """beta = 1, k_cub > 0 (section IV-B 2): along one mode the modal elastic force is
    2 (k_lin z + k_cub z^3) on that mode and zero on the other (springs at rest at 0)."""
    par = pantograph.section_va_parameters(1)
    W = pantograph.modal_matrix_eq22(1.0)
    rest = {"theta1": 0.0, "theta2": 0.0}
    for s in np.linspace(-1.2, 1.2, 9):
        along = 2 * (par["k_lin"] * s + par["k_cub"] * s**3)
        np.testing.assert_allclose(W.T @ pl.dUe(W @ [s, 0.0], par, rest), [along, 0.0], atol=1e-13)
        np.testing.assert_allclose(W.T @ pl.dUe(W @ [0.0, s], par, rest), [0.0, along], atol=1e-13)


def test_pantograph_gravity_invariance_eq24(pl):
    """With m3 of eq. 24 the modal gravity force on the polar mode vanishes on z1 = 0 for
    every z2 (1e-14 N m); with m3 + 0.05 kg it does not."""
    rng = np.random.default_rng(RNG_SEED + 7)
    for _ in range(10):
        par = _random_pantograph(rng)
        par["m3"] = pantograph.m3_eq24(par["m1"], par["m2"], par["l1"], par["l3"])
        if par["m3"] <= 0:
            continue
        W = pantograph.modal_matrix_eq22(par["beta"])
        for z2 in np.linspace(-1.0, 1.0, 7):
            q = W @ [0.0, z2]
            assert abs(W[:, 0] @ pl.dUg(q, par)) < 1e-14
        off = dict(par, m3=par["m3"] + 0.05)
        assert abs(W[:, 0] @ pl.dUg(W @ [0.0, 0.5], off)) > 1e-3


def test_pantograph_geometry_and_polar_map(pl):
    """Foot tip at the origin (l2 = l1 + l3, q4 = -q3); the polar map of IV-B is the angle
    and length of the hip-foot axis, for random beta."""
    rng = np.random.default_rng(RNG_SEED + 8)
    for _ in range(10):
        par = _random_pantograph(rng)
        q = rng.uniform(-1.2, 1.2, 2)
        hip = np.array([pl.output("hip_x", q, params=par), pl.output("hip_z", q, params=par)])
        foot = [pl.output("foot_x", q, params=par), pl.output("foot_z", q, params=par)]
        np.testing.assert_allclose(foot, 0.0, atol=1e-15)
        axis = -hip
        assert pl.output("leg_length", q, params=par) == pytest.approx(
            np.linalg.norm(axis), rel=1e-12
        )
        angle = math.atan2(axis[0], -axis[1])
        assert pl.output("leg_angle", q, params=par) == pytest.approx(angle, abs=1e-12)


@pytest.mark.parametrize("gravity", [True, False])
def test_pantograph_default_equilibrium_at_30_deg(gravity):
    """The default spring rest makes q = W (0, 30 deg) a static equilibrium (1e-12)."""
    ev = Evaluator(pantograph.build(case=1, gravity=gravity))
    q = pantograph.modal_matrix_eq22(1.0) @ np.array([0.0, math.radians(30.0)])
    np.testing.assert_allclose(ev.dUe(q) + ev.dUg(q), 0.0, atol=1e-12)
    np.testing.assert_allclose(ev.system.state_vector()[:2], q, atol=1e-15)


def test_pantograph_section_va_case1_straight_line_case2_coupled():
    """Fig. 4: started on the radial mode (z = (0, 15 deg), 15 deg below the 30 deg
    equilibrium, at rest, no damping), case 1 moves on a straight line in (q1, q2) with
    z1 = z1d = 0 for ten periods (1e-9); case 2 (alpha 1.5x) leaves it (> 5 deg)."""
    spread = {}
    for case in (1, 2):
        spec = pantograph.SCENARIOS[f"va_case{case}"]
        traj = _run(pantograph.build(**spec["options"]), spec)
        q = np.column_stack([traj.state("q1"), traj.state("q2")])
        sv = np.linalg.svd(q - q.mean(axis=0), compute_uv=False)
        spread[case] = (sv[1] / sv[0], np.abs(traj.output("z1")).max())
        if case == 1:
            qd = np.column_stack([traj.state("q1d"), traj.state("q2d")])
            z1d = np.linalg.solve(pantograph.modal_matrix_eq22(1.0), qd.T)[0]
            assert np.abs(z1d).max() < 1e-9
            assert len(traj.events) >= 9  # ten radial oscillations
    assert spread[1][0] < 1e-9 and spread[1][1] < 1e-9, spread
    assert spread[2][0] > 0.05 and spread[2][1] > math.radians(5.0), spread

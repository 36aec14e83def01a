"""Acceptance 1 (and the closed forms of acceptance 2): the modes layer against the
eigenmodes paper's closed forms.

* two-segment leg, ``m_l = 0``, ``k1 = k2``: constant eigenvectors eq. 12 (1e-12 rad),
  eigenvalues eq. 13 (1e-12 relative), modal inertia eq. 18 and elastic force eq. 19
  through :func:`modal_dynamics` (1e-12), and the modal Coriolis terms of Remark 2;
* pantograph leg on the family eqs. 20-21: eigenvectors eq. 22, modal elastic force
  eq. 23, the gravity invariance of Remark 3 with eq. 24 and the Coriolis part of Remark 3.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from eigengait.modes import angle_between, linear_modes, modal_dynamics
from eigengait.robots import pantograph_leg as pantograph
from eigengait.robots import two_segment_leg as two_seg

SEED = 1812
W12 = two_seg.MODAL_MATRIX_EQ12
REST = {"theta1": 0.0, "theta2": 0.0}


def _matched(rng):
    k1 = rng.uniform(0.5, 5.0)
    return {
        "m_t": rng.uniform(0.1, 3.0),
        "m_l": 0.0,
        "l": rng.uniform(0.02, 0.5),
        "k1": k1,
        "k2": k1,
    }


@pytest.fixture(scope="module")
def tsl():
    return two_seg.build(gravity=False)


def test_eq12_constant_eigenvectors_and_eq13_eigenvalues(tsl):
    """At 60 random configurations (|cos(q2 - q1)| in [0.05, 0.95]) and random matched
    parameters the eigenvectors are the columns of eq. 12 to 1e-12 rad and the eigenvalues
    eq. 13 to 1e-12 relative (radial mode first: lambda_1 < lambda_2 for cos > 0)."""
    rng = np.random.default_rng(SEED)
    worst_angle = worst_lam = 0.0
    done = 0
    while done < 60:
        par = _matched(rng)
        q = rng.uniform(-math.pi, math.pi, 2)
        c = math.cos(q[1] - q[0])
        if not 0.05 <= abs(c) <= 0.95:
            continue
        m = linear_modes(tsl, q, params=par)
        ref = two_seg.eigenvalues_eq13(*q, m_t=par["m_t"], l=par["l"], k1=par["k1"])
        order = np.argsort(ref)
        for i, col in enumerate(order):  # ascending eigenvalue i <-> column col of eq. 12
            worst_angle = max(worst_angle, angle_between(m.eigenvectors[:, i], W12[:, col]))
        worst_lam = max(worst_lam, float(np.max(np.abs(m.eigenvalues - ref[order]) / ref[order])))
        done += 1
    assert worst_angle < 1e-12, worst_angle
    assert worst_lam < 1e-12, worst_lam


def test_eq12_fails_off_the_matched_design(tsl):
    """The same check is not passed with m_l = 0.05 kg (the angle exceeds 1e-3 rad)."""
    m = linear_modes(tsl, (-0.6, 0.5), params={"m_l": 0.05})
    worst = max(
        min(angle_between(m.eigenvectors[:, i], W12[:, j]) for j in range(2)) for i in range(2)
    )
    assert worst > 1e-3


def test_eq18_modal_inertia_and_eq19_elastic_force(tsl):
    """W^T M(W z) W = diag(1 - cos 2 z1, 1 + cos 2 z1) 2 m_t l^2 (eq. 18) and W^T dU_e/dq =
    2 k1 z (eq. 19, springs at rest at q = 0), to 1e-12 relative, symbolic terms of
    modal_dynamics evaluated at 40 random (z, parameters)."""
    md = modal_dynamics(tsl, W12)
    rng = np.random.default_rng(SEED + 1)
    for _ in range(40):
        par = _matched(rng)
        z = rng.uniform(-1.5, 1.5, 2)
        scale = 2 * par["m_t"] * par["l"] ** 2
        M18 = np.diag([1 - math.cos(2 * z[0]), 1 + math.cos(2 * z[0])]) * scale
        np.testing.assert_allclose(
            md.evaluate("inertia", z, params=par), M18, rtol=0, atol=1e-12 * scale
        )
        f19 = md.evaluate("elastic_force", z, params=par, inputs=REST)
        np.testing.assert_allclose(f19, 2 * par["k1"] * z, rtol=1e-12, atol=1e-15)


def test_remark2_radial_motion_does_not_drive_the_polar_mode(tsl):
    """Remark 2: for the matched leg the modal bias on the polar mode (z2) vanishes for a
    motion along the radial mode (zd2 = 0), for any z (1e-15)."""
    md = modal_dynamics(tsl, W12)
    par = {"m_l": 0.0}
    for z in np.random.default_rng(SEED + 3).uniform(-1.2, 1.2, (10, 2)):
        b = md.evaluate("coriolis_force", z, [1.7, 0.0], params=par)
        assert abs(b[1]) < 1e-15


# -- pantograph: eqs. 22-24 ---------------------------------------------------------------------
def _family(rng):
    """Random fixed parameters (l1 >= l3 so that m3 of eq. 24 is positive) and the matched
    family of eqs. 20, 21 and 24."""
    l3 = rng.uniform(0.03, 0.1)
    par = {
        "m_t": rng.uniform(0.2, 2.0),
        "m1": rng.uniform(0.05, 0.5),
        "m2": rng.uniform(0.05, 0.5),
        "l1": l3 * rng.uniform(1.0, 1.5),
        "l3": l3,
        "k_lin": rng.uniform(0.5, 5.0),
        "k_cub": 0.0,
        "beta": rng.uniform(0.5, 1.5),
    }
    par["I2c"] = par["m2"] * (par["l1"] + par["l3"]) ** 2 / 12
    par["m3"] = pantograph.m3_eq24(par["m1"], par["m2"], par["l1"], par["l3"])
    total = pantograph.inertia_sum_eq20(
        par["m1"], par["m2"], par["m3"], par["l1"], par["l3"], par["I2c"]
    )
    par.update(I1c=0.4 * total, I3c=0.6 * total, alpha=pantograph.alpha_eq21(par["beta"]))
    return par


@pytest.fixture(scope="module")
def pan():
    return pantograph.build(case=1)


def test_eq22_eigenvectors_and_eq23_elastic_force(pan):
    """On the family eqs. 20-21 the eigenvectors are the columns of eq. 22 at random
    configurations (1e-12 rad) and the modal elastic force is eq. 23 (1e-12)."""
    rng = np.random.default_rng(SEED + 4)
    for _ in range(4):
        par = _family(rng)
        W = pantograph.modal_matrix_eq22(par["beta"])
        for q in rng.uniform(-1.0, 1.0, (8, 2)):
            m = linear_modes(pan, q, params=par)
            if np.diff(m.eigenvalues)[0] < 1e-3 * m.eigenvalues.max():
                continue  # a crossing: any vector is an eigenvector there
            worst = max(
                min(angle_between(m.eigenvectors[:, i], W[:, j]) for j in range(2))
                for i in range(2)
            )
            assert worst < 1e-12
        md = modal_dynamics(pan, W)
        for z in rng.uniform(-1.0, 1.0, (5, 2)):
            ref = pantograph.modal_elastic_force_eq23(z, k_lin=par["k_lin"], beta=par["beta"])
            np.testing.assert_allclose(
                md.evaluate("elastic_force", z, params=par, inputs=REST),
                ref,
                rtol=1e-12,
                atol=1e-15,
            )


def test_eq22_with_symbolic_beta(pan):
    """modal_dynamics accepts W of eq. 22 as an SX expression in the parameter beta; the
    modal inertia is diagonal for every beta on the family (1e-12 relative)."""
    beta = pan.p[pan.parameter_names.index("beta")]
    md = modal_dynamics(pan, pantograph.modal_matrix_eq22(beta))
    rng = np.random.default_rng(SEED + 5)
    for _ in range(5):
        par = _family(rng)
        Mz = md.evaluate("inertia", rng.uniform(-1, 1, 2), params=par)
        assert abs(Mz[0, 1]) < 1e-12 * abs(Mz).max()


def test_remark3_gravity_invariance_eq24(pan):
    """Remark 3: with m3 of eq. 24 the modal gravity force on mode 1 vanishes on z1 = 0
    for all z2 (1e-14 N m), and the Coriolis force on mode 1 vanishes for zd1 = 0 for all
    z (1e-14); with m3 10 % off eq. 24 the gravity force does not vanish (> 1e-4)."""
    rng = np.random.default_rng(SEED + 6)
    for _ in range(4):
        par = _family(rng)
        md = modal_dynamics(pan, pantograph.modal_matrix_eq22(par["beta"]))
        for z2 in np.linspace(-1.0, 1.0, 9):
            assert abs(md.evaluate("gravity_force", [0.0, z2], params=par)[0]) < 1e-14
            z = rng.uniform(-1, 1, 2)
            assert (
                abs(md.evaluate("coriolis_force", z, [0.0, rng.uniform(-5, 5)], params=par)[0])
                < 1e-14
            )
        off = dict(par, m3=1.1 * par["m3"])
        assert abs(md.evaluate("gravity_force", [0.0, 0.5], params=off)[0]) > 1e-4

"""Stability optimisation (spec M3) on the compass gait of spec B2 (issue 7 acceptance 5,
until the flip-flop robot exists): the spectral radius as a function of the retraction
speed, its nonsmooth minimum found by bounded Nelder-Mead and checked against a scipy
root of |mu_1| = |mu_2|, the robustness check by perturbed simulations, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from eigengait.errors import ModelError
from eigengait.ocp.stability import SpectralRadius, minimize_spectral_radius
from eigengait.ocp.stability_robustness import perturbed_runs, pseudospectral_radius
from eigengait.orbits import OrbitError, PoincareMap
from eigengait.robots import compass_gait

BOUNDS = {"phid": (-0.3, 0.05)}


@pytest.fixture(scope="module")
def cg():
    return PoincareMap(
        compass_gait.build(),
        "heelstrike",
        guess={"theta": 0.1534, "thetad": -0.1561},
        coordinates=("theta", "thetad"),
        t_max=8.0,
    )


@pytest.fixture(scope="module")
def optimum(cg):
    return minimize_spectral_radius(SpectralRadius(cg, ["phid"]), {"phid": 0.0}, BOUNDS)


def test_radius_matches_floquet_values(cg):
    """rho at phid = 0 is the orbits layer's 0.9088 (the passive swing leg) and at
    phid = -0.1 the flip multiplier's modulus 0.5288 (tests/test_orbits_floquet.py)."""
    rho = SpectralRadius(cg, ["phid"])
    assert rho([0.0]) == pytest.approx(0.9088, abs=1e-4)
    assert rho([-0.1]) == pytest.approx(0.5288, abs=1e-4)
    assert rho([5.0]) == rho.failure_value  # no gait there: the failure value, not a crash
    assert not rho.evaluations[-1].found and rho.evaluations[-1].message


def test_minimum_is_the_kink_where_two_multipliers_meet(cg, optimum):
    """Nelder-Mead from the passive gait (rho 0.9088) ends at the nonsmooth minimum where
    the positive and the negative multiplier have equal modulus; its location agrees with
    brentq on |mu_+| - |mu_-| to 1e-4 rad/s and rho there to 1e-4."""
    assert optimum.initial.spectral_radius == pytest.approx(0.9088, abs=1e-4)
    mu = np.sort(optimum.optimum.floquet.nontrivial.real)
    assert mu[0] < 0 < mu[1] and abs(abs(mu[0]) - mu[1]) < 1e-3
    rho = SpectralRadius(cg, ["phid"])

    def gap(phid):
        m = np.sort(rho.evaluate([phid]).floquet.nontrivial.real)
        return abs(m[0]) - m[1]

    kink = brentq(gap, -0.1, -0.075, xtol=1e-10)
    assert optimum.values["phid"] == pytest.approx(kink, abs=1e-4)
    assert optimum.optimum.spectral_radius == pytest.approx(rho([kink]), abs=1e-4)
    assert optimum.optimum.spectral_radius < 0.46
    for side in (-0.01, 0.01):  # a local minimum
        assert rho([kink + side]) > optimum.optimum.spectral_radius + 1e-3
    # the gait itself stays the chapter's nominal one (the swing line passes (T_lc, phi_lc))
    assert optimum.optimum.fixed_point.period == pytest.approx(
        compass_gait.NOMINAL_STEP_TIME, abs=1e-9
    )


def test_robustness_of_the_optimised_gait(cg, optimum):
    """Perturbations of 2 % of each coordinate: within 30 steps every run of the optimised
    gait returns to the fixed point (1e-6), none of the passive gait's does (its multiplier
    0.909 needs about 90 steps); no run falls. Distances decay like rho^k (factor 3)."""
    runs = {
        name: perturbed_runs(cg, ev.fixed_point, 0.02, samples=16, max_steps=30, tol=1e-6)
        for name, ev in (("passive", optimum.initial), ("optimised", optimum.optimum))
    }
    assert runs["passive"].fall_fraction == 0 and runs["optimised"].fall_fraction == 0
    assert runs["optimised"].convergence_fraction == 1.0
    assert runs["passive"].convergence_fraction == 0.0
    for name, ev in (("passive", optimum.initial), ("optimised", optimum.optimum)):
        d = runs[name].distances
        ratio = np.median(d[:, 12] / d[:, 2])
        assert ratio == pytest.approx(ev.spectral_radius**10, rel=2.0), name


def test_large_perturbations_make_some_runs_fall(cg, optimum):
    """At 3 % the passive gait is near its edge (it barely passes the top of the step):
    some runs fall in the first step, and their step count says so."""
    rb = perturbed_runs(cg, optimum.initial.fixed_point, 0.03, samples=40, max_steps=5, seed=1)
    assert 0 < rb.fall_fraction < 0.5
    assert np.all(rb.steps[rb.fell] < 5) and np.all(rb.steps[~rb.fell] == 5)


def test_one_dimensional_perturbations(cg, optimum):
    """The book's check: each coordinate alone, at 8 levels in [-2 %, 2 %] (16 runs):
    the optimised gait recovers from all of them within 30 steps, the passive one from
    none."""
    runs = [
        perturbed_runs(cg, ev.fixed_point, 0.02, samples=8, directions="axes")
        for ev in (optimum.initial, optimum.optimum)
    ]
    for rb in runs:
        assert rb.perturbations.shape == (16, 2)
        assert np.all(np.count_nonzero(rb.perturbations, axis=1) == 1)
    assert runs[0].convergence_fraction == 0 and runs[1].convergence_fraction == 1


def test_pseudospectral_radius_closed_forms_and_grid():
    """Normal matrix: rho + eps. Jordan block [[l, c], [0, l]]: the pseudospectrum is the
    disk of radius sqrt(eps (eps + c)) about l (from the singular values of
    [[w, -c], [0, w]]). A random non-normal 3x3 matrix: a brute-force grid of sigma_min
    over the plane agrees to the grid spacing."""
    assert pseudospectral_radius(np.diag([0.5, -0.3, 0.1]), 0.01) == pytest.approx(0.51, abs=1e-10)
    lam, c, eps = 0.5, 1.0, 0.01
    jordan = np.array([[lam, c], [0.0, lam]])
    expect = lam + np.sqrt(eps * (eps + c))
    assert pseudospectral_radius(jordan, eps) == pytest.approx(expect, abs=1e-6)
    rng = np.random.default_rng(3)
    C = np.triu(rng.normal(size=(3, 3))) * 0.5 + np.diag([0.3, -0.4, 0.2])
    eps = 0.05
    h = 0.004
    xs = np.arange(-1.5, 1.5, h)
    Z = xs[:, None] + 1j * xs[None, :]
    smin = np.linalg.svd(Z[..., None, None] * np.eye(3) - C, compute_uv=False)[..., -1]
    brute = np.abs(Z[smin <= eps]).max()
    assert pseudospectral_radius(C, eps) == pytest.approx(brute, abs=2 * h)


def test_optimised_gait_is_strongly_non_normal(optimum):
    """The optimum's return-map Jacobian is far from normal: its 1e-2-pseudospectral
    radius (about 0.546) exceeds rho + eps by more than 0.08, the passive gait's by less
    than 0.005 (its Jacobian has nearly one-dimensional range)."""
    eps = 1e-2
    after = optimum.optimum
    before = optimum.initial
    assert (
        pseudospectral_radius(after.fixed_point.jacobian, eps) > after.spectral_radius + eps + 0.08
    )
    assert (
        pseudospectral_radius(before.fixed_point.jacobian, eps)
        < before.spectral_radius + eps + 5e-3
    )


@pytest.mark.slow
def test_two_parameter_optimisation_with_a_period_bound(cg):
    """Over (phid, phi_lc) with the step time bounded by 4.5 s the radius falls below the
    one-parameter optimum (the longer step sits on the period bound)."""
    obj = SpectralRadius(cg, ["phid", "phi_lc"], period_bounds=(3.0, 4.5))
    res = minimize_spectral_radius(
        obj, {"phid": 0.0, "phi_lc": 0.3068}, {**BOUNDS, "phi_lc": (0.2, 0.4)}
    )
    assert res.optimum.spectral_radius < 0.40
    assert res.optimum.fixed_point.period <= 4.5


def test_bad_input(cg):
    with pytest.raises(ModelError, match="unknown parameter 'phi_d'"):
        SpectralRadius(cg, ["phi_d"])
    with pytest.raises(ModelError, match="at least one"):
        SpectralRadius(cg, [])
    rho = SpectralRadius(cg, ["phid"])
    with pytest.raises(ModelError, match="inside the bounds"):
        minimize_spectral_radius(rho, {"phid": 0.2}, BOUNDS)
    with pytest.raises(ModelError, match="bounds are needed"):
        minimize_spectral_radius(rho, {"phid": 0.0}, {})
    with pytest.raises(OrbitError, match="no periodic gait"):
        minimize_spectral_radius(SpectralRadius(cg, ["phid"]), {"phid": 5.0}, {"phid": (0, 6)})
    fp = rho.evaluate([0.0]).fixed_point
    with pytest.raises(ModelError, match="amplitude"):
        perturbed_runs(cg, fp, -1.0)
    with pytest.raises(ModelError, match="directions"):
        perturbed_runs(cg, fp, 0.01, directions="diagonal")
    with pytest.raises(ModelError, match="square"):
        pseudospectral_radius(np.ones((2, 3)), 0.1)
    with pytest.raises(ModelError, match="eps"):
        pseudospectral_radius(np.eye(2), 0.0)

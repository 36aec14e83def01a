"""Acceptance 2: modal dynamics matching (eigenmodes paper, Problem 1 and Appendix),
started from wrong parameters, recovers the published designs: ``m_l -> 0``,
``k2/k1 -> 1`` for the two-segment leg (IV-A) and eqs. 20-21 for the pantograph (IV-B)
for several random choices of the fixed parameters; step 3 recovers eq. 24 (Remark 3);
eqs. 22-23 hold at the result. Tolerances: parameters to 1e-9 relative (the iteration
stops at an eigenvector angle of 1e-12 rad)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eigengait.errors import ModelError
from eigengait.modes import (
    MatchingError,
    angle_between,
    linear_modes,
    match_design,
    match_invariance,
    modal_dynamics,
)
from eigengait.robots import pantograph_leg as pantograph
from eigengait.robots import two_segment_leg as two_seg

CONFIGS = [
    {"q1": -a / 2 + b, "q2": a / 2 + b}
    for a in np.radians([40.0, 80.0, 120.0])
    for b in np.radians([-20.0, 0.0, 20.0])
]
REST = {"theta1": 0.0, "theta2": 0.0}


@pytest.fixture(scope="module")
def tsl():
    return two_seg.build()


@pytest.mark.parametrize("start", [(0.1, 3.0), (0.02, 1.5), (0.3, 2.5)])
def test_two_segment_leg_recovers_zeta1(tsl, start):
    """zeta_1 = (m_l, k2/k1) -> (0, 1) (section IV-A) from three wrong starts, with m_l
    bounded below by 0; eq. 8 falls to below 1e-20; the task-space eigenvectors are the
    unit vectors e_1, e_2 at every configuration of Q (1e-12 rad)."""
    res = match_design(
        tsl,
        ["m_l", "k2"],
        CONFIGS,
        start={"m_l": start[0], "k2": start[1]},
        bounds={"m_l": (0.0, None)},
    )
    k1 = tsl.parameter_vector()[tsl.parameter_names.index("k1")]
    assert res.parameters["m_l"] == pytest.approx(0.0, abs=1e-9)
    assert res.parameters["k2"] / k1 == pytest.approx(1.0, rel=1e-9)
    assert res.objective[0] > 0.1 and res.objective[-1] < 1e-20
    assert res.max_error < 1e-12 and res.errors.shape == (len(CONFIGS), 2)
    assert np.all(res.history[:, 0] >= 0.0)  # the bound held on every iterate


def test_two_segment_leg_without_bounds_also_converges(tsl):
    res = match_design(tsl, "m_l,k2", CONFIGS, start={"m_l": 0.1, "k2": 3.0})
    assert abs(res.parameters["m_l"]) < 1e-9
    assert res.parameters["k2"] == pytest.approx(2.0, rel=1e-9)


def _random_fixed(rng, beta):
    """Random fixed parameters of the pantograph (linear springs, as in IV-B 1)."""
    l3 = rng.uniform(0.03, 0.08)
    par = {
        "m_t": rng.uniform(0.2, 2.0),
        "m1": rng.uniform(0.05, 0.3),
        "m2": rng.uniform(0.05, 0.3),
        "m3": rng.uniform(0.05, 0.3),
        "l1": l3 * rng.uniform(1.0, 1.5),
        "l3": l3,
        "k_lin": rng.uniform(0.5, 5.0),
        "k_cub": 0.0,
        "beta": beta,
    }
    par["I2c"] = par["m2"] * (par["l1"] + par["l3"]) ** 2 / 12 * rng.uniform(0.8, 1.5)
    total = pantograph.inertia_sum_eq20(
        par["m1"], par["m2"], par["m3"], par["l1"], par["l3"], par["I2c"]
    )
    par["I3c"] = 0.3 * total  # the split is free ("I1c = I3c is chosen arbitrarily")
    return par, total


@pytest.mark.parametrize("seed,beta", [(1, 1.0), (2, 0.7), (3, 1.3)])
def test_pantograph_recovers_eq20_eq21(seed, beta):
    """zeta_1 = (I1c + I3c, alpha): from I1c twice its target and alpha 1.6 times eq. 21,
    the matching recovers eq. 20 and eq. 21 (1e-9 relative) for random fixed parameters;
    at the result the joint eigenvectors are eq. 22 at every configuration (1e-12 rad)
    and the modal elastic force is eq. 23 (1e-12)."""
    rng = np.random.default_rng(seed)
    par, total = _random_fixed(rng, beta)
    system = pantograph.build(case=1)
    I1c_true = total - par["I3c"]
    start = {"I1c": 2.0 * I1c_true, "alpha": 1.6 * pantograph.alpha_eq21(beta)}
    res = match_design(system, ["I1c", "alpha"], CONFIGS, params=par, start=start)
    assert res.parameters["I1c"] + par["I3c"] == pytest.approx(total, rel=1e-9)
    assert res.parameters["alpha"] == pytest.approx(pantograph.alpha_eq21(beta), rel=1e-9)
    matched = {**par, **res.parameters}
    W = pantograph.modal_matrix_eq22(beta)
    for q in CONFIGS:
        m = linear_modes(system, q, params=matched)
        worst = max(
            min(angle_between(m.eigenvectors[:, i], W[:, j]) for j in range(2)) for i in range(2)
        )
        assert worst < 1e-12
    md = modal_dynamics(system, W)
    for z in rng.uniform(-1.0, 1.0, (5, 2)):
        ref = pantograph.modal_elastic_force_eq23(z, k_lin=par["k_lin"], beta=beta)
        np.testing.assert_allclose(
            md.evaluate("elastic_force", z, params=matched, inputs=REST),
            ref,
            rtol=1e-12,
            atol=1e-15,
        )


@pytest.mark.parametrize("seed", [4, 5])
def test_step3_recovers_eq24_gravity_invariance(seed):
    """Problem 1 step 3 on the pantograph: the radial mode W[:, 1] through q = 0 must
    satisfy Definition 1 with gravity on a (z, zd) grid. Started at 3 times the m3 of
    eq. 24, with m3 and I3c free together (eq. 20 depends on m3, so with m3 off the
    inertial decoupling breaks too), it recovers eq. 24 (1e-12 relative) and eq. 20
    (1e-10), leaving no residual (1e-12 N m)."""
    rng = np.random.default_rng(seed)
    par, _ = _random_fixed(rng, 1.0)
    system = pantograph.build(case=1)
    m3 = pantograph.m3_eq24(par["m1"], par["m2"], par["l1"], par["l3"])
    total = pantograph.inertia_sum_eq20(par["m1"], par["m2"], m3, par["l1"], par["l3"], par["I2c"])
    par.update(m3=3.0 * m3, I1c=total - par["I3c"], alpha=1.0)
    W = pantograph.modal_matrix_eq22(1.0)
    grid = dict(z=np.linspace(-0.6, 0.6, 7), zd=np.linspace(-3.0, 3.0, 5))
    res = match_invariance(
        system, W[:, 1], np.zeros(2), ["m3", "I3c"], params=par, inputs=REST, **grid
    )
    assert res.parameters["m3"] == pytest.approx(m3, rel=1e-12)
    assert res.parameters["I3c"] + par["I1c"] == pytest.approx(total, rel=1e-10)
    assert res.max_error < 1e-12 and res.errors.shape == (35, 1)


def test_step3_section_va_m3():
    """The section V-A parameters: m3 of eq. 24 = 0.1 kg (REFERENCE) from m3 = 0.3 kg,
    with I1c + I3c fixed at eq. 20."""
    par = dict(pantograph.section_va_parameters(1), k_cub=0.0)
    W = pantograph.modal_matrix_eq22(1.0)
    res = match_invariance(
        pantograph.build(),
        W[:, 1],
        np.zeros(2),
        ["m3"],
        params=par,
        inputs=REST,
        z=np.linspace(-0.6, 0.6, 7),
        zd=[-3.0, 0.0, 3.0],
        start={"m3": 0.3},
    )
    assert res.parameters["m3"] == pytest.approx(pantograph.REFERENCE["m3"]["value"], abs=1e-12)


def test_unmatchable_design_is_reported(tsl):
    """Only k2 free with m_l = 0.05 kg fixed: eq. 8 has a positive minimum (the leg mass
    couples the modes), reported as stalled or max_iterations with the best point; a
    MatchingError by default."""
    kw = dict(params={"m_l": 0.05}, start={"k2": 3.0}, max_iter=30)
    with pytest.raises(MatchingError) as info:
        match_design(tsl, ["k2"], CONFIGS, **kw)
    res = info.value.result
    assert res.status in ("stalled", "max_iterations")
    assert res.max_error > 1e-3 and res.objective[-1] <= res.objective[0]
    assert match_design(tsl, ["k2"], CONFIGS, throw=False, **kw).status == res.status


def test_design_bad_input(tsl):
    with pytest.raises(ModelError, match="m_ll"):
        match_design(tsl, ["m_ll"], CONFIGS)
    with pytest.raises(ModelError, match="distinct"):
        match_design(tsl, ["k2", "k2"], CONFIGS)
    with pytest.raises(ModelError, match="lower"):
        match_design(tsl, ["k2"], CONFIGS, bounds={"k2": (3.0, 1.0)})
    with pytest.raises(ModelError, match="desired"):
        match_design(tsl, ["k2"], CONFIGS, desired=np.eye(3))
    with pytest.raises(ModelError, match="configuration"):
        match_design(tsl, ["k2"], [])


def test_design_result_plot_and_save(tsl, tmp_path):
    res = match_design(
        tsl, ["m_l", "k2"], CONFIGS[:3], start={"m_l": 0.05, "k2": 2.5}, bounds={"m_l": (0.0, None)}
    )
    res.plot(tmp_path / "design.png")
    assert (tmp_path / "design.png").stat().st_size > 10_000
    assert '"free": [' in res.save(tmp_path / "design.json").read_text()
    assert math.isfinite(res.max_error)

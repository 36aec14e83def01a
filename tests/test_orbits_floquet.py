"""Fixed points and Floquet multipliers: SLIP across alpha0 checked by long forward
simulations (acceptance 2), the compass-gait nominal gait, retraction sweep and two-step
deadbeat gait (acceptance 3), trivial multipliers of every kind, the monodromy matrix."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from eigengait.orbits import (
    NewtonOptions,
    OrbitError,
    PoincareMap,
    classify,
    find_fixed_point,
    floquet_multipliers,
    monodromy_matrix,
)
from eigengait.robots import compass_gait, lls, rigid_slip, slip
from eigengait.sim import simulate
from helpers import assert_close_scaled

E0 = 80.0 * (0.5 * 5.0**2 + 9.81 * 1.0)  # apex at 1 m and 5 m/s


@pytest.fixture(scope="module")
def slip_map():
    return PoincareMap(slip.build(), "apex", guess={"y": 1.0, "vx": 5.0, "vy": 0.0})


@pytest.fixture(scope="module")
def cg_map():
    return PoincareMap(
        compass_gait.build(),
        "heelstrike",
        guess={"theta": 0.1534, "thetad": -0.1561},
        coordinates=("theta", "thetad"),
        t_max=8.0,
    )


def _slip_fixed_point(pm, deg, guess=None):
    return find_fixed_point(pm, guess, params={"alpha0": np.radians(deg)}, fix={"energy": E0})


@pytest.mark.parametrize(
    ("deg", "stable"), [(67.0, True), (68.0, True), (69.0, False), (70.0, False)]
)
def test_slip_verdict_matches_long_simulation(slip_map, deg, stable):
    """A stable fixed point attracts a perturbed start over 40 strides, an unstable one
    does not (the perturbation keeps the energy: a different apex height)."""
    fp = _slip_fixed_point(slip_map, deg)
    assert fp.converged and fp.residual < 1e-9
    fl = floquet_multipliers(slip_map, fp)
    assert fl.stable is stable
    assert [t.reason for t in fl.trivial] == ["conserved energy"]
    assert fl.nontrivial.size == 1 and abs(fl.nontrivial[0].imag) < 1e-12
    if not stable:
        assert fl.instability == "flip" and fl.nontrivial[0].real < -1
    # long forward simulation with the same energy from y* + 5 mm
    y0 = fp.z[0] + 0.005
    vx0 = np.sqrt(2 * (E0 / 80 - 9.81 * y0))
    z, p = np.array([y0, vx0]), fp.params
    d0 = abs(y0 - fp.z[0])
    dist = []
    for _ in range(40):
        r = slip_map.evaluate(z, p, throw=False)
        if not r.reached:
            dist.append(np.inf)
            break
        z = r.z
        dist.append(abs(z[0] - fp.z[0]))
    if stable:
        assert dist[-1] < 1e-3 * d0, f"not attracted: {dist[-1]:.3g}"
    else:
        assert max(dist) > 10 * d0, f"unstable point attracted: {max(dist):.3g}"
    # the same with the event-by-event simulator (independent of the return-map code)
    traj = simulate(
        slip_map.system,
        {"y": y0, "vx": vx0, "vy": 0.0},
        params=p,
        mode="flight",
        until="apex",
        t_max=2.0,
        dense=False,
    )
    assert traj.final_state[1] == pytest.approx(slip_map.evaluate([y0, vx0], p).z[0], abs=1e-9)


def test_slip_no_fixed_point_at_flat_angles(slip_map):
    """At 62 deg (and this energy) no gait exists: Newton fails with the best iterate and
    the reason, or with throw=False returns them."""
    with pytest.raises(OrbitError) as info:
        _slip_fixed_point(slip_map, 62.0)
    err = info.value
    assert err.status == "not_converged" and "best iterate" in str(err)
    fp = err.partial
    assert not fp.converged and fp.residual > 1e-3 and fp.message
    fp2 = find_fixed_point(
        slip_map,
        params={"alpha0": np.radians(62)},
        fix={"energy": E0},
        options=NewtonOptions(max_iter=3),
        throw=False,
    )
    assert fp2.status in ("max_iter", "line_search_failed") and fp2.iterations <= 3


def test_slip_monodromy_has_the_flow_multiplier(slip_map):
    fp = _slip_fixed_point(slip_map, 67.0)
    mono = monodromy_matrix(slip_map, fp)
    assert mono.coordinates == ("y", "vx", "vy")
    assert mono.flow_residual < 1e-7  # M f = f: the flow direction
    fl = floquet_multipliers(slip_map, fp)
    mu = mono.multipliers
    # {1 (flow), 1 (energy), lambda}: the pair at 1 is a Jordan block (splits ~ sqrt(eps))
    assert np.sum(np.abs(mu - 1) < 1e-4) == 2
    other = mu[np.abs(mu - 1) >= 1e-4]
    assert_close_scaled(other.real, fl.nontrivial.real, 1e-6, "monodromy vs return map")


def test_compass_gait_nominal_gait(cg_map):
    """Spec B2: theta = 0.1534, thetad = -0.1561, step time 3.853 s. T_lc defaults to the
    computed step time of the gait that starts at theta = phi_lc / 2 (3.8550 s, within the
    rounding of the printed theta), so the swing line passes the nominal heel strike and
    the gait is the same for every phid."""
    from eigengait.papers.book.compass_gait import nominal_gait

    nom = nominal_gait(cg_map)
    assert nom.free["T_lc"] == pytest.approx(compass_gait.NOMINAL_STEP_TIME, abs=1e-9)
    assert nom.z[1] == pytest.approx(-0.1561, abs=5e-5)
    # closed form of the passive gait: thetad-^2 sin^2(phi) = 4 sin(theta0) sin(gamma)
    th, g = 0.1534, 0.004
    closed = -np.sqrt(4 * np.sin(th) * np.sin(g)) / np.sin(2 * th) * np.cos(2 * th)
    assert nom.z[1] == pytest.approx(closed, abs=1e-9)
    for phid in (-0.05, -0.1, -0.15, 0.0):
        fp = find_fixed_point(cg_map, params={"phid": phid}, options=NewtonOptions(tol=1e-12))
        assert fp.residual < 1e-9 and not fp.held  # heel strike loses energy: nothing held
        assert np.abs(fp.z - nom.z).max() < 1e-9
        assert fp.period == pytest.approx(nom.free["T_lc"], abs=1e-9)


def test_compass_gait_stability_over_retraction(cg_map):
    """Moderate retraction is stable; fast retraction loses stability by a flip, forward
    swing by a multiplier through +1; phid = 0 has a structural zero multiplier."""
    expect = {
        0.05: ("unstable", "fold"),
        0.0: ("stable", None),
        -0.1: ("stable", None),
        -0.15: ("stable", None),
        -0.25: ("unstable", "flip"),
    }
    for phid, (cls, kind) in expect.items():
        fl = floquet_multipliers(cg_map, find_fixed_point(cg_map, params={"phid": phid}))
        assert (fl.classification, fl.instability) == (cls, kind), phid
    fl0 = floquet_multipliers(cg_map, find_fixed_point(cg_map, params={"phid": 0.0}))
    assert [t.reason for t in fl0.trivial] == ["dimension lost at the section or in contact"]
    assert fl0.nontrivial[0].real == pytest.approx(0.9088, abs=1e-4)


def test_compass_gait_two_step_deadbeat(cg_map):
    """Two different retraction speeds: phid = 0 then phid2 chosen so that the two-step
    map is nilpotent (both multipliers zero: a two-step deadbeat gait)."""
    two = PoincareMap(
        cg_map.system,
        "heelstrike",
        guess={"theta": 0.1534, "thetad": -0.1561},
        coordinates=("theta", "thetad"),
        steps=2,
        step_params=[{"phid": 0.0}, {}],
        t_max=8.0,
    )

    def trace(phid2):
        return np.trace(find_fixed_point(two, params={"phid": phid2}).jacobian)

    phid2 = brentq(trace, -0.3, -0.05, xtol=1e-12)
    assert phid2 == pytest.approx(-0.12480, abs=1e-4)
    fp = find_fixed_point(two, params={"phid": phid2})
    A = fp.jacobian
    assert np.abs(A @ A).max() < 1e-9 * np.abs(A).max() ** 2  # nilpotent
    fl = floquet_multipliers(two, fp)
    assert fl.stable and fl.spectral_radius == 0.0 and len(fl.trivial) == 2
    assert fp.period == pytest.approx(2 * compass_gait.NOMINAL_STEP_TIME, abs=1e-9)


def test_lls_trivial_multipliers_and_cop():
    """Energy and the planar rotation give multipliers 1, the foot placement two zeros;
    the centre of pressure behind the centre of mass stabilises, ahead destabilises."""
    pm = PoincareMap(lls.build(), "left_touchdown", guess=lls.NOMINAL_TOUCHDOWN, t_max=1.0)
    rho = {}
    for b2 in (-0.001, 0.001):  # the chapter's d2: fore-aft
        fp = find_fixed_point(pm, params={"b2": b2}, fix={"speed": 0.225, "theta": 0.0})
        fl = floquet_multipliers(pm, fp, symmetries=[lls.rotation_generator(fp.state_dict())])
        reasons = sorted(t.reason for t in fl.trivial)
        assert reasons == [
            "conserved energy",
            "dimension lost at the section or in contact",
            "dimension lost at the section or in contact",
            "symmetry of the model",
        ]
        assert fl.nontrivial.size == 2
        rho[b2] = fl.spectral_radius
    assert rho[-0.001] < 1 < rho[0.001]
    assert rho[-0.001] == pytest.approx(0.7426, abs=1e-3)


def test_rigid_slip_gait_is_periodic_for_every_gain():
    """Spec M6: the nominal gait (symmetric stance) is a fixed point for every c; only its
    multipliers change. c = 1, c2 = 0 is unstable; c = 0.2 with the pitch term is stable."""
    pm = PoincareMap(rigid_slip.build(), "touchdown", guess=rigid_slip.NOMINAL_TOUCHDOWN, t_max=1.0)
    fp = find_fixed_point(pm, fix={"speed": 0.25, "beta": 1.2})
    assert_close_scaled(
        fp.z, pm.reduce(pm.embed(pm.reduce(pm.base))), 1e-8, "NOMINAL_TOUCHDOWN is the fixed point"
    )
    radius = {}
    for c, c2 in ((1.0, 0.0), (0.5, 0.0), (0.2, 0.2), (0.1, 0.2)):
        p = pm.param_vector({"c": c, "c2": c2})
        ret = pm.evaluate(fp.z, p)
        assert np.abs(ret.z - fp.z).max() < 1e-9, (c, c2)
        fl = floquet_multipliers(pm, fp.z, p, families=1)
        radius[(c, c2)] = fl.spectral_radius
    assert radius[(1.0, 0.0)] == pytest.approx(5.285, abs=5e-3)
    assert radius[(0.5, 0.0)] == pytest.approx(2.140, abs=5e-3)
    assert radius[(0.2, 0.2)] < 0.95 and radius[(0.1, 0.2)] < 0.95


@pytest.mark.parametrize(
    ("mu", "expected"),
    [
        ([0.5, -0.3], (True, "stable", None)),
        ([-1.2, 0.1], (False, "unstable", "flip")),
        ([1.5], (False, "unstable", "fold")),
        ([0.9 + 0.6j, 0.9 - 0.6j], (False, "unstable", "neimark_sacker")),
        ([1.0 + 1e-9], (False, "marginal", None)),
        ([], (True, "stable", None)),
    ],
)
def test_classify(mu, expected):
    assert classify(np.array(mu, dtype=complex)) == expected

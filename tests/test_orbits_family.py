"""Gait families by pseudo-arclength continuation with fold and flip detection
(acceptance 4): SLIP in energy and in alpha0, the compass gait in the retraction speed,
the rigid-body SLIP over touchdown speed under the touchdown-angle law for several c."""

from __future__ import annotations

import numpy as np
import pytest

from eigengait.errors import ModelError
from eigengait.orbits import (
    ContinuationOptions,
    PoincareMap,
    continue_gait_family,
    find_fixed_point,
    floquet_multipliers,
    join_families,
)
from eigengait.robots import compass_gait, lls, rigid_slip, slip

E0 = 80.0 * (0.5 * 5.0**2 + 9.81 * 1.0)


@pytest.fixture(scope="module")
def slip_start():
    pm = PoincareMap(slip.build(), "apex", guess={"y": 1.0, "vx": 5.0, "vy": 0.0})
    return pm, find_fixed_point(pm, fix={"energy": E0})


def _kinds(fam):
    return [(b.kind, b.parameter) for b in fam.bifurcations]


def test_slip_family_in_energy(slip_start):
    """At alpha0 = 68 deg the gait loses stability by a flip as the energy (speed) rises,
    and the family folds back at low energy."""
    pm, fp = slip_start
    up = continue_gait_family(pm, fp, "energy", (1200, 3000), fix={"energy": E0}, direction=1)
    down = continue_gait_family(pm, fp, "energy", (1200, 3000), fix={"energy": E0}, direction=-1)
    assert up.status == down.status == "range_left"
    ((kind, where),) = _kinds(up)
    assert kind == "flip" and where == pytest.approx(1996.4, abs=2.0)
    assert up.stable[0] and not up.stable[-1]
    assert ("fold", pytest.approx(1587.5, abs=2.0)) in _kinds(down)
    # every family point is a fixed point with the stated stability
    i = len(up.values) // 2
    fl = floquet_multipliers(pm, up.Z[i], up.params[i])
    assert fl.stable == up.stable[i]
    assert abs(pm.evaluate(up.Z[i], up.params[i]).z - up.Z[i]).max() < 1e-8
    energy = 80 * (0.5 * up.Z[:, 1] ** 2 + 9.81 * up.Z[:, 0])
    assert np.abs(energy - up.values).max() < 1e-6 * E0


def test_slip_family_in_alpha0(slip_start):
    """Spec/acceptance 2, 4: fixed points exist from a fold near 66.3 deg; stable up to a
    flip near 68.8 deg; the family ends near 70.8 deg where the flight phase vanishes."""
    pm, fp = slip_start
    lo, hi = np.radians(60), np.radians(75)
    up = continue_gait_family(pm, fp, "alpha0", (lo, hi), fix={"energy": E0}, direction=1)
    down = continue_gait_family(pm, fp, "alpha0", (lo, hi), fix={"energy": E0}, direction=-1)
    assert [k for k, _ in _kinds(up)] == ["flip"]
    assert np.degrees(up.bifurcations[0].parameter) == pytest.approx(68.82, abs=0.05)
    assert up.status == "step_too_small"  # grazing: apex height -> touchdown height
    assert np.degrees(up.values[-1]) == pytest.approx(70.84, abs=0.05)
    folds = [p for k, p in _kinds(down) if k == "fold"]
    assert len(folds) == 1 and np.degrees(folds[0]) == pytest.approx(66.31, abs=0.05)
    both = join_families(down, up)
    assert both.values.size == up.values.size + down.values.size - 1
    assert {b.kind for b in both.bifurcations} == {"fold", "flip"}
    assert both.stable[np.argmin(np.abs(both.values - np.radians(67.5)))]


def test_compass_gait_family_in_retraction_speed():
    pm = PoincareMap(
        compass_gait.build(),
        "heelstrike",
        guess={"theta": 0.1534, "thetad": -0.1561},
        coordinates=("theta", "thetad"),
        t_max=8.0,
    )
    fp = find_fixed_point(pm, params={"phid": -0.1})
    opts = ContinuationOptions(step=0.05, max_step=0.3)
    up = continue_gait_family(pm, fp, "phid", (-0.3, 0.1), direction=1, options=opts)
    down = continue_gait_family(pm, fp, "phid", (-0.3, 0.1), direction=-1, options=opts)
    ((k_up, p_up),), ((k_dn, p_dn),) = _kinds(up), _kinds(down)
    # mu through +1 at 0.00858 and -1 at -0.18455 (brentq in papers.book.compass_gait);
    # the family's interpolated detections are within 2e-3
    assert k_up == "branch" and p_up == pytest.approx(0.0086, abs=2e-3)
    assert k_dn == "flip" and p_dn == pytest.approx(-0.1846, abs=2e-3)
    assert np.ptp(up.Z[:, 0]) < 1e-9  # the same gait for every phid
    assert up.stats["map_jacobians"] >= len(up.values)


@pytest.mark.parametrize(
    ("c", "expected"),
    [
        (0.5, [("branch", 0.2752), ("branch", 0.4513)]),
        (0.2, [("neimark_sacker", 0.4269)]),
    ],
)
def test_rigid_slip_family_under_the_touchdown_angle_law(c, expected):
    """The same gait family (speed, beta = 1.2) for every gain; at c = 0.5 a multiplier
    crosses +1 twice (a stable window of the SLIP mode), at c = 0.2 with the pitch term
    the gaits are stable up to a Neimark-Sacker point."""
    pm = PoincareMap(rigid_slip.build(), "touchdown", guess=rigid_slip.NOMINAL_TOUCHDOWN, t_max=1.0)
    fix = {"speed": 0.25, "beta": 1.2}
    fp = find_fixed_point(pm, params={"c": c, "c2": 0.2}, fix=fix)
    fam = continue_gait_family(
        pm,
        fp,
        "speed",
        (0.2, 0.45),
        fix=fix,
        direction=1,
        floquet={"families": 1},
        options=ContinuationOptions(step=0.05, max_step=0.5),
    )
    assert fam.status == "range_left"
    got = _kinds(fam)
    assert [k for k, _ in got] == [k for k, _ in expected]
    for (_, p), (_, q) in zip(got, expected, strict=True):
        assert p == pytest.approx(q, abs=3e-3)
    if c == 0.2:
        assert fam.stable[fam.values < 0.42].all()


def test_lls_family_in_the_cop_position():
    """Spec B4: stride-map multipliers against the fore-aft COP offset b2 (the chapter's
    d2; the rotation generator is re-evaluated at every point): a multiplier crosses +1
    exactly where the COP passes the centre of mass; behind it the gait is stable, ahead
    unstable."""
    pm = PoincareMap(lls.build(), "left_touchdown", guess=lls.NOMINAL_TOUCHDOWN, t_max=1.0)
    fix = {"speed": 0.225, "theta": 0.0}
    fp = find_fixed_point(pm, params={"b2": -0.002}, fix=fix)
    fam = continue_gait_family(
        pm,
        fp,
        "b2",
        (-0.003, 0.003),
        fix=fix,
        direction=1,
        floquet={"symmetries": [lls.rotation_generator]},
        options=ContinuationOptions(step=0.05, max_step=0.3),
    )
    ((kind, where),) = _kinds(fam)
    assert kind == "branch" and abs(where) < 2e-5
    assert fam.stable[fam.values < -1e-4].all() and not fam.stable[fam.values > 1e-4].any()


def test_continuation_rejects_bad_input(slip_start):
    pm, fp = slip_start
    with pytest.raises(ModelError, match="unknown parameter"):
        continue_gait_family(pm, fp, "stiffness", (1, 2))
    with pytest.raises(ModelError, match="not a fixed point"):
        continue_gait_family(pm, fp, "k", (1e4, 3e4), fix={"energy": E0 + 50})
    with pytest.raises(ModelError, match="direction"):
        continue_gait_family(pm, fp, "k", (1e4, 3e4), fix={"energy": E0}, direction=0)

"""Acceptance 3 and Definitions 1-2 of the eigenmodes paper: the nonlinear eigenvector
test (eq. 7) and the simulation check of the set W, on the pantograph of section V-A
(Fig. 4: case 1 matched, case 2 with alpha 1.5 times eq. 21) and the two-segment leg."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eigengait.errors import ModelError
from eigengait.modes import eigenvector_residual, mode_distance, simulate_on_mode
from eigengait.robots import pantograph_leg as pantograph
from eigengait.robots import two_segment_leg as two_seg
from eigengait.sim import simulate
from eigengait.viz.modes_plots import plot_modal_invariance

W22 = pantograph.modal_matrix_eq22(1.0)
Q0 = W22 @ np.array(pantograph.Z_EQ)  # the 30 deg equilibrium of case 1, on z1 = 0
GRID = dict(z=np.linspace(-0.6, 0.6, 13), zd=np.linspace(-4.0, 4.0, 9))


@pytest.fixture(scope="module")
def fig4():
    """Section V-A: start 15 deg below the equilibrium on the radial mode (Delta z = -15
    deg along w = W[:, 1]), at rest, no damping, 3.3 s (ten radial periods)."""
    out = {}
    for case in (1, 2):
        system = pantograph.build(case=case)
        out[case] = simulate_on_mode(
            system, W22[:, 1], Q0, math.radians(-15.0), t_final=3.3, W=W22, label=f"case {case}"
        )
    return out


def test_fig4_case1_stays_on_the_radial_mode(fig4):
    """Case 1: z1 = zd1 = 0 to 1e-8 over 3.3 s, distance from W (Definition 2) below 1e-8,
    a straight line in (q1, q2) (second/first singular value < 1e-8), and the radial
    coordinate really oscillates (amplitude 15 deg, ten bottom events)."""
    traj, d = fig4[1]
    assert np.abs(d.z[:, 0]).max() < 1e-8
    assert np.abs(d.zd[:, 0]).max() < 1e-8
    assert d.max_distance < 1e-8
    assert d.straightness < 1e-8
    assert np.ptp(d.z[:, 1]) > math.radians(25.0)
    assert len(traj.events) >= 9


def test_fig4_case2_leaves_it_by_orders_of_magnitude(fig4):
    """Case 2: the same start leaves the mode: max |z1| and the distance from W exceed
    the case-1 bound 1e-8 by more than 1e5 (paper: "a fully coupled motion")."""
    _, d1 = fig4[1]
    _, d2 = fig4[2]
    assert np.abs(d2.z[:, 0]).max() > 1e5 * 1e-8
    assert d2.max_distance > 1e5 * max(d1.max_distance, 1e-8)
    assert d2.straightness > 0.05


def test_fig4_figure(fig4, tmp_path):
    """Both cases as one Fig. 4-style figure: (q1, q2) paths, z_i vs zd_i, distance."""
    path = tmp_path / "fig4.png"
    fig = plot_modal_invariance([fig4[1][1], fig4[2][1]], path)
    assert path.stat().st_size > 30_000
    assert len(fig.axes) == 6


def test_definition1_residual_case1_zero_case2_not():
    """Eq. 7 on a 13 x 9 grid of (z, zd) along the radial mode: residual below 1e-12 N m
    for case 1 (q0 the equilibrium: equilibrium residual < 1e-12); above 1e-2 N m for
    case 2. The polar mode W[:, 0] is not invariant with gravity (the trunk falls)."""
    r1 = eigenvector_residual(pantograph.build(case=1), W22[:, 1], Q0, **GRID)
    assert r1.residual.shape == (13, 9)
    assert r1.max_residual < 1e-12 and r1.equilibrium_residual < 1e-12
    r2 = eigenvector_residual(pantograph.build(case=2), W22[:, 1], Q0, **GRID)
    assert r2.max_residual > 1e-2 and r2.max_relative > 1e-2
    polar = eigenvector_residual(pantograph.build(case=1), W22[:, 0], Q0, **GRID)
    assert polar.max_residual > 1e-2


def test_definition1_two_segment_leg_matched_vs_not():
    """The matched two-segment leg (m_l = 0, k1 = k2, no gravity): the radial column of
    eq. 12 is a nonlinear eigenvector through the spring rest (eq. 7 residual < 1e-12),
    not with m_l = 0.05 kg (> 1e-4). The polar column is one only at rest (zd = 0: the
    modal inertia and elastic force are decoupled, eqs. 18-19), but a polar velocity
    drives the radial mode by the centrifugal force (Remark 2: the coupling is
    unidirectional), so its residual is large for zd != 0."""
    system = two_seg.build(gravity=False)
    q0 = np.array(two_seg.THETA_REST)
    W = two_seg.MODAL_MATRIX_EQ12
    grid = dict(z=np.linspace(-0.4, 0.4, 9), zd=np.linspace(-3, 3, 7))
    radial = eigenvector_residual(system, W[:, 0], q0, params={"m_l": 0.0}, **grid)
    assert radial.max_residual < 1e-12
    bad = eigenvector_residual(system, W[:, 0], q0, params={"m_l": 0.05}, **grid)
    assert bad.max_residual > 1e-4
    polar = eigenvector_residual(system, W[:, 1], q0, params={"m_l": 0.0}, **grid)
    assert polar.residual[:, 3].max() < 1e-12  # zd = 0
    assert polar.residual[:, 0].min() > 1e-4  # zd = -3 rad/s


def test_mode_distance_of_a_given_trajectory():
    """mode_distance on a run from simulate: zero at the start on W and growing off W."""
    system = two_seg.build(gravity=False)
    q0 = np.array(two_seg.THETA_REST)
    w = two_seg.MODAL_MATRIX_EQ12[:, 0]
    q = q0 + w * 0.2
    traj = simulate(system, {"q1": q[0], "q2": q[1]}, params={"m_l": 0.05}, t_final=0.5)
    d = mode_distance(traj, w, q0, W=two_seg.MODAL_MATRIX_EQ12)
    assert d.distance_q[0] < 1e-15 and d.distance_q.max() > 1e-4
    np.testing.assert_allclose(d.amplitude[0], 0.2 * 1.0, rtol=1e-12)
    assert d.to_dict()["kind"] == "ModeDistance"


def test_invariance_bad_input():
    system = two_seg.build()
    with pytest.raises(ModelError, match="entries"):
        eigenvector_residual(system, [1.0, 0.0, 0.0], [0.0, 0.0], z=[0.0], zd=[0.0])
    with pytest.raises(ModelError, match="nonzero"):
        eigenvector_residual(system, [0.0, 0.0], [0.0, 0.0], z=[0.0], zd=[0.0])

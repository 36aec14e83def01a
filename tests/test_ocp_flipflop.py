"""The periodic flip-flop of spec B5 (ocp/flipflop.py): the OCP's structure and guess, the
monodromy matrix of the hybrid return map against finite differences (spec M2), and (slow)
the periodic solution, its event-exact replay, its spectrum and the stability
optimisation (spec M3; issue 7, acceptance 5)."""

from __future__ import annotations

import numpy as np
import pytest

from eigengait import robots
from eigengait.errors import ModelError
from eigengait.ocp import flipflop as ff
from eigengait.ocp.problems import get_problem
from eigengait.sim import SimOptions, simulate

SPEC = robots.module("flipflop").SPEC_STATE


@pytest.fixture(scope="module")
def ocp():
    return ff.periodic_flipflop_ocp(intervals=6)


def test_ocp_phases_links_and_periodicity(ocp):
    assert [ph.mode for ph in ocp.phases] == ["flight", "stance", "flight"]
    assert [ph.link.name for ph in ocp.phases[:2]] == ["touchdown", "liftoff"]
    assert ocp.phases[2].link is None
    # the period: 0.15 s of contact and 0.15 s of flight (cut one interval after liftoff)
    assert sum(ph.duration for ph in ocp.phases) == pytest.approx(0.3)
    assert ocp.phases[1].duration == pytest.approx(0.15)
    assert set(ocp.periodicity.states) == set(ocp.system.state_names) - {"x_b", "x_foot"}
    assert ocp.static_names == ff.COEFFICIENTS and len(ff.COEFFICIENTS) == 18


def test_guess_starts_the_contact_at_the_spec_values(ocp):
    guess = ff.spec_guess(ocp)
    guess.check(ocp)
    names = ocp.system.state_names
    x_td = guess.x[1][0]
    for name in ("y_b", "phi_b", "phi_l", "phi_a", "xd_b", "phid_a"):
        assert x_td[names.index(name)] == pytest.approx(SPEC[name])
    # the two flight guesses meet at the period cut, so the guess is periodic there
    assert np.allclose(guess.x[0][0], guess.x[2][-1])


def test_too_coarse_mesh_is_a_readable_error():
    with pytest.raises(ModelError, match="intervals must be an integer >= 2"):
        ff.periodic_flipflop_ocp(intervals=1)


def test_unknown_problem_setting_is_a_readable_error():
    spec = get_problem("flipflop")
    assert "intervals" in spec.defaults
    from eigengait.ocp.problems import run_problem

    with pytest.raises(ModelError, match="setting"):
        run_problem("flipflop", nope=1)


def test_monodromy_matrix_matches_finite_differences():
    """Spec M2: the exact Jacobian of the liftoff-to-liftoff map (sensitivities chained
    through the touchdown impact with its swap and through the liftoff) against central
    differences of the full return map, at the passive motion from the spec's values."""
    system = robots.get("flipflop")
    tr = simulate(system, SPEC, mode="stance", until="liftoff", t_max=1.0)
    pmap = ff.liftoff_map({}, tr.final_state)
    z = pmap.reduce(tr.final_state)
    exact = pmap.jacobian(z).A
    fd = pmap.jacobian_fd(z).A
    scale = np.abs(exact).max()
    assert np.abs(exact - fd).max() < 1e-5 * scale


@pytest.fixture(scope="module")
def periodic():
    return ff.solve_periodic_flipflop(intervals=20, steps=3)


@pytest.mark.slow
def test_periodic_solution_closes_and_has_a_spectrum(periodic):
    sol = periodic.solution
    assert sol.success
    assert sol.durations[1] == pytest.approx(0.15)
    # the transcription's replay with the event-exact simulator
    assert periodic.replay.periodicity_error < 1e-3
    # the exact periodic solution of the feed-forward closes to Newton's tolerance
    fp = periodic.fixed_point
    assert fp.period == pytest.approx(0.3, abs=1e-3)
    system = robots.get("flipflop")
    x0 = fp.state
    run = simulate(
        system,
        x0,
        params=periodic.params,
        mode="flight",
        until="liftoff",
        t_max=1.0,
        options=SimOptions(rtol=1e-12, atol=1e-12),
    )
    back = periodic.pmap.reduce(run.final_state)
    keep = [i for i, n in enumerate(periodic.pmap.coordinates) if n != "x_b"]
    assert np.abs(back[keep] - fp.z[keep]).max() < 1e-6
    mult = periodic.floquet.nontrivial
    assert periodic.floquet.spectral_radius == pytest.approx(np.abs(mult).max())


@pytest.mark.slow
def test_monodromy_at_the_periodic_solution_matches_finite_differences(periodic):
    pmap, fp = periodic.pmap, periodic.fixed_point
    exact = pmap.jacobian(fp.z).A
    fd = pmap.jacobian_fd(fp.z).A
    assert np.abs(exact - fd).max() < 1e-5 * np.abs(exact).max()
    mu = np.sort(np.abs(np.linalg.eigvals(exact)))[::-1]
    assert mu[0] == pytest.approx(periodic.floquet.spectral_radius, rel=1e-6)


@pytest.mark.slow
def test_stability_optimisation_lowers_the_spectral_radius(periodic):
    stab = ff.optimise_stability(
        periodic, max_evaluations=20, restarts=0, amplitude=2e-3, samples=4, max_steps=5
    )
    opt = stab.optimum
    assert opt.initial.spectral_radius == pytest.approx(periodic.floquet.spectral_radius)
    assert opt.optimum.spectral_radius < opt.initial.spectral_radius
    assert 0.285 <= opt.optimum.fixed_point.period <= 0.315  # the motion-type bound
    for name in opt.free:
        lo, hi = ff._box(name, periodic.params[name], 0.3)  # the default spread
        assert lo <= opt.values[name] <= hi
    assert stab.before.fell.size == stab.after.fell.size == 4


@pytest.mark.slow
def test_cli_json(capsys):
    import json

    from eigengait.cli.main import main

    code = main(["ocp", "flipflop", "--set", "intervals=10,steps=3", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc["status"] == "Solve_Succeeded"
    assert doc["period"] == pytest.approx(0.3, abs=1e-3)
    assert doc["spectral_radius"] > 0 and doc["fixed_point"]["residual"] < 1e-6


def test_stored_stable_design_is_open_loop_stable():
    """The design found by the documented stability optimisation (docs/ocp-flipflop.md,
    third run), re-analysed from the model: a periodic flip-flop near 0.3 s whose
    monodromy spectrum lies inside the unit circle (exact Jacobian checked against
    finite differences), and small perturbations die out in open loop."""
    from eigengait.ocp.stability_robustness import perturbed_runs

    pmap, fp, fl = ff.stable_flipflop()
    assert fp.residual < 1e-9
    assert 0.285 <= fp.period <= 0.315
    assert fl.spectral_radius == pytest.approx(0.93196, abs=1e-4)  # docs/ocp-flipflop.md
    assert fl.spectral_radius < 1.0 and fl.stable
    fd = pmap.jacobian_fd(fp.z).A
    assert np.abs(fp.jacobian - fd).max() < 1e-5 * np.abs(fp.jacobian).max()
    # 0.1 % of every coordinate: no falls, and after a transient growth (the monodromy
    # matrix is non-normal: up to 3x within 10 periods) every run has decayed by 60 periods
    runs = perturbed_runs(pmap, fp, 1e-3, samples=6, max_steps=60, seed=1)
    assert not runs.fell.any()
    assert np.all(runs.distances[:, -1] < 0.15 * runs.distances[:, 0])

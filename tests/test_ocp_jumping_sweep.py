"""Issue 7, acceptance 2 at the paper's size (Stratmann et al. 2017, sections III-B and
IV-B): the 8-jump constant-``alpha`` optimum on the reference mesh, its event-exact
replay, the 18-value fixed-``alpha`` sweep and the ``alpha(t)`` variant, all from one
:func:`eigengait.papers.oja_sweep.oja_reference` run (about 15 CPU minutes: slow).

What is asserted is what the optimisation itself guarantees or the paper states
qualitatively; the paper's heights (4.77 cm, 1.82-4.78 cm) depend on its CAD inertias
and are compared in docs/ocp.md, not here.
"""

from __future__ import annotations

import numpy as np
import pytest

from eigengait.ocp import MultipleShooting
from eigengait.ocp.jumping import REFERENCE_STEPS, THETA_MAX, reference_setup
from eigengait.papers.oja_sweep import oja_reference

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ref():
    return oja_reference(
        jumps=8,
        n=18,
        setup=reference_setup(8),
        method=MultipleShooting(REFERENCE_STEPS),
        log=print,  # progress with pytest -s
    )


def test_reproduction_rows_and_figures(ref, tmp_path_factory):
    """The Figs. 1-2 rows and figures of ``eigengait reproduce oja --full``
    from this run (printed with ``pytest -s``; the rows' comparisons with the paper are
    not asserted here)."""
    from eigengait.ocp.plots import plot_jumping
    from eigengait.papers.oja_reference import _fig1_rows, _write_reference, oja_alpha_rows

    out = tmp_path_factory.mktemp("oja_full")
    rows = _fig1_rows(ref["summary"], 8)
    plot_jumping(ref["constant"], str(out / "oja_jumping_fig1.png"), summary=ref["summary"])
    more, figs = oja_alpha_rows(out, ref)
    _write_reference(out / "oja_reference.json", ref)
    for r in rows + more:
        print(f"{r['verdict']}: {r['quantity']}: ours {r['ours']}, paper {r['published']}")
    print("figures in", out)
    assert len(figs) == 2
    for name in ("oja_jumping_fig1.png", "oja_alpha_sweep_fig2a.png", "oja_alpha_t_fig2bc.png"):
        assert (out / name).stat().st_size > 1000
    by = {r["quantity"]: r for r in rows + more}
    # the findings of issue 14 (docs/ocp.md): structure reproduced, heights differ
    assert by["alpha* (constant optimal weight angle)"]["verdict"] == "reproduced"
    assert by["switch of theta_hat to the lowest trunk position"]["verdict"] == "reproduced"
    assert by["fixed-alpha sweep: alpha of the highest jump"]["verdict"] == "reproduced"
    for q in ("limit height of the exponential fit of the peaks", "time constant of the fit",
              "period of the limit cycle"):  # fmt: skip
        assert by[q]["verdict"] == "differs" and "theta0" in by[q]["cause"]


def test_constant_optimum_is_bang_bang_and_converges(ref):
    s = ref["summary"]
    assert ref["constant"].success
    assert abs(s["alpha_over_pi"] - 1.75) < 0.05  # paper: 1.75 pi, weights (1, -1)
    assert s["bang_bang_fraction"] > 0.6
    assert s["stance_sign_changes"][1:] == [1] * 7  # one switch in every later stance
    # one switch per stance, at the lowest trunk position to within one control interval
    assert len(s["switch_times_s"]) == 8
    assert s["switch_to_lowest_point_s"] <= s["stance_interval_s"]
    peaks = np.array(s["peak_heights_cm"])
    assert np.all(np.diff(peaks) > 0)  # rising ...
    assert np.all(np.diff(np.diff(peaks)) < 0)  # ... by ever smaller steps
    assert s["limit_height_cm"] >= peaks[-1]
    assert s["limit_height_cm"] - peaks[-1] < 0.1 * peaks[-1]  # nearly on the limit cycle


def test_replay_agrees_with_the_ocp(ref):
    """The event-exact simulator (adaptive RK45 at 1e-11), fed the optimal
    piecewise-constant controls, follows the OCP (one fixed RK4 step per interval) from
    the first liftoff through the remaining 7 jumps to the final apex, every event within
    1 ms of the OCP's; so does each phase started from its own first node. The replay
    from the initial state is reported, not asserted: the first stance contains a grazing
    arc (F_n near 0 at the top of the pumping) on which the exact dynamics lift off
    between two nodes (docs/ocp.md)."""
    after = ref["replay_after_first_stance"]
    assert after.mismatch < 1e-3
    assert after.event_time_error < 1e-3
    assert ref["replay_restarted"].mismatch < 1e-3


def test_sweep_peaks_at_the_free_optimum(ref):
    sweep, alpha = ref["sweep"], ref["constant"].static("alpha")
    a, h = np.array(sweep["alphas"]), np.array(sweep["heights_cm"])
    assert len(a) == 18
    assert a[0] == pytest.approx(1.1 * np.pi) and a[-1] == pytest.approx(1.95 * np.pi)
    ok = np.isfinite(h)
    # every alpha > 1.5 pi is solved (from the neighbour, or from scratch where that
    # fails); below, the fallbacks do not always converge (at 1 jump on a coarse mesh
    # 1.38 pi stays unsolved from the neighbour, from scratch and from 1.1 pi): printed
    print(sweep["status"])
    assert np.all(ok[a > 1.5 * np.pi]), sweep["status"]
    best = a[np.nanargmax(h)]
    assert abs(best - alpha) <= (a[1] - a[0])  # within one grid spacing of alpha*
    # the free-alpha optimum bounds every fixed-alpha one (same local optimum family)
    assert np.nanmax(h) <= ref["summary"]["final_height_cm"] + 1e-3
    low, high = h[ok & (a < 1.5 * np.pi)], h[ok & (a > 1.5 * np.pi)]
    if low.size:  # the paper: alpha < 1.5 pi always worse
        assert low.max() < high.min()


def test_alpha_t_gains_and_stays_bang_bang(ref):
    tv = ref["alpha_t"]
    assert tv["solution"].success, tv["status"]
    assert tv["gain_percent"] > 0  # alpha(t) contains every constant alpha
    summary = ref["alpha_t_summary"]
    assert summary["bang_bang_fraction"] > 0.5
    stances = [ph for ph in tv["solution"].phases if ph.mode == "stance"]
    assert all(np.all(np.abs(ph.v[:, 0]) <= THETA_MAX + 1e-9) for ph in stances)

"""Stability maps as batches (fast path vs a loop of single fixed-point searches, forward
simulation agreement, datasets) and basins of attraction with the Lyapunov estimate
(acceptance 2 and 5), and the figures of the orbits layer."""

from __future__ import annotations

import json

import numpy as np
import pytest

from eigengait.orbits import (
    PoincareMap,
    basin_of_attraction,
    find_fixed_point,
    floquet_multipliers,
    stability_map,
)
from eigengait.orbits.basin import Basin
from eigengait.orbits.stability_map import CONVERGED, FAILED, StabilityMap
from eigengait.results_io import ResultFileError
from eigengait.robots import compass_gait, slip
from eigengait.viz.orbit_plots import (
    plot_basin,
    plot_gait_family,
    plot_multipliers,
    plot_stability_map,
)

E0 = 80.0 * (0.5 * 5.0**2 + 9.81 * 1.0)


@pytest.fixture(scope="module")
def slip_map():
    return PoincareMap(slip.build(), "apex", guess={"y": 1.0, "vx": 5.0, "vy": 0.0})


@pytest.fixture(scope="module")
def cg():
    pm = PoincareMap(
        compass_gait.build(),
        "heelstrike",
        guess={"theta": 0.1534, "thetad": -0.1561},
        coordinates=("theta", "thetad"),
        t_max=8.0,
    )
    return pm, find_fixed_point(pm, params={"phid": -0.1})


@pytest.fixture(scope="module")
def slip_grid(slip_map):
    ks = np.array([15e3, 20e3, 25e3, 35e3])
    alphas = np.radians([62.0, 66.0, 67.0, 68.0, 69.0, 72.0])
    return stability_map(
        slip_map, ("k", ks), ("alpha0", alphas), fix={"energy": E0}, forward_steps=40
    )


def test_stability_map_equals_single_searches(slip_map, slip_grid):
    sm = slip_grid
    assert sm.status.shape == (6, 4)
    assert sm.found.sum() >= 8 and sm.stable.sum() >= 3 and (sm.found & ~sm.stable).any()
    for j, a in enumerate(sm.y_values):
        for i, k in enumerate(sm.x_values):
            if not sm.found[j, i]:
                continue
            fp = find_fixed_point(
                slip_map, sm.Z[j, i], params={"k": k, "alpha0": a}, fix={"energy": E0}
            )
            assert np.abs(fp.z - sm.Z[j, i]).max() < 1e-8
            fl = floquet_multipliers(slip_map, fp)
            assert fl.stable == sm.stable[j, i]
            assert fl.spectral_radius == pytest.approx(sm.spectral_radius[j, i], rel=1e-6)
    # the 20 kN/m column: the alpha0 sweep of the issue, 67 and 68 deg stable, 69 not
    col = list(sm.x_values).index(20e3)
    assert list(sm.stable[2:5, col]) == [True, True, False]
    assert (sm.status[2:5, col] == CONVERGED).all()


def test_stability_map_agrees_with_forward_simulation(slip_grid):
    assert slip_grid.forward_steps == 40
    assert slip_grid.agreement() == 1.0
    assert (slip_grid.attracts == (slip_grid.stable & slip_grid.found)).all()


def test_stability_map_marks_failures(slip_map):
    # 62 deg with a soft leg has no fixed point; an apex below the touchdown height
    # (start at 0.5 m) never reaches the section
    sm = stability_map(
        slip_map,
        ("k", [10e3]),
        ("alpha0", np.radians([62.0, 67.0])),
        guess=[0.5, 5.0],
        fix={"energy": E0},
    )
    assert sm.status[0, 0] == FAILED and sm.status[1, 0] == FAILED
    assert np.isnan(sm.spectral_radius).all()
    sm2 = stability_map(
        slip_map, ("k", [10e3, 20e3]), ("alpha0", np.radians([67.0])), fix={"energy": E0}
    )
    assert sm2.status[0, 1] == CONVERGED


def test_stability_map_datasets(slip_grid, tmp_path):
    npz = slip_grid.save(tmp_path / "map.npz")
    data = np.load(npz)
    assert (data["stable"] == slip_grid.stable).all()
    assert np.allclose(data["Z"], slip_grid.Z, equal_nan=True)
    doc = json.loads(slip_grid.save(tmp_path / "map.json").read_text())
    assert doc["summary"]["found"] == int(slip_grid.found.sum())
    for suffix in (".json", ".zarr", ".nc", ".npz"):
        back = StabilityMap.load(slip_grid.save(tmp_path / f"again{suffix}"))
        assert back.coordinates == slip_grid.coordinates and back.x_name == slip_grid.x_name
        assert (back.stable == slip_grid.stable).all() and back.stable.dtype == bool
        assert np.array_equal(back.multipliers, slip_grid.multipliers, equal_nan=True)
        assert np.array_equal(back.Z, slip_grid.Z, equal_nan=True), suffix
        assert back.stats == slip_grid.stats and back.forward_steps == slip_grid.forward_steps
    with pytest.raises(ResultFileError, match="holds a StabilityMap, not a Basin"):
        Basin.load(tmp_path / "again.json")
    (tmp_path / "junk.json").write_text("{}")
    with pytest.raises(ResultFileError, match="not an eigengait result file"):
        StabilityMap.load(tmp_path / "junk.json")


def test_compass_gait_basin(cg, tmp_path):
    pm, fp = cg
    basin = basin_of_attraction(
        pm,
        fp,
        {"theta": np.linspace(0.10, 0.20, 11), "thetad": np.linspace(-0.25, -0.05, 11)},
        n_steps=30,
    )
    grid = basin.grid(basin.converged)
    back = Basin.load(basin.save(tmp_path / "basin.zarr"))
    assert back.axes == basin.axes and (back.converged == basin.converged).all()
    assert np.array_equal(back.values[0], basin.values[0]) and back.shape == basin.shape
    assert np.array_equal(back.lyapunov.matrix, basin.lyapunov.matrix)
    assert back.lyapunov.level == basin.lyapunov.level
    assert basin.target == "fixed_point"
    assert 0.3 < basin.fraction() < 0.8 and basin.fell.any()
    # the start next to the fixed point converges; slow starts fall backwards
    i = np.argmin(np.abs(basin.values[0] - fp.z[0]))
    j = np.argmin(np.abs(basin.values[1] - fp.z[1]))
    assert grid[j, i]
    assert basin.grid(basin.fell)[-1, -1]  # theta = 0.2, thetad = -0.05: falls back
    ly = basin.lyapunov
    assert ly is not None and ly.level > 0 and ly.violations > 0
    # the sampled estimate is consistent: points inside decrease v and are in the basin
    inside = basin.Z0[ly.value(basin.Z0) <= ly.level]
    if inside.size:
        Zn, _, ok = pm.batch(inside, fp.params)
        assert ok.all() and (ly.value(Zn) < ly.value(inside)).all()


def test_slip_basin_converges_to_the_periodic_gaits(slip_map):
    fp = find_fixed_point(slip_map, fix={"energy": E0})
    basin = basin_of_attraction(
        slip_map, fp, {"y": np.linspace(0.93, 1.2, 8), "vx": np.linspace(4.6, 5.4, 8)}, n_steps=40
    )
    assert basin.target == "periodic"  # energy picks the gait
    assert basin.converged.any() and basin.fell.any()
    assert basin.lyapunov is not None and basin.lyapunov.basis.shape == (2, 1)
    rnd = basin_of_attraction(
        slip_map, fp, {"y": [0.93, 1.2], "vx": [4.6, 5.4]}, samples=30, n_steps=40, lyapunov=False
    )
    assert rnd.shape is None and rnd.Z0.shape == (30, 2) and rnd.lyapunov is None


def test_figures(slip_grid, cg, tmp_path):
    pm, fp = cg
    fig = plot_stability_map(slip_grid, tmp_path / "map.png", y_scale=180 / np.pi)
    assert (tmp_path / "map.png").stat().st_size > 10_000
    assert len(fig.axes) == 2  # map and colour bar
    basin = basin_of_attraction(
        pm,
        fp,
        {"theta": np.linspace(0.12, 0.18, 5), "thetad": np.linspace(-0.2, -0.1, 5)},
        n_steps=10,
    )
    fig = plot_basin(basin, tmp_path / "basin.png")
    assert any(line.get_label().startswith("Lyapunov") for line in fig.axes[0].lines)
    fig = plot_multipliers(floquet_multipliers(pm, fp), tmp_path / "mu.svg")
    assert (tmp_path / "mu.svg").read_text().startswith("<?xml")
    from eigengait.orbits import continue_gait_family

    fam = continue_gait_family(pm, fp, "phid", (-0.3, 0.1))
    fig = plot_gait_family(fam, tmp_path / "fam.png", coordinate="thetad", names=["cg"])
    assert len(fig.axes) == 3


def test_failed_points_settle_by_simulation():
    """Newton from a far guess fails within 4 iterations; settling by 30 returns from the
    guess and trying again finds the same gaits as Newton from a good guess."""
    from pathlib import Path

    from eigengait import robots
    from eigengait.orbits.newton import NewtonOptions

    model = Path(__file__).resolve().parents[1] / "examples" / "my_hopper.py"
    pm = PoincareMap(robots.get(f"{model}:build"), "apex")
    axes = (("F", [12.0, 16.0]), ("c", [2.0]))
    quick = NewtonOptions(max_iter=4)
    far = stability_map(pm, *axes, guess={"z": 20.0}, options=quick)
    assert not (far.status == CONVERGED).any() and far.stats["settled"] == 0
    settled = stability_map(pm, *axes, guess={"z": 20.0}, options=quick, settle=30)
    good = stability_map(pm, *axes, guess={"z": 1.0})
    assert (settled.status == CONVERGED).all() and settled.stats["settled"] == 2
    assert np.allclose(settled.Z, good.Z, atol=1e-8)

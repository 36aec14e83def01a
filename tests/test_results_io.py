"""Every result that saves has a load: trajectories (with events and sensitivities) and
gait families through JSON, zarr, netCDF and npz, trajectories also as CSV; short reprs."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from eigengait.orbits import PoincareMap, continue_gait_family, find_fixed_point
from eigengait.orbits.continuation import ContinuationOptions, GaitFamily
from eigengait.results_io import ResultFileError, load_result, save_result
from eigengait.robots import bouncing_ball, slip
from eigengait.sim import Trajectory, simulate


@pytest.fixture(scope="module")
def ball_run():
    system = bouncing_ball.build()
    return system, simulate(system, {"z": 1.0}, t_final=1.5, sensitivities=True)


@pytest.mark.parametrize("suffix", [".json", ".zarr", ".nc", ".npz"])
def test_trajectory_round_trip(ball_run, tmp_path, suffix):
    system, traj = ball_run
    back = Trajectory.load(traj.save(tmp_path / f"run{suffix}"), system)
    assert back.system is system and back.mode == traj.mode and back.status == traj.status
    assert np.array_equal(back.t, traj.t) and np.array_equal(back.x, traj.x)
    assert back.events == traj.events and back.t_final == traj.t_final
    assert np.array_equal(back.sensitivities.dxf_dp, traj.sensitivities.dxf_dp)
    assert back.stats == traj.stats


def test_trajectory_csv_and_repr(ball_run, tmp_path):
    _, traj = ball_run
    rows = list(csv.reader(traj.save(tmp_path / "run.csv").open()))
    assert rows[0] == ["t [s]", "mode", "z [m]", "zd [m/s]"]
    assert len(rows) == len(traj.t) + 1 and float(rows[-1][2]) == traj.x[-1, 0]
    text = repr(traj)
    assert text.startswith("Trajectory(bouncing_ball: t_final at t = 1.5 s") and len(text) < 200


def test_load_refuses_what_it_cannot_rebuild(ball_run, tmp_path):
    _, traj = ball_run
    path = traj.save(tmp_path / "run.json")
    with pytest.raises(ResultFileError, match="holds a Trajectory, not a GaitFamily"):
        GaitFamily.load(path)
    with pytest.raises(ResultFileError, match="does not exist"):
        load_result(tmp_path / "nope.zarr")
    forged = path.read_text().replace("eigengait.sim.trajectory:Trajectory", "os:system")
    (tmp_path / "forged.json").write_text(forged)
    with pytest.raises(ResultFileError, match="not one of eigengait's"):
        load_result(tmp_path / "forged.json")
    with pytest.raises(ValueError, match="unknown format"):
        save_result(traj, tmp_path / "run.pkl")
    with pytest.raises(ValueError, match="does not exist"):
        save_result(traj, tmp_path / "no" / "dir" / "run.json")


def test_gait_family_round_trip(tmp_path):
    energy = 80.0 * (0.5 * 5.0**2 + 9.81 * 1.0)  # the apex 1 m high at 5 m/s
    pm = PoincareMap(slip.build(), "apex", guess={"y": 1.0, "vx": 5.0, "vy": 0.0})
    fp = find_fixed_point(pm, fix={"energy": energy})
    fam = continue_gait_family(
        pm,
        fp,
        "energy",
        (1200, 3000),
        fix={"energy": energy},
        options=ContinuationOptions(max_points=5),
    )
    for suffix in (".zarr", ".json"):
        back = GaitFamily.load(fam.save(tmp_path / f"fam{suffix}"))
        assert back.parameter == fam.parameter and back.status == fam.status
        assert np.array_equal(back.multipliers, fam.multipliers, equal_nan=True)
        assert back.multipliers.dtype == fam.multipliers.dtype
        assert back.bifurcations == fam.bifurcations
    assert "array(" in repr(fam) or len(fam.values) <= 6


def test_study_dataset_carries_units_long_names_and_roles(tmp_path, monkeypatch):
    """CF attributes from the model's names and units; diagnostics drawn apart, axes in
    words with units."""
    import shutil
    from pathlib import Path

    from eigengait.report import write_report
    from eigengait.studies import open_results, run_study

    root = Path(__file__).resolve().parents[1]
    shutil.copytree(root / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    text = (tmp_path / "examples" / "my_hopper_study.toml").read_text()
    text = text.replace("n = 4", "n = 2").replace("n = 3", "n = 1")
    text = text.replace(
        'keep = ["stable", "spectral_radius", "period", "z_z"]',
        'keep = ["spectral_radius", "z_z", "residual", "iterations"]',
    )
    run_study(text, tmp_path / "s", executor="local", progress=False)
    ds = open_results(tmp_path / "s")
    assert ds["F"].attrs == {"long_name": "thrust while the leg extends (F)", "units": "N"}
    assert ds["z_z"].attrs["units"] == "m" and ds["z_z"].attrs["role"] == "result"
    assert ds["residual"].attrs["role"] == "diagnostic"
    page = Path(write_report(tmp_path / "s", tmp_path / "rep")["page"]).read_text()
    assert "Solver diagnostics" in page and "my-hopper-map-diagnostic-residual.png" in page
    assert "<td>fixed point: z</td><td>m</td>" in page

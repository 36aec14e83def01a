"""The orbits commands of the command line: orbit, gait-family, stability-map, basin (JSON
contents, files, exit codes and one-line errors)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from eigengait.cli.main import main

SLIP = ["--section", "apex", "--guess", "y=1,vx=5", "--hold", "energy"]
CG = ["--section", "heelstrike", "--coordinates", "theta,thetad", "--t-max", "8"]


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    return code, json.loads(out), err


def one_error_line(err, *fragments):
    lines = [ln for ln in err.splitlines() if ln.startswith("eigengait: error:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    for f in fragments:
        assert f in lines[0], lines[0]


def test_orbit_slip_json(capsys):
    code, doc, _ = run_json(capsys, "orbit", "slip", *SLIP)
    assert code == 0
    assert doc["coordinates"] == ["y", "vx"]
    assert doc["fixed_point"]["y"] == pytest.approx(0.94026714, abs=1e-7)
    assert doc["fix"]["energy"] == pytest.approx(80 * (12.5 + 9.81), rel=1e-12)
    (mu,) = doc["multipliers"]
    assert mu == [pytest.approx(-0.16130763, abs=1e-6), 0.0]
    assert doc["stable"] is True and doc["classification"] == "stable"
    reasons = {t["reason"] for t in doc["trivial_multipliers"]}
    assert "conserved energy" in reasons and "vy: fixed by the section" in reasons
    assert np.array(doc["jacobian"]).shape == (2, 2)
    assert doc["events"] == ["touchdown", "liftoff", "apex"]


def test_orbit_compass_gait_with_fd_and_plot(capsys, tmp_path):
    png = tmp_path / "mu.png"
    code, doc, _ = run_json(
        capsys, "orbit", "compass_gait", *CG, "--set", "phid=-0.1", "--fd", "--plot", str(png)
    )
    assert code == 0 and png.stat().st_size > 5000
    assert doc["jacobian_fd_max_deviation"] < 1e-6
    # T_lc is the computed nominal step time: the gait is the nominal one (3.8550 s)
    assert doc["period"] == pytest.approx(3.8550425, abs=1e-6)
    assert doc["method"] == "newton" and doc["held"] == {}  # heel strike loses energy
    assert [m[0] for m in doc["multipliers"]] == [
        pytest.approx(-0.52883, abs=1e-4),
        pytest.approx(0.42174, abs=1e-4),
    ]


def test_orbit_two_step_deadbeat(capsys):
    code, doc, _ = run_json(
        capsys,
        "orbit",
        "compass_gait",
        *CG,
        "--steps",
        "2",
        "--step-set",
        "phid=0",
        "--step-set",
        "phid=-0.1247966420",
    )
    assert code == 0 and doc["steps"] == 2
    assert doc["spectral_radius"] < 1e-6 and doc["stable"]
    code, out, _ = run(
        capsys,
        "orbit",
        "compass_gait",
        *CG,
        "--steps",
        "2",
        "--step-set",
        "phid=0",
        "--step-set",
        "phid=-0.1247966420",
    )
    assert code == 0 and "verdict: stable" in out


def test_gait_family_command(capsys, tmp_path):
    out, png = tmp_path / "fam.json", tmp_path / "fam.png"
    code, doc, _ = run_json(
        capsys,
        "gait-family",
        "slip",
        *SLIP,
        "--param",
        "alpha0",
        "--range",
        "1.15:1.25",
        "--n",
        "12",
        "--out",
        str(out),
        "--plot",
        str(png),
    )
    assert code == 0 and len(doc["branches"]) == 2
    kinds = {b["kind"] for br in doc["branches"] for b in br["bifurcations"]}
    assert "flip" in kinds
    from eigengait.orbits.continuation import GaitFamily

    saved = GaitFamily.load(out)  # the joined family, both branches, the start once
    assert len(saved.values) == sum(len(b["values"]) for b in doc["branches"]) - 1
    assert json.loads(out.read_text())["summary"]["parameter"] == "alpha0"
    assert png.stat().st_size > 10_000


def test_stability_map_command(capsys, tmp_path):
    out, png = tmp_path / "map.npz", tmp_path / "map.png"
    code, doc, _ = run_json(
        capsys,
        "stability-map",
        "slip",
        *SLIP,
        "--x",
        "k=15000:25000:3",
        "--y",
        "alpha0=1.17:1.2:3",
        "--forward",
        "20",
        "--out",
        str(out),
        "--plot",
        str(png),
    )
    assert code == 0 and doc["shape"] == [3, 3]
    assert doc["found"] >= 4 and doc["agreement"] == 1.0
    assert np.load(out)["stable"].shape == (3, 3)
    assert png.stat().st_size > 10_000


def test_basin_command(capsys, tmp_path):
    png = tmp_path / "basin.png"
    code, doc, _ = run_json(
        capsys,
        "basin",
        "compass_gait",
        *CG,
        "--set",
        "phid=-0.1",
        "--x",
        "theta=0.12:0.18:4",
        "--y",
        "thetad=-0.2:-0.1:4",
        "--returns",
        "20",
        "--plot",
        str(png),
    )
    assert code == 0 and doc["samples"] == 16
    assert doc["converged_fraction"] > 0.3 and doc["target"] == "fixed_point"
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize(
    ("argv", "code", "fragments"),
    [
        (["orbit", "slip", "--section", "apx", "--guess", "y=1,vx=5"], 2, ["Did you mean 'apex'"]),
        (
            ["orbit", "slip", "--section", "apex", "--guess", "y=0.5,vx=5"],
            3,
            ["the guess falls", "terminal event 'fall'", "section 'apex'"],
        ),
        (
            ["orbit", "slip", *SLIP, "--set", "alpha0=1.08"],
            3,
            ["fixed point not found", "best iterate"],
        ),
        (["orbit", "slip", *SLIP, "--set", "kk=1"], 2, ["--set", "unknown parameter 'kk'"]),
        (["orbit", "slip", *SLIP, "--steps", "2", "--step-set", "k=1e4"], 2, ["one per step"]),
        (
            ["stability-map", "slip", *SLIP, "--x", "k=1:2", "--y", "alpha0=1:2:3"],
            2,
            ["NAME=A:B:N"],
        ),
        (
            ["gait-family", "slip", *SLIP, "--param", "alpha0", "--range", "1.2:1.2"],
            2,
            ["finite and different"],
        ),
        (
            ["basin", "compass_gait", *CG, "--x", "theta=0.1:0.2:3", "--y", "tau=0:1:3"],
            2,
            ["unknown reduced coordinate 'tau'"],
        ),
        (["orbit", "slip", *SLIP, "--plot", "mu.gif"], 2, [".png"]),
    ],
)
def test_errors(capsys, argv, code, fragments):
    got, out, err = run(capsys, *argv)
    assert got == code
    one_error_line(err, *fragments)
    got, out, _ = run(capsys, *argv, "--json")
    assert got == code and json.loads(out)["error"]["exit_code"] == code


def test_orbit_holds_the_conserved_energy_by_default(capsys):
    """The README's example: SLIP's energy is held at the guess's value (and said so);
    ``--hold none`` releases it and Newton lands on another member of the family."""
    code, doc, _ = run_json(capsys, "orbit", "slip", "--section", "apex", "--guess", "y=1,vx=5")
    assert code == 0 and doc["held"] == {"energy": pytest.approx(1784.8, abs=1e-6)}
    assert doc["neutral_directions"] == 0 and doc["method"] == "newton"
    assert doc["fixed_point"]["y"] == pytest.approx(0.9402671, abs=1e-6)
    code, out, _ = run(capsys, "orbit", "slip", "--section", "apex", "--guess", "y=1,vx=5")
    assert "held at the guess's value (conserved by the map; --hold none releases)" in out
    code, free, _ = run_json(
        capsys, "orbit", "slip", "--section", "apex", "--guess", "y=1,vx=5", "--hold", "none"
    )
    assert code == 0 and free["held"] == {} and free["neutral_directions"] == 1
    assert abs(free["fixed_point"]["y"] - doc["fixed_point"]["y"]) > 1e-4


def test_orbit_lls_reduces_the_rotation_symmetry(capsys):
    """The LLS stride map's rotation multiplier 1 is trivial (the zoo's SYMMETRIES): a COP
    1 mm behind the centre of mass gives a stable gait, not a 'marginal' one."""
    code, doc, _ = run_json(
        capsys,
        "orbit",
        "lls",
        "--section",
        "left_touchdown",
        "--fix",
        "speed=0.225,theta=0",
        "--set",
        "b2=-0.001",
        "--t-max",
        "1",
    )
    assert code == 0 and doc["classification"] == "stable"
    assert [m[0] for m in doc["multipliers"]] == [
        pytest.approx(0.7426, abs=1e-3),
        pytest.approx(0.0060, abs=1e-3),
    ]
    assert "symmetry of the model" in [t["reason"] for t in doc["trivial_multipliers"]]

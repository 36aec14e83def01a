"""The ``modes``, ``match-mode`` and ``match-design`` commands (eigengait.cli.modes_cmd),
run in-process: once on a bare argparse parser with ``register``, and through
``eigengait.cli.main.main`` with ``register`` added to its parser (as the lead will wire
it), for JSON on stdout, the error line and exit codes 2 (bad input) and 3 (no
convergence)."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

from eigengait.cli import main as cli_main
from eigengait.cli.modes_cmd import register
from eigengait.modes import linear_modes
from eigengait.robots import two_segment_leg as two_seg


def test_register_on_a_bare_parser():
    """register() adds the three commands; each returns (payload, text)."""
    parser = argparse.ArgumentParser(prog="eigengait")
    sub = parser.add_subparsers(dest="command")
    register(sub)
    args = parser.parse_args(
        ["modes", "two_segment_leg", "--at", "q1=-0.5,q2=0.6", "--set", "m_l=0"]
    )
    payload, text = args.func(args)
    assert payload["coordinates"] == "joint" and len(payload["modes"]) == 2
    np.testing.assert_allclose(np.abs(payload["eigenvectors"]), math.sqrt(0.5), rtol=1e-12)
    assert "mode 1" in text and "Hz" in text
    for cmd in ("match-mode", "match-design"):
        assert cmd in sub.choices


@pytest.fixture
def run(monkeypatch, capsys):
    """``run(*argv)`` -> (exit code, stdout, stderr) through the real ``eigengait`` main."""

    def call(*argv):
        code = cli_main.main(list(argv))
        out = capsys.readouterr()
        return code, out.out, out.err

    return call


def test_modes_json_matches_the_library(run, tmp_path):
    """--json: one object whose eigenvalues, vectors and frequencies equal linear_modes;
    --task-space selects eq. 11; --plot writes the mode field."""
    png = tmp_path / "field.png"
    code, out, err = run(
        "modes",
        "two_segment_leg",
        "--at",
        "q1=-0.45,q2=0.7",
        "--task-space",
        "--target",
        "0,1",
        "--plot",
        str(png),
        "--json",
    )
    assert code == 0, err
    doc = json.loads(out)
    ref = linear_modes(two_seg.build(), {"q1": -0.45, "q2": 0.7}, task="polar", target=(0, 1))
    np.testing.assert_allclose(doc["eigenvalues"], ref.eigenvalues, rtol=1e-14)
    np.testing.assert_allclose(doc["eigenvectors"], ref.eigenvectors, rtol=1e-14)
    np.testing.assert_allclose(doc["frequency_hz"], ref.frequency_hz, rtol=1e-14)
    assert doc["selected"] == ref.selected == 1
    assert doc["component_names"] == ["leg_angle", "leg_length"]
    assert doc["files"]["plot"] == str(png) and png.stat().st_size > 10_000


def test_modes_stance(run):
    code, out, _ = run(
        "modes", "jumping_leg", "--at", "x_b2=0.14,q1=-0.5,q2=0.5", "--stance", "foot", "--json"
    )
    doc = json.loads(out)
    assert code == 0 and doc["coordinates"] == "stance:foot"
    assert doc["component_names"] == ["x_b1", "x_b2"]


def test_match_mode_converges(run, tmp_path):
    png = tmp_path / "match.png"
    code, out, err = run(
        "match-mode",
        "two_segment_leg",
        "--option",
        "gravity=false",
        "--task-space",
        "hip",
        "--start",
        "q1=-0.6,q2=0.5",
        "--target",
        "0.3,-1",
        "--plot",
        str(png),
        "--json",
    )
    assert code == 0, err
    doc = json.loads(out)
    assert doc["status"] == "converged" and doc["residual"] < 1e-10
    assert set(doc["best"]) == {"q1", "q2"} and png.exists()
    code, out, _ = run(
        "match-mode",
        "two_segment_leg",
        "--task-space",
        "hip",
        "--start",
        "q1=-0.6,q2=0.5",
        "--target",
        "0.3,-1",
    )
    assert code == 0 and "converged" in out


def test_match_mode_unreachable_is_exit_3(run):
    """The matched leg's polar modes are constant: (1, 1) is unreachable -> exit code 3,
    one error line naming the best point, and the JSON error with the status."""
    code, out, err = run(
        "match-mode",
        "two_segment_leg",
        "--task-space",
        "--set",
        "m_l=0",
        "--start",
        "q1=-0.6,q2=0.5",
        "--target",
        "1,1",
        "--json",
    )
    assert code == 3
    lines = [ln for ln in err.splitlines() if ln.startswith("eigengait: error:")]
    assert len(lines) == 1 and "unreachable" in lines[0] and "q1=-0.6" in lines[0]
    doc = json.loads(out)
    assert doc["error"]["status"] == "singular_jacobian" and doc["error"]["exit_code"] == 3


def test_match_design_recovers_the_matched_leg(run, tmp_path):
    code, out, err = run(
        "match-design",
        "two_segment_leg",
        "--free",
        "m_l,k2",
        "--configs",
        "q1=-0.3,q2=0.3;q1=-0.7,q2=0.7",
        "--configs",
        "q1=-0.5,q2=0.9",
        "--start",
        "m_l=0.1,k2=3",
        "--bounds",
        "m_l=0:",
        "--plot",
        str(tmp_path / "d.png"),
        "--json",
    )
    assert code == 0, err
    doc = json.loads(out)
    assert doc["status"] == "converged" and len(doc["configurations"]) == 3
    assert abs(doc["parameters"]["m_l"]) < 1e-9
    assert doc["parameters"]["k2"] == pytest.approx(2.0, rel=1e-9)


@pytest.mark.parametrize(
    "argv,fragment",
    [
        (["modes", "two_segment_leg", "--at", "q9=1"], "unknown coordinate 'q9'"),
        (["modes", "no_such_robot"], "unknown model"),
        (["modes", "two_segment_leg", "--set", "mt=1"], "unknown parameter"),
        (["modes", "two_segment_leg", "--at", "q1=abc"], "must be a number"),
        (["modes", "two_segment_leg", "--target", "1,x"], "comma-separated numbers"),
        (["modes", "jumping_leg"], "K is not positive definite"),
        (["modes", "two_segment_leg", "--plot", "f.gif"], ".png"),
        (["modes", "jumping_leg", "--task-space", "--stance", "foot"], "not both"),
        (["match-mode", "two_segment_leg"], "--target"),
        (["match-design", "two_segment_leg", "--free", "m_l"], "--configs"),
        (
            [
                "match-design",
                "two_segment_leg",
                "--free",
                "m_l",
                "--configs",
                "q1=0,q2=1",
                "--bounds",
                "m_l=0",
            ],
            "name=lower:upper",
        ),
    ],
)
def test_bad_input_is_exit_2(run, argv, fragment):
    code, out, err = run(*argv, "--json")
    assert code == 2, err
    lines = [ln for ln in err.splitlines() if ln.startswith("eigengait: error:")]
    assert len(lines) == 1 and fragment in lines[0], err
    assert "Traceback" not in err
    assert json.loads(out)["error"]["exit_code"] == 2

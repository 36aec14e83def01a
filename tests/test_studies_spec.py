"""Study files: validation with one clear error per problem, no code execution, the point
plan (grids, ranges, random draws with a seed) and the analysis registry."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from eigengait.studies import (
    SAMPLE_DIM,
    StudyError,
    analysis_names,
    library_study,
    load_study,
    parse_study,
    register_analysis,
    run_study,
)
from eigengait.studies.edit import with_values
from helpers import SLIP_APEX_STUDY

BASE = SLIP_APEX_STUDY


def edited(old: str, new: str) -> str:
    assert old in BASE
    return BASE.replace(old, new)


BAD = [
    ("unknown top-level table", BASE + "[extra]\na = 1\n", "extra"),
    ("unknown study key", edited('name = "t"', 'name = "t"\ncolour = "red"'), "study.colour"),
    ("wrong type", edited('name = "t"', "name = 3"), "study.name: expected str"),
    ("missing model", BASE.replace('[model]\nname = "slip"\n', ""), "model"),
    ("unknown model", edited('name = "slip"', 'name = "slipp"'), "unknown model 'slipp'"),
    ("unknown parameter", edited("m = 80.0", "mass = 80.0"), "parameters.mass"),
    (
        "parameter not a number",
        edited("m = 80.0", 'm = "heavy"'),
        "parameters.m: expected a number",
    ),
    ("empty range", edited("n = 3", "n = 0"), "vary.k.n: empty range"),
    ("degenerate range", edited("[10e3, 20e3]", "[10e3, 10e3]"), "vary.k.range: empty range"),
    ("empty grid", edited("range = [10e3, 20e3]\nn = 3", "values = []"), "vary.k.values: empty"),
    ("two kinds", edited("n = 3", "n = 3\nvalues = [1.0]"), "vary.k: give exactly one"),
    ("range without n", edited("n = 3", ""), "vary.k.n: required"),
    ("unknown vary key", edited("n = 3", "n = 3\nstep = 2"), "vary.k.step"),
    ("unknown varied name", edited("[vary.k]", "[vary.kk]"), "vary.kk: unknown parameter"),
    ("varied and fixed", edited("m = 80.0", "k = 1.0"), "also fixed"),
    ("random without seed", edited("range = [10e3, 20e3]\nn = 3", "uniform = [1e4, 2e4]"), "seed"),
    ("unknown analysis", edited('kind = "simulate"', 'kind = "simulat"'), "unknown analysis"),
    ("unknown setting", edited('until = "apex"', 'until = "apex"\nspeed = 2'), "analysis.speed"),
    ("setting type", edited('until = "apex"', "until = 3"), "analysis.until: expected string"),
    ("unknown state", edited("vy = 0.0", "vz = 0.0"), "unknown state 'vz'"),
    ("unknown metric", BASE + '[metrics]\nkeep = ["t_final", "speed"]\n', "unknown metric"),
    ("metrics not a list", BASE + '[metrics]\nkeep = "t_final"\n', "metrics.keep"),
    ("not TOML", BASE + "[[[", "not valid TOML"),
    (
        "bad option",
        edited('name = "slip"', 'name = "slip"\noptions = { colour = "red" }'),
        "option",
    ),
]


@pytest.mark.parametrize(("what", "text", "message"), BAD, ids=[b[0] for b in BAD])
def test_malformed_study_files_give_one_clear_error(what, text, message):
    with pytest.raises(StudyError) as info:
        parse_study(text)
    assert message in str(info.value), str(info.value)
    assert "Traceback" not in str(info.value)


def test_a_study_file_cannot_execute_code(tmp_path):
    marker = tmp_path / "pwned"
    payload = f"__import__('pathlib').Path({str(marker)!r}).touch()"
    text = BASE.replace('name = "t"', "name = 't'\ndescription = '''" + payload + "'''")
    study = parse_study(text)
    assert study.description == payload  # kept as data
    with pytest.raises(StudyError, match=r"study\.name"):  # and never a name (a path)
        parse_study(BASE.replace('name = "t"', "name = '''" + payload + "'''"))
    with pytest.raises(StudyError):  # a string where a number belongs is rejected, not run
        parse_study(edited("m = 80.0", f"m = '''{payload}'''"))
    assert not marker.exists()


def test_grid_and_random_dimensions_are_reproducible():
    text = edited(
        "[analysis]",
        '[vary.alpha0]\nuniform = [1.1, 1.2]\n[vary."state.vx"]\nnormal = [5.0, 0.1]\n[analysis]',
    ).replace('name = "t"', 'name = "t"\nseed = 11\nsamples = 4')
    a, b = parse_study(text), parse_study(text)
    assert a.dims == ("k", SAMPLE_DIM) and a.shape == (3, 4) and a.n_points == 12
    draws = {v.name: v.values for v in a.varied if v.random}
    rng = np.random.default_rng(11)  # the documented rule: draws in file order
    np.testing.assert_array_equal(draws["alpha0"], rng.uniform(1.1, 1.2, 4))
    np.testing.assert_array_equal(draws["state.vx"], rng.normal(5.0, 0.1, 4))
    assert [a.point_values(i) for i in range(12)] == [b.point_values(i) for i in range(12)]
    p = a.point_values(5)  # C order: k index 1, sample 1
    assert p["k"] == 15e3 and p["alpha0"] == draws["alpha0"][1]
    other = parse_study(text.replace("seed = 11", "seed = 12"))
    assert not np.array_equal(other.varied[1].values, draws["alpha0"])


def test_shipped_study_and_edits_are_valid():
    study = load_study(library_study("slip_stability_map"))
    assert study.dims == ("k", "alpha0") and study.shape == (25, 25)
    assert study.analysis == "orbit" and "stable" in study.metrics
    small = with_values(study.text, {"vary.k.n": 3, "analysis.forward_steps": 5})
    assert small.shape == (3, 25) and small.settings["forward_steps"] == 5
    assert "Seyfarth" in small.text  # comments kept: the stored text is the study that ran
    with pytest.raises(StudyError, match=r"vary\.k\.n: empty range"):
        with_values(study.text, {"vary.k.n": 0})
    with pytest.raises(ValueError, match="unknown library study"):
        library_study("nope")


def test_with_values_edits_a_varied_state_and_keeps_valid_toml():
    text = BASE + '[vary."state.y"]\nvalues = [0.9, 1.0]  # apex heights\n'
    study = with_values(text, {'vary."state.y".values': [0.8, 0.9, 1.1], "vary.k.n": 2})
    assert study.shape == (2, 3) and "# apex heights" in study.text
    assert tomllib.loads(study.text)["vary"]["state.y"]["values"] == [0.8, 0.9, 1.1]
    same = with_values(text, {("vary", "state.y", "values"): [1.2]})
    assert same.shape == (3, 1)
    added = with_values(text, {"analysis.t_max": 2.0})
    assert added.settings["t_max"] == 2.0
    with pytest.raises(StudyError, match="unterminated quote"):
        with_values(text, {'vary."state.y.values': [1.0]})
    with pytest.raises(StudyError, match="is a value, not a table"):
        with_values(text, {"vary.k.n.x": 1})


def energy_of_apex(point):
    """A registered analysis of this test: the flight energy at the point's apex."""
    m, g = point.params["m"], point.params["g"]
    y, vx = point.state["y"], point.settings["speed"]
    return {"energy": m * g * y + 0.5 * m * vx**2, "height": y}


def test_register_analysis_makes_it_available_to_study_files(tmp_path):
    register_analysis(
        "apex_energy",
        energy_of_apex,
        metrics=("energy", "height"),
        settings={"speed": "number"},
        replace=True,
    )
    assert {"simulate", "orbit", "apex_energy"} <= set(analysis_names())
    text = """
[study]
name = "energy"
[model]
name = "slip"
[vary."state.y"]
values = [0.9, 1.0, 1.1]
[analysis]
kind = "apex_energy"
speed = 5.0
[metrics]
keep = ["energy"]
"""
    res = run_study(text, tmp_path / "r", executor="local", progress=False)
    ds = res.dataset
    np.testing.assert_allclose(ds["energy"].values, 80 * 9.81 * np.array([0.9, 1.0, 1.1]) + 1000)
    assert "height" not in ds and list(ds.dims) == ["state.y"]
    with pytest.raises(StudyError, match=r"analysis\.speed: expected number"):
        parse_study(text.replace("speed = 5.0", 'speed = "fast"'))
    with pytest.raises(ValueError, match="already registered"):
        register_analysis("apex_energy", run_study, metrics=("x",))

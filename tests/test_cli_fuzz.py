"""Issue 20: a fuzz suite over the command line's argument grammar and the study-file
schema. Whatever the arguments, ``eigengait`` exits 0, 2 or 3, never prints a traceback
or an "internal error", and with ``--json`` prints exactly one JSON object on stdout; a
study file is either a valid study or a :class:`StudyError` naming the problem.

The default suite tries a bounded number of examples (``FAST``); the ``slow`` tests run
the same properties with many more (``make test-slow``). ``pytest
--hypothesis-show-statistics`` prints how many were tried and the exit codes seen (the
``exit N`` events)."""

from __future__ import annotations

import contextlib
import io
import json
import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from eigengait.cli.main import main
from eigengait.studies import StudyError, parse_study

FAST = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
MANY = settings(FAST, max_examples=600)

WORK = Path(tempfile.mkdtemp(prefix="eigengait-fuzz-"))
STUDY = """[study]
name = "fuzz"
[model]
name = "bouncing_ball"
[vary.e]
values = [0.5, 0.8]
[analysis]
kind = "simulate"
init = { z = 1.0 }
t_final = 0.2
"""
(WORK / "ok.toml").write_text(STUDY)
(WORK / "bad.toml").write_text(STUDY.replace("[analysis]", "[analysis"))

NASTY = [
    "0", "1", "-1", "0.5", "2", ".5", "5.", "+3", "1e-3", "inf", "-inf", "nan", "NaN",
    "1e400", "1_000", "１２", "٣", "0x10", "1.5.2", "abc", "", " ", "=", ",", ":", "a=b",
    "--json", "apex", "touchdown", "slip", "-", "--", "\x00", "é", "1,2", "[", "{}",
]  # fmt: skip
NAMES = ["k", "m", "e", "g", "y", "vx", "z", "zd", "alpha0", "nope", "", "K"]
value = st.sampled_from(NASTY) | st.text(max_size=6)
assignment = (
    st.builds(
        lambda parts: ",".join(parts),
        st.lists(st.builds(lambda n, v: f"{n}={v}", st.sampled_from(NAMES), value), max_size=3),
    )
    | value
)
out_path = st.sampled_from(
    [str(WORK / "t.json"), str(WORK / "t.npz"), str(WORK / "none" / "x.json"), str(WORK), "x.txt"]
)
axis = st.builds(lambda n, *a: f"{n}={':'.join(a)}", st.sampled_from(NAMES), value, value, value)
FLAGS = {
    "--set": assignment,
    "--init": assignment,
    "--input": assignment,
    "--option": assignment,
    "--mode": st.sampled_from(["flight", "stance", "air", "nope"]),
    "--until": st.sampled_from(["apex", "bounce", "touchdown", "nope"]),
    "--t-final": st.sampled_from(["0.05", "0.2", "0", "-1", "inf", "nan", "1_0", "１", "x"]),
    "--t-max": st.sampled_from(["0.5", "0", "-2", "nan", "1e400"]),
    "--method": st.sampled_from(["erk", "rosenbrock", "rk4"]),
    "--rtol": value,
    "--out": out_path,
    "--workers": value,
    "--dask-local": st.sampled_from(["0", "-1", "1_0", "x", "inf"]),
    "--scheduler": st.sampled_from(["tcp://127.0.0.1:1", "tcp://nohost", "http://x", "x"]),
    "--executor": st.sampled_from(["local", "nope"]),
    "--section": st.sampled_from(["apex", "nope", ""]),
    "--guess": assignment,
    "--steps": value,
    "--returns": value,
    "--x": axis,
    "--energy": st.builds(lambda a, b: f"{a}:{b}", value, value),
    "--jumps": value,
}  # fmt: skip
PREFIXES = [
    ["models"],
    ["model", "show", "slip"],
    ["model", "show", "nope"],
    ["simulate", "bouncing_ball"],
    ["simulate", "slip"],
    ["simulate", "nope"],
    ["orbit", "bouncing_ball"],
    ["stability-map", "slip"],
    ["basin", "slip"],
    ["gait-family", "slip"],
    ["manifold", "duffing"],
    ["ocp", "nope"],
    ["ocp", "list"],
    ["study", "run", str(WORK / "bad.toml")],
    ["study", "run", str(WORK / "ok.toml"), "--no-progress", "--executor", "local"],
    ["study", "show", str(WORK)],
    ["study", "resume", str(WORK / "none")],
    ["report", str(WORK / "none")],
    ["nope"],
    [],
]


OCP = st.builds(
    lambda k, v: ["ocp", "tutorial", "--set", f"{k}={v}"],
    st.sampled_from(["intervals", "method", "solver", "nope"]),
    st.sampled_from([v for v in NASTY if v not in ("0.5", "2", "5.", "+3", "--json")]),
)  # a bad or tiny (intervals=1) tutorial solve: cheap


@st.composite
def argv(draw) -> list[str]:
    args = list(draw(st.sampled_from(PREFIXES) | OCP))
    for flag in draw(st.lists(st.sampled_from(sorted(FLAGS)), max_size=4)):
        args += [flag, draw(FLAGS[flag])]
    if args[:2] == ["study", "run"] and "--out" not in args:
        args += ["--out", str(WORK / f"run{draw(st.integers(0, 3))}")]
    if draw(st.booleans()):
        args.append("--json")
    return args


def run_cli(args: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    return code, out.getvalue(), err.getvalue()


def check_cli(args: list[str]) -> None:
    code, out, err = run_cli(args)
    event(f"exit {code}")
    assert code in (0, 2, 3), (args, err)
    assert "Traceback" not in err and "internal error" not in err, (args, err)
    if code:
        assert err.count("eigengait: error:") == 1, (args, err)
    if "--json" in args and code in (0, 2, 3) and not (code == 0 and "--help" in args):
        doc = json.loads(out)  # exactly one JSON object
        assert isinstance(doc, dict) and out.strip().count("\n") == 0, (args, out)


@FAST
@given(argv())
def test_cli_fuzz_exit_codes_and_json(args):
    check_cli(args)


@pytest.mark.slow
@MANY
@given(argv())
def test_cli_fuzz_exit_codes_and_json_many(args):
    check_cli(args)


# -- the study-file schema ---------------------------------------------------------------------
class Raw(str):
    """A TOML literal written as is (deep nesting, forms tomllib reads but we must not)."""


RAW = [
    Raw("[" * 2000 + "]" * 2000),
    Raw("{ a = " * 300 + "1" + " }" * 300),
    Raw("1_000"),
    Raw("0x1F"),
    Raw("1979-05-27T07:32:00Z"),
    Raw("-0.0"),
    Raw("'literal'"),
]


def toml_value(v) -> str:
    if isinstance(v, Raw):
        return str(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + "}"


scalar = st.one_of(
    st.sampled_from([0, 1, -1, 3, 10**12, 2**63, -(2**63)]),
    st.sampled_from([0.0, 0.5, -80.0, 1e4, 1e300, math.inf, -math.inf, math.nan]),
    st.sampled_from(["", "apex", "slip", "x/../y", "/../../escaped", "simulate", "orbit"]),
    st.booleans(),
    st.sampled_from(RAW),
)
any_value = st.recursive(
    scalar,
    lambda inner: (
        st.lists(inner, max_size=3)
        | st.dictionaries(st.sampled_from(["y", "z", "vx", "range", "n", "a"]), inner, max_size=2)
    ),
    max_leaves=6,
)
KEYS = {
    "study": ["name", "description", "seed", "samples", "colour"],
    "model": ["name", "options"],
    "parameters": ["m", "k", "e", "g", "nope"],
    "vary.e": ["values", "range", "logrange", "uniform", "normal", "n"],
    "vary.k": ["range", "n", "normal"],
    "analysis": ["kind", "init", "t_final", "until", "t_max", "mode", "section", "guess"],
    "metrics": ["keep"],
}


@st.composite
def study_text(draw) -> str:
    doc = {
        "study": {"name": "fuzz"},
        "model": {"name": draw(st.sampled_from(["bouncing_ball", "slip"]))},
        "vary.e": {"values": [0.5, 0.8]},
        "analysis": {"kind": "simulate", "init": {"z": 1.0}, "t_final": 0.1},
    }
    for _ in range(draw(st.integers(1, 4))):
        table = draw(st.sampled_from(sorted(KEYS)))
        key = draw(st.sampled_from(KEYS[table]))
        if draw(st.integers(0, 4)) == 0:
            doc.get(table, {}).pop(key, None)
        else:
            doc.setdefault(table, {})[key] = draw(any_value)
    text = "".join(
        f"[{t}]\n" + "".join(f"{k} = {toml_value(v)}\n" for k, v in body.items())
        for t, body in doc.items()
    )
    if draw(st.integers(0, 5)) == 0:  # raw damage: a cut, a stray character, deep nesting
        cut = draw(st.integers(0, len(text)))
        text = text[:cut] + draw(st.sampled_from(["", "[", "\x00", "]]", "= 1", "[" * 3000]))
    return text


def check_study(text: str) -> None:
    try:
        study = parse_study(text)
    except StudyError as err:
        event("refused")
        assert str(err) and "\n" not in str(err).strip()
        return
    event("accepted")
    assert 1 <= study.n_points <= 1_000_000
    assert all(map(math.isfinite, study.parameters.values()))


@FAST
@given(study_text())
def test_study_file_fuzz_is_a_study_or_a_named_error(text):
    check_study(text)


@pytest.mark.slow
@MANY
@given(study_text())
def test_study_file_fuzz_is_a_study_or_a_named_error_many(text):
    check_study(text)

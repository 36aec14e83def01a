"""Issue 20, command line: every bad input of the issue exits 2 with one line naming the
key or flag (never "internal error", never a traceback), and the inputs that were
silently accepted are refused."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from eigengait.cli.main import main
from eigengait.errors import ModelError
from helpers import SLIP_APEX_STUDY

STUDY = SLIP_APEX_STUDY
BASIN = ["basin", "compass_gait", "--section", "heelstrike", "--coordinates", "theta,thetad"]
BASIN += ["--set", "phid=-0.1", "--x", "theta=0.1:0.2:3", "--y", "thetad=-0.25:-0.05:3"]
MAP = ["stability-map", "slip", "--section", "apex", "--guess", "y=1,vx=5", "--hold", "energy"]


def run(args: list[str]) -> tuple[int, dict, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([*args, "--json"])
    return code, json.loads(out.getvalue()), err.getvalue()


CASES = [
    (["ocp", "tutorial", "--set", "intervals=inf"], "--set intervals must be a finite number"),
    (["ocp", "tutorial", "--set", "intervals=nan"], "--set intervals must be a finite number"),
    (["ocp", "tutorial", "--set", "intervals=2.5"], "--set intervals must be a whole number"),
    (["ocp", "periodic_slip", "--set", "height=abc"], "--set height must be a number"),
    (["simulate", "slip", "--set", "k=1_000", "--t-final", "0.1"], "'k' must be a number"),
    (["simulate", "slip", "--set", "k=１０００", "--t-final", "0.1"], "'k' must be a number"),
    (["simulate", "slip", "--t-final", "１"], "--t-final"),
    (["simulate", "slip", "--t-final", "inf"], "--t-final"),
    (["simulate", "slip", "--t-final", "1", "--out", "/nonexistent/d/x.json"], "does not exist"),
    ([*BASIN, "--returns", "0"], "--returns: must be a positive integer"),
    ([*BASIN, "--returns", "-1"], "--returns: must be a positive integer"),
    ([*MAP, "--x", "k=1e4:4e4:1_0", "--y", "alpha0=1.05:1.31:3"], "N must be an integer"),
    ([*MAP, "--x", "k=1e4:4e4:100000", "--y", "alpha0=1.05:1.31:3"], "N must be from 1 to"),
    ([*MAP, "--x", "k=1e4:4e4:2000", "--y", "alpha0=1.05:1.31:2000"], "exceed the limit"),
    (["manifold", "duffing", "--energy", "0.05:inf"], "--energy"),
    (["study", "run", "STUDY", "--workers", "0"], "--workers: must be a positive integer"),
    (["study", "run", "STUDY", "--dask-local", "0"], "--dask-local: must be a positive"),
    (["study", "run", "STUDY", "--scheduler", "tcp://127.0.0.1:1"], "no Dask scheduler"),
]  # fmt: skip
STUDY_CASES = [
    (('name = "t"', 'name = "t"\nseed = -1'), "study.seed"),
    (("m = 80.0", "m = " + "[" * 20000), "nest too deeply"),
    (('until = "apex"', "t_final = inf"), "analysis.t_final: expected a finite number"),
    (('until = "apex"', 'until = "apex"\nt_max = nan'), "analysis.t_max: expected a finite"),
    (("y = 1.0", "y = nan"), "analysis.init.y: expected a finite number"),
    (("m = 80.0", "m = -80.0"), "parameters.m: m [kg] must be > 0"),
    (("range = [10e3, 20e3]", "range = [-10e3, 20e3]"), "vary.k: k [N/m] must be >= 0"),
    (('name = "t"', 'name = "/../../escaped"'), "study.name"),
]


@pytest.mark.parametrize(("args", "message"), CASES, ids=[" ".join(c[0])[:60] for c in CASES])
def test_bad_command_lines_exit_2_naming_the_problem(tmp_path, args, message):
    study = tmp_path / "s.toml"
    study.write_text(STUDY)
    args = [str(study) if a == "STUDY" else a for a in args]
    out = tmp_path / "out"
    if args[:2] == ["study", "run"]:
        args += ["--out", str(out)]
    code, doc, err = run(args)
    assert code == 2, err
    assert message in doc["error"]["message"] and err.count("\n") == 1, err
    assert "internal error" not in err and "Traceback" not in err
    assert not out.exists() and not Path("/nonexistent").exists()


@pytest.mark.parametrize(("edit", "message"), STUDY_CASES, ids=[c[1][:30] for c in STUDY_CASES])
def test_bad_study_files_exit_2_naming_the_key(tmp_path, edit, message):
    study = tmp_path / "s.toml"
    study.write_text(STUDY.replace(*edit))
    code, doc, err = run(["study", "run", str(study), "--executor", "local"])
    assert code == 2 and message in doc["error"]["message"], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]  # nothing created


def test_zoo_lookup_of_a_non_string_names_the_type():
    from eigengait import robots

    with pytest.raises(ModelError, match="model name must be a string, got NoneType"):
        robots.get(None)


def test_a_mode_whose_flow_is_all_constants_builds_and_simulates():
    from eigengait.model.builder import HybridSystemBuilder
    from eigengait.sim import simulate

    b = HybridSystemBuilder("drift")
    x, _ = b.states("x v", defaults=(0.0, 0.0))
    b.mode("m", flow=[1.0, 0.0])  # every entry a number: a CasADi DM, not SX
    b.transition("wall", "m", None, guard=2.0 - x)
    system = b.build()
    traj = simulate(system, {}, until="wall", t_max=5.0)
    assert traj.t_final == pytest.approx(2.0, abs=1e-9)
    assert traj.final_state == pytest.approx([2.0, 0.0], abs=1e-9)


def test_sigterm_is_handled_like_ctrl_c():
    import os
    import signal

    from eigengait.cli import main as cli

    def stop(args):
        os.kill(os.getpid(), signal.SIGTERM)
        raise AssertionError("SIGTERM did not interrupt")  # pragma: no cover

    parser = cli.build_parser
    try:
        cli.build_parser = lambda: _Stub(parser(), stop)
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = cli.main(["models", "--json"])
    finally:
        cli.build_parser = parser
    assert code == 143 and "terminated" in err.getvalue()
    assert json.loads(out.getvalue())["error"]["exit_code"] == 143
    assert signal.getsignal(signal.SIGTERM) is not cli._on_sigterm  # restored


class _Stub:
    def __init__(self, parser, func):
        self.parser, self.func = parser, func

    def parse_args(self, argv):
        args = self.parser.parse_args(argv)
        args.func = self.func
        return args

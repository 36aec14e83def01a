"""The command line's habits: negative values after an option, ``python -m eigengait``, a
user's model named by file or module with errors that name what is missing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from eigengait import robots
from eigengait.cli.main import attach_negative_values, main
from eigengait.errors import ModelError

ROOT = Path(__file__).resolve().parents[1]


def test_negative_values_are_attached_to_their_option():
    assert attach_negative_values(["manifold", "x", "--energy", "-14:5", "--n", "3"]) == [
        "manifold",
        "x",
        "--energy=-14:5",
        "--n",
        "3",
    ]
    assert attach_negative_values(["--set", "k=-5", "--init", "-.5"]) == [
        "--set",
        "k=-5",
        "--init=-.5",
    ]
    assert attach_negative_values(["--json", "--out", "-"]) == ["--json", "--out", "-"]
    assert attach_negative_values(["-v", "-3"]) == ["-v", "-3"]  # short options untouched


def test_negative_energy_range_reaches_the_command(capsys):
    code = main(["manifold", "duffing", "--energy", "-14:5", "--json"])
    doc = json.loads(capsys.readouterr().out)
    # the range is parsed and checked by the model, not refused by the parser
    assert code == 2 and "equilibrium energy" in doc["error"]["message"], doc


def test_python_dash_m_runs_the_command_line():
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.run(
        [sys.executable, "-m", "eigengait", "models", "--json"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "slip" in [m["name"] for m in json.loads(proc.stdout)["models"]]


def test_user_model_references_and_their_errors(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bot.py").write_text(
        "from eigengait.robots.bouncing_ball import build as make\n"
        "OPTIONS = {}\n"
        "def other():\n    return make()\n"
    )
    assert robots.get("bot.py:make").name == "bouncing_ball"
    assert robots.module("bot.py:other").OPTIONS == {}
    with pytest.raises(ModelError, match=r"has no function 'build'.*make"):
        robots.get("bot.py")
    with pytest.raises(ModelError, match=r"model file .*missing\.py' not found"):
        robots.get("missing.py:build")
    with pytest.raises(ModelError, match="no module named 'no_such_pkg'"):
        robots.get("no_such_pkg.robot:build")
    with pytest.raises(ModelError, match="model name must be a string, got NoneType"):
        robots.get(None)
    with pytest.raises(ModelError, match=r"unknown model 'slipp'\. Did you mean 'slip'"):
        robots.get("slipp")
    code = main(["simulate", "bot.py:make", "--t-final", "0.5", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc["model"] == "bouncing_ball" and doc["events"]
    code = main(["simulate", "bot.py:nope", "--t-final", "0.5", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 2 and "has no function 'nope'" in doc["error"]["message"]
    (tmp_path / "broken.py").write_text("raise RuntimeError('my bug')\n")
    code = main(["simulate", "broken.py:build", "--t-final", "0.5", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 4 and "my bug" in doc["error"]["message"], doc

"""The reference table of the modes layer (every reproduced number beside the published
value and its tolerance) holds, and the shell commands of docs/modes.md run through the
command line in-process (its Python blocks run in tests/test_docs.py)."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from eigengait.cli import main as cli_main
from eigengait.papers import modes_reference as reference

DOC = Path(__file__).resolve().parents[1] / "docs" / "modes.md"


def test_every_reference_row_holds():
    rows = reference.reproduce()
    assert [r["name"] for r in rows] == list(reference.REFERENCE)
    bad = [r for r in rows if not r["ok"]]
    assert not bad, bad
    for r in rows:  # the comparison is the stated one
        if r["compare"] == "abs":
            assert abs(r["ours"] - r["published"]) <= r["tolerance"]
        else:
            assert r["ours"] >= r["published"]
    text = reference.table(rows)
    assert text.count("\n") == len(rows) + 1 and "NO" not in text


def test_every_entry_says_what_it_is():
    """Issue 13: each entry has its kind, the paper's claim and its place, and what the
    paper prints (a formula, statement or number), never a value we computed."""
    from eigengait.papers.ledger import KINDS, printed_precision

    for ref in reference.REFERENCE.values():
        assert ref.kind in KINDS and ref.kind != "regression", ref.name
        assert ref.claim and ref.place and ref.printed, ref.name
        if ref.kind == "published-number" and printed_precision(ref.printed) is not None:
            assert float(ref.printed) == ref.published, ref.name  # (a vector: its angle, 0)
    ref = reference.REFERENCE["two_segment.matched_k2_over_k1"]
    good, bad = reference.ledger_row(ref, 1.0), reference.ledger_row(ref, 1.01)
    assert good["verdict"] == "reproduced" and bad["verdict"] == "differs"
    assert good["published"] == "1" and good["target"] == 1.0 and good["tolerance"] == 1e-10
    assert good["kind"] == "published-number" and good["place"] == "Sect. IV-A"
    low = reference.ledger_row(reference.REFERENCE["fig4.case2_max_abs_z1"], 1e-6)
    assert low["compare"] == "at_least" and low["verdict"] == "differs"


def test_reference_value_comparisons():
    ref = reference.ReferenceValue("x", 1.0, 1e-3, "", "test")
    assert ref.ok(1.0005) and not ref.ok(1.01) and not ref.ok(float("nan"))
    low = reference.ReferenceValue("y", 1e-5, 0.0, "", "test", "at_least")
    assert low.ok(1.0) and not low.ok(1e-6)


def _blocks(kind: str) -> list[str]:
    return re.findall(rf"```{kind}\n(.*?)```", DOC.read_text(), flags=re.S)


def _commands() -> list[list[str]]:
    out = []
    for block in _blocks("sh"):
        text = block.replace("\\\n", " ")
        for line in text.splitlines():
            if line.strip().startswith("eigengait "):
                out.append(shlex.split(line)[1:])
    return out


@pytest.mark.parametrize("argv", _commands(), ids=lambda a: " ".join(a[:2]))
def test_docs_command_lines_run(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = cli_main.main(argv)
    assert code == 0, capsys.readouterr().err

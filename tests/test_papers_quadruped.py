"""The trotting paper's ledger rows (Calzolari et al. 2023; issue 13): every row has its
kind, claim and place, and the Section VI numbers of the segmented robot are
``other-system`` rows on the reduced model."""

from __future__ import annotations

import pytest

from eigengait.papers.ledger import KINDS
from eigengait.papers.quadruped import duffing_backbone, eigenmanifold_trotting


def _check_classified(rows):
    for r in rows:
        assert r["kind"] in KINDS and r["claim"] and r["place"], r
        assert r["ok"] or r["cause"], r


def test_duffing_rows_are_published_formulas(tmp_path):
    rows, _ = duffing_backbone(tmp_path, n=6)
    _check_classified(rows)
    kinds = [r["kind"] for r in rows]
    assert kinds == ["published-formula", "published-formula", "regression"]
    assert all(r["verdict"] == "reproduced" for r in rows)


@pytest.mark.slow
def test_trotting_rows_of_the_segmented_robot_are_other_system(tmp_path):
    rows, _ = eigenmanifold_trotting(tmp_path)
    _check_classified(rows)
    by = {r["quantity"]: r for r in rows}
    for E, ours in ((10, 0.712), (14, 1.287)):
        r = by[f"trot (reduced model): average speed at E^d = {E} J"]
        # the lossless reduced model outruns the paper's segmented robot (a finding)
        assert r["kind"] == "other-system" and r["verdict"] == "differs"
        assert r["ours"] == pytest.approx(ours, abs=0.01) and r["tolerance"] == 0.1
    assert by["fig8 (reduced model): largest |pitch| after 4 strides"]["kind"] == "other-system"
    ratio = by["trot 14 J (reduced model): spring force / input on the gait"]
    assert ratio["kind"] == "other-system" and ratio["verdict"] == "reproduced"

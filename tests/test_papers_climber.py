"""Clark and Koditschek's climber: the stance against scipy, the momentum fixed point,
the motor law (eq. 2) and the Table 1 rows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eigengait import robots
from eigengait.errors import ModelError
from eigengait.papers.book.climber import stride
from eigengait.sim import simulate, simulate_reference


def test_stance_matches_the_scipy_reference():
    c = robots.get("climber", spring="leg")
    kw = dict(params={"G": 100.0, "k": 250.0}, until="stance_end", t_max=2.0)
    a = simulate(c, {"x": 0.0, "xd": 0.0}, **kw)
    b = simulate_reference(c, {"x": 0.0, "xd": 0.0}, **kw)
    assert a.t[-1] == pytest.approx(b.t[-1], abs=1e-6)
    np.testing.assert_allclose(a.x[-1], b.x[-1], atol=1e-6)


def test_motor_law_eq_2():
    c = robots.get("climber")
    p = c.as_dict("parameter", c.parameter_vector())
    G, f_max, xd_nl = 126.0, p["tau_max"] / p["R"], p["R"] * p["omega_nl"]
    k_e = p["R"] ** 2 * p["omega_nl"] / p["tau_stall"]
    out = c.output_function("motor_force")
    for v in (0.0, 0.5, 0.85):
        expect = p["p"] * min((G**2 * v - G * xd_nl) / (-k_e), G * f_max)
        got = float(out(0.0, [0.0, v], c.parameter_vector({"G": G}), c.input_vector()))
        assert got == pytest.approx(expect, rel=1e-12)


def test_momentum_stride_is_a_fixed_point_and_too_low_a_gear_cannot_lift():
    c = robots.get("climber")
    s = stride(c, 90.0, momentum=True)
    again = simulate(c, {"x": 0.0, "xd": s.v0}, params={"G": 90.0}, until="stance_end")
    assert again.x[-1, 1] == pytest.approx(s.v0, abs=1e-8)
    assert s.t_swing == pytest.approx(90 * 2 * 0.0762 / (0.0762 * 13900 * 2 * math.pi / 60))
    weak = stride(c, 40.0)  # p G F_max = 23 N < m g = 29 N
    assert not weak.feasible and math.isinf(weak.period)
    with pytest.raises(ModelError, match="spring must be one of"):
        robots.get("climber", spring="hard")


@pytest.mark.slow
def test_climber_rows(tmp_path):
    from eigengait.papers.book.climber import climber_repro

    rows, _ = climber_repro(tmp_path)
    by = {r["quantity"]: r for r in rows}
    a = by["climber A trajectory refinement: maximum stride frequency"]
    assert a["verdict"] == "differs" and a["ours"] == pytest.approx(3.96, abs=0.01)
    d = by["climber D foot spring linear: improvement of the stride frequency over case (A)"]
    assert d["ours"] == pytest.approx(34.4, abs=0.3)

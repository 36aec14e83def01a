"""Shared test utilities: zoo scenarios, tolerance-scaled comparisons, finite differences."""

from __future__ import annotations

import numpy as np

from eigengait import robots
from eigengait.sim import SimOptions


def zoo_scenarios() -> list[tuple[str, str, dict]]:
    """(model, scenario, spec) for every scenario declared by a zoo module."""
    out = []
    for name in robots.names():
        module = robots.module(name)
        for scen, spec in getattr(module, "SCENARIOS", {}).items():
            out.append((name, scen, spec))
    return out


def build(name: str, spec: dict):
    return robots.get(name, **spec.get("options", {}))


def run_kwargs(spec: dict) -> dict:
    keys = ("params", "inputs", "mode", "t_final", "until", "t_max")
    return {k: spec[k] for k in keys if k in spec}


def options(spec: dict, **overrides) -> SimOptions:
    base = {"method": spec.get("method", "erk")}
    base.update(overrides)
    return SimOptions(**base)


def assert_close_scaled(actual, expected, rtol: float, what: str = "") -> None:
    """Entrywise ``|a - e| <= rtol * max(1, |e|)`` (relative for large entries, absolute
    near zero)."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    err = np.abs(actual - expected) / np.maximum(1.0, np.abs(expected))
    assert np.all(err <= rtol), f"{what}: max scaled error {err.max():.3g} > {rtol:g}"


def central_difference(fun, x: np.ndarray, h: float) -> np.ndarray:
    """Jacobian of ``fun`` at ``x`` by the fourth-order central difference
    ``(-f(x+2e) + 8 f(x+e) - 8 f(x-e) + f(x-2e)) / 12e`` with ``e = h max(1, |x_i|)``
    (truncation error O(h^4), so strongly curved flow maps still check to 1e-6)."""
    x = np.asarray(x, float)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h * max(1.0, abs(x[i]))
        f = [np.asarray(fun(x + k * e), dtype=float) for k in (2, 1, -1, -2)]
        cols.append((-f[0] + 8 * f[1] - 8 * f[2] + f[3]) / (12 * e[i]))
    return np.array(cols).T


def compass_map(**kwargs):
    """The compass gait's heel-strike map on ``(theta, thetad)`` from the nominal gait of
    spec B2 (the map of tests/test_orbits_floquet.py and tests/test_ocp_stability.py)."""
    from eigengait.orbits import PoincareMap
    from eigengait.robots import compass_gait

    return PoincareMap(
        compass_gait.build(),
        "heelstrike",
        guess={"theta": 0.1534, "thetad": -0.1561},
        coordinates=("theta", "thetad"),
        t_max=8.0,
        **kwargs,
    )


#: a three-point study file: one SLIP stride from the apex per leg stiffness
SLIP_APEX_STUDY = """
[study]
name = "t"
[model]
name = "slip"
[parameters]
m = 80.0
[vary.k]
range = [10e3, 20e3]
n = 3
[analysis]
kind = "simulate"
init = { y = 1.0, vx = 5.0, vy = 0.0 }
until = "apex"
"""

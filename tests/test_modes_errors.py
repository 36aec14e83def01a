"""Acceptance 6: bad input gets a clear error naming the problem (ModelError, a
ValueError), numerical non-convergence a status with the best point (MatchingError).
Repeated eigenvalues and unreachable directions are covered next to their algorithms
(test_modes_derivatives, test_modes_matching, test_modes_design); here: pencils that are
not positive definite, malformed matrices and options, unknown names, models without
mechanics, wrong sizes."""

from __future__ import annotations

import numpy as np
import pytest

from eigengait import robots
from eigengait.errors import ModelError, SimulationError
from eigengait.modes import (
    MatchingError,
    ModeOptions,
    Stance,
    generalized_modes,
    linear_modes,
    match_mode,
    modal_dynamics,
    mode_derivatives,
    mode_field,
)
from eigengait.papers.modes_reference import jumping_leg_stance_configuration
from eigengait.robots import two_segment_leg as two_seg

M = np.array([[2.0, 0.3], [0.3, 1.0]])
K = np.array([[3.0, -0.5], [-0.5, 2.0]])


def test_mass_matrix_not_positive_definite():
    with pytest.raises(ModelError, match="M is not positive definite"):
        generalized_modes(K, np.array([[1.0, 2.0], [2.0, 1.0]]))
    # a negative segment mass makes the model's M indefinite at this configuration
    with pytest.raises(ModelError, match="M is not positive definite"):
        linear_modes(two_seg.build(), {"q1": -0.5, "q2": 0.6}, params={"m_t": -0.5})
    # the matched leg at the stretched knee: eq. 9 with m_l = 0 is singular
    with pytest.raises(ModelError, match="stretched knee"):
        linear_modes(two_seg.build(), {"q1": 0.2, "q2": 0.2}, params={"m_l": 0.0})


def test_stiffness_not_positive_definite():
    """A free-floating model has rigid-body modes (K singular): an error with the hint,
    accepted with stiffness='semidefinite' (two zero eigenvalues); a negative stiffness
    needs stiffness='any'."""
    jl = robots.get("jumping_leg")
    q = jumping_leg_stance_configuration()
    with pytest.raises(ModelError, match=r"K is not positive definite.*rigid-body"):
        linear_modes(jl, q)
    m = linear_modes(jl, q, options=ModeOptions(stiffness="semidefinite"))
    assert np.sum(np.abs(m.eigenvalues) < 1e-9) == 2 and m.frequency_hz[-1] > 1.0
    with pytest.raises(ModelError, match="negative eigenvalue"):
        generalized_modes(-K, M, options=ModeOptions(stiffness="semidefinite"))
    lam, _ = generalized_modes(-K, M, options=ModeOptions(stiffness="any"))
    assert np.all(lam < 0)
    m = linear_modes(
        two_seg.build(), (-0.5, 0.6), params={"k1": -1.0}, options=ModeOptions(stiffness="any")
    )
    assert np.isnan(m.frequency_hz[0]) and m.eigenvalues[0] < 0


def test_malformed_pencils():
    with pytest.raises(ModelError, match="not symmetric"):
        generalized_modes(np.array([[1.0, 0.5], [0.0, 1.0]]), M)
    with pytest.raises(ModelError, match="shape"):
        generalized_modes(np.eye(3), M)
    with pytest.raises(ModelError, match="NaN"):
        generalized_modes(np.array([[np.nan, 0.0], [0.0, 1.0]]), M)


def test_bad_options_and_names():
    with pytest.raises(ModelError, match="normalize"):
        ModeOptions(normalize="length")
    with pytest.raises(ModelError, match="stiffness"):
        ModeOptions(stiffness="positive")
    system = two_seg.build()
    with pytest.raises(ModelError, match="Did you mean 'q1'"):
        linear_modes(system, {"q_1": 0.1})
    with pytest.raises(ModelError, match="task map"):
        linear_modes(system, task="polr")
    with pytest.raises(ModelError, match="m_t"):
        linear_modes(system, params={"mt": 1.0})
    with pytest.raises(ModelError, match="2 entries"):
        linear_modes(system, [0.1, 0.2, 0.3])
    with pytest.raises(ModelError, match="target must have 2"):
        linear_modes(system, target=(1.0, 0.0, 0.0))
    with pytest.raises(ModelError, match="nonzero"):
        match_mode(system, (0.0, 0.0), task="hip")
    with pytest.raises(ModelError, match="method"):
        mode_derivatives(system, method="complex-step")
    with pytest.raises(ModelError, match="k3"):
        mode_derivatives(system, wrt=["k3"])
    with pytest.raises(ModelError, match="two axes"):
        mode_field(system, {"q1": [0.0]})
    with pytest.raises(ModelError, match="task coordinates or a stance"):
        linear_modes(robots.get("jumping_leg"), task="polar", stance="foot")


def test_models_without_mechanics_and_bad_stances():
    with pytest.raises(ModelError, match="no Mechanics"):
        linear_modes(robots.get("slip"))
    with pytest.raises(TypeError, match="HybridSystem"):
        linear_modes("two_segment_leg")
    jl = robots.get("jumping_leg")
    with pytest.raises(ModelError, match="contact point"):
        linear_modes(jl, stance="toe")
    with pytest.raises(ModelError, match="artificial coordinates d"):
        linear_modes(jl, stance=Stance(("foot", "knee")))
    with pytest.raises(ModelError, match="needs 2 joint coordinates"):
        linear_modes(jl, stance=Stance(("foot",), base=("x_b1",)))
    with pytest.raises(ModelError, match="base coordinate"):
        linear_modes(jl, stance=Stance(("foot",), base=("x_b", "x_b2")))
    with pytest.raises(ModelError, match="square map"):
        linear_modes(robots.get("pslip_quadruped"), task="p")
    with pytest.raises(TypeError, match="tuple of point names"):
        Stance("foot")
    with pytest.raises(ModelError, match="singular"):
        modal_dynamics(two_seg.build(), np.ones((2, 2)))


def test_matching_errors_are_simulation_errors():
    """A MatchingError is a SimulationError (numerical trouble: exit code 3 on the
    command line) and carries the result."""
    system = two_seg.build(gravity=False)
    with pytest.raises(SimulationError) as info:
        match_mode(system, (1.0, 1.0), {"q1": -0.6, "q2": 0.5}, task="polar", params={"m_l": 0.0})
    assert isinstance(info.value, MatchingError)
    assert info.value.partial is info.value.result
    assert "q1=-0.6" in str(info.value)


def test_singular_stance_and_mode_crossing():
    """A stretched leg makes the stance pencil infinite: a ModelError naming the
    configuration. Matching from a configuration where the selected mode is repeated
    (matched leg, knee at 90 deg: lambda_1 = lambda_2 by eq. 13) stops with the status
    repeated_eigenvalue instead of using a meaningless derivative."""
    with pytest.raises(ModelError, match=r"not finite at x_b1=0.*stretched knee"):
        linear_modes(robots.get("jumping_leg"), stance="foot")
    res = match_mode(
        two_seg.build(gravity=False),
        (0.3, -1.0),
        {"q1": -np.pi / 4, "q2": np.pi / 4},
        task="hip",
        params={"m_l": 0.0},
        throw=False,
    )
    assert res.status == "repeated_eigenvalue" and "repeated" in res.message
    assert res.iterations == 0 and res.path.shape == (1, 2)

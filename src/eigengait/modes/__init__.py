"""Modal analysis of elastic legged robots (eigenmodes paper, Lakatos et al. RA-L 2017;
modal matching paper, Lakatos and Albu-Schaeffer RA-L 2016).

* linear modes ``lambda M w = K w`` in joint, task or constrained-stance coordinates:
  :func:`linear_modes`, :func:`mode_field`, :func:`generalized_modes`;
* eigenvalue and eigenvector derivatives (Appendix B of the modal matching paper), checked
  by CasADi AD of the eigen-solve and finite differences: :func:`mode_derivatives`;
* modal coordinates ``q = q0 + W z`` and eqs. 14-17: :func:`modal_dynamics`;
* nonlinear eigenvectors (Definitions 1 and 2): :func:`eigenvector_residual`,
  :func:`simulate_on_mode`, :func:`mode_distance`;
* modal matching of the configuration (eqs. 17-18): :func:`match_mode`,
  :func:`simulate_deflection`;
* modal dynamics matching of design parameters (Problem 1): :func:`match_design`,
  :func:`match_invariance`;
* the reproduced numbers beside the published ones: :mod:`eigengait.papers.modes_reference`.

See ``docs/modes.md``.
"""

from eigengait.modes.coordinates import ModalDynamics, bias_force, coriolis_force, modal_dynamics
from eigengait.modes.derivatives import (
    direction_coordinates,
    eigenpair_derivative,
    eigenpair_derivative_ad,
    eigenpair_derivative_fd,
    mode_derivatives,
)
from eigengait.modes.design import match_design, match_invariance
from eigengait.modes.invariance import eigenvector_residual, mode_distance, simulate_on_mode
from eigengait.modes.linear import (
    ModeOptions,
    angle_between,
    generalized_modes,
    linear_modes,
    mode_field,
    select_mode,
)
from eigengait.modes.matching import match_mode, simulate_deflection
from eigengait.modes.pencil import ModalPencil, modal_pencil
from eigengait.modes.results import (
    DesignResult,
    InvarianceResult,
    LinearModes,
    MatchingError,
    MatchResult,
    ModeDerivatives,
    ModeDistance,
    ModeField,
)
from eigengait.modes.stance import ConstrainedStance, Stance, appendix_a_blocks

__all__ = [
    "ConstrainedStance",
    "DesignResult",
    "InvarianceResult",
    "LinearModes",
    "MatchResult",
    "MatchingError",
    "ModalDynamics",
    "ModalPencil",
    "ModeDerivatives",
    "ModeDistance",
    "ModeField",
    "ModeOptions",
    "Stance",
    "angle_between",
    "appendix_a_blocks",
    "bias_force",
    "coriolis_force",
    "direction_coordinates",
    "eigenpair_derivative",
    "eigenpair_derivative_ad",
    "eigenpair_derivative_fd",
    "eigenvector_residual",
    "generalized_modes",
    "linear_modes",
    "match_design",
    "match_invariance",
    "match_mode",
    "modal_dynamics",
    "modal_pencil",
    "mode_derivatives",
    "mode_distance",
    "mode_field",
    "select_mode",
    "simulate_deflection",
    "simulate_on_mode",
]

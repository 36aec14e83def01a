"""Simulation layer: event-exact integration, sensitivities, batches, scipy reference.

* :func:`simulate`: a run with its event log, dense samples and (optionally) exact
  sensitivities;
* :class:`FlowMap`: the same hybrid flow map as one CasADi Function, for fast, batched,
  compiled and differentiated evaluation;
* :func:`simulate_reference`: an independent scipy ``solve_ivp`` backend for cross-checks.
"""

from eigengait.sim.codegen import CodegenWarning, compile_function
from eigengait.sim.flowmap import FlowMap, FlowMapResult
from eigengait.sim.reference import simulate_reference
from eigengait.sim.segment import SimOptions
from eigengait.sim.simulate import simulate
from eigengait.sim.trajectory import Event, Sensitivities, Trajectory

__all__ = [
    "CodegenWarning",
    "Event",
    "FlowMap",
    "FlowMapResult",
    "Sensitivities",
    "SimOptions",
    "Trajectory",
    "compile_function",
    "simulate",
    "simulate_reference",
]

"""Simulation layer: event-exact integration, sensitivities, batches, scipy reference."""

from eigengait.sim.segment import SimOptions
from eigengait.sim.simulate import simulate
from eigengait.sim.trajectory import Event, Sensitivities, Trajectory

__all__ = ["Event", "Sensitivities", "SimOptions", "Trajectory", "simulate"]

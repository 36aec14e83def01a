"""eigengait: elastic legged robots that move by their natural dynamics.

Public API (see README and docs/):

* ``eigengait.model``: build hybrid systems (``HybridSystemBuilder``, ``PlanarMultibody``);
* ``eigengait.sim``: ``simulate``, ``simulate_reference`` (scipy), ``FlowMap`` (fast,
  batched, differentiable runs to an event);
* ``eigengait.robots``: the model zoo (``robots.get("slip")``).
"""

__version__ = "0.1.0"

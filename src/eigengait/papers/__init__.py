"""The reproductions: one module per source document, each holding that document's
published values as cited literals, the functions that compute ours with the public
library API, and its figures.

* :mod:`~eigengait.papers.eigenmodes`: Lakatos, Friedl, Albu-Schaeffer, "Eigenmodes of
  nonlinear dynamics: definition, existence, and embodiment into legged robots with
  elastic elements", RA-L 2017;
* :mod:`~eigengait.papers.modal_matching`: Lakatos, Albu-Schaeffer, "Modal matching: an
  approach to natural compliant jumping control", RA-L 2016;
* :mod:`~eigengait.papers.oja`: Stratmann, Lakatos, Oezparpucu, Albu-Schaeffer, "Legged
  elastic multibody systems: adjusting limit cycles to close-to-optimal energy
  efficiency" (modal bang-bang control with Oja's rule), RA-L 2017;
* :mod:`~eigengait.papers.quadruped`: Calzolari et al., trotting and pronking through
  eigenmanifolds, RA-L 2023;
* :mod:`eigengait.papers.book`: the book *Fast Motions in Biomechanics and Robotics*
  (one module per chapter).

Every reproduced quantity is a ledger row (:mod:`~eigengait.papers.ledger`) with its
claim, kind, published value, ours, tolerance and verdict;
:mod:`~eigengait.papers.registry` lists the reproductions and runs them.
"""

from eigengait.papers.registry import (
    REPRODUCTIONS,
    SEEDS,
    Reproduction,
    reproduction_plan,
    run_reproduction,
    seed_keys,
)

__all__ = [
    "REPRODUCTIONS",
    "SEEDS",
    "Reproduction",
    "reproduction_plan",
    "run_reproduction",
    "seed_keys",
]

"""Indicator extraction, source §4.3.1: a self-organising map ranks the channels behind the concentration.

- :mod:`pplc.som.estimator` — :class:`SOM`, the seeded map with cosine winners
  (eq. 11-13), and :func:`best_matching_units`;
- :mod:`pplc.som.contribution` — :func:`contribution_degrees` (Table 3);
- :mod:`pplc.som.stage` — the workflow stage (``Params``, ``run``, the
  component planes figure).
"""

from pplc.som.contribution import contribution_degrees
from pplc.som.estimator import SOM, best_matching_units

__all__ = ["SOM", "best_matching_units", "contribution_degrees"]

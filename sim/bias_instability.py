"""Bias instability of the simulated sensors: the flat-floor Gauss-Markov sum of the Allan noise model.

The model itself lives in companion/northfinding/allan_model.py (one definition for the simulator and
the estimator's fitted drift model).
"""

from companion.northfinding.allan_model import (
    GaussMarkovSum,
    flat_floor_sum,
    gauss_markov_avar,
)

__all__ = ["GaussMarkovSum", "flat_floor_sum", "gauss_markov_avar"]

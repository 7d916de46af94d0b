"""What TVD-D1 computes in Python before the compiled law tracks it (law.py). Pure.

The other controllers (the paper's SMC, smc_smooth, Lloyd) run whole in the compiled law; TVD-D1
of Lee, Diaz-Mercado and Egerstedt needs its neighbour terms (centroid Jacobians, dC/dt and the
b_j its neighbours broadcast), which the agent's core builds from its cell and field, so its
desired velocity is formed here and handed to the law.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from uav_agent.tvd import tvd_velocity


@dataclass(frozen=True)
class NeighbourTerms:
    """What TVD-D1 needs beyond the agent's own state: computed from its own cell and field,
    plus the b_j its Voronoi neighbours broadcast."""

    jacobians: Mapping[int, np.ndarray]  # dC_i/dp_j (2x2) for j in N_i and i
    centroid_rate: np.ndarray  # dC_i/dt [m/s]
    neighbour_b: Mapping[int, np.ndarray]  # b_j [m/s] from the neighbours' beacons
    agent_id: int


def tvd_desired(error: np.ndarray, terms: NeighbourTerms, kappa: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """(b_i, p_dot) of TVD-D1 [m/s]: b_i = kappa (C_i - p_i) + dC_i/dt, shared with the
    neighbours (AgentState.tvd_b), and p_dot = b_i + sum_j dC_i/dp_j b_j (tvd.py) for the error
    e = p_i - C_i [m]."""
    b = -kappa * error + terms.centroid_rate
    return b, tvd_velocity(b, terms.jacobians, terms.neighbour_b, terms.agent_id)

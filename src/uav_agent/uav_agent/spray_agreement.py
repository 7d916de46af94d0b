"""When the swarm starts spraying: one rule every agent applies to the same beacons. Pure.

The paper sprays once the UAVs have settled on the centroidal Voronoi configuration (sections I
and III). At every radio step each agent looks at the beacons of that step it holds (its own
included) and starts spraying when

1. every live agent's beacon reports `converged` (|e_i| < tolerance for the hold time), or
2. some live agent's beacon already reports `spraying` (the decision spreads to a restarted or
   rejoining agent), or
3. the sim time has reached `deadline`: a late-converging agent does not block the swarm forever.

Lost agents block nobody: an agent that misses its beacon timeout is no longer live, so its flag
is not in the set. The decision is latched: once spraying, an agent sprays to the end and keeps
tracking its moving centroid. In lockstep every agent holds the same beacons of step k, so every
agent starts at the same step.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping


@dataclass(frozen=True)
class BeaconFlags:
    """What the rule reads from one beacon."""

    converged: bool
    spraying: bool


def swarm_starts_spraying(flags: Mapping[int, BeaconFlags], t: float, deadline: float) -> bool:
    """Rule of the module docstring for one radio step at sim time t [s]."""
    if not flags:
        return False
    if any(f.spraying for f in flags.values()):
        return True
    return all(f.converged for f in flags.values()) or t >= deadline - 1e-9

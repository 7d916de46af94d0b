"""Each UAV's downward oil sensor, simulated from the true thickness field. Pure.

A sample sees the cells of its square footprint (swarm_common.observation) and reports, per
cell: the true thickness with log-normal noise when it is at least the detection limit (none
with the false-negative rate), none below it (the detection limit with the false-positive
rate: a look-alike). Every draw comes from the run's seed, the agent and the step, so a
lockstep run and the reference see the same numbers (docs/sensing.md).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm_common.grid import Field
from swarm_common.observation import Observation, footprint_cells, footprint_half_width

STREAM = 40  # keeps the sensor's draws apart from the world's other seeded draws


@dataclass(frozen=True)
class SensorModel:
    """The measurement model of every UAV's sensor in a run."""

    half_width: float  # half side of the footprint [m]
    detection_limit: float  # [m]
    noise: float  # sigma of the log of the multiplicative noise [1]
    false_positive: float  # [1]
    false_negative: float  # [1]
    seed: int

    @classmethod
    def of(cls, mission: Any, seed: int) -> 'SensorModel':
        return cls(footprint_half_width(mission.spray_height, mission.sensor_fov),
                   float(mission.sensor_detection_limit), float(mission.sensor_noise),
                   float(mission.sensor_false_positive), float(mission.sensor_false_negative),
                   int(seed))


def measure(model: SensorModel, truth: np.ndarray, agent_id: int, k: int) -> np.ndarray:
    """The thickness the sensor reports for true thicknesses truth [m] at step k."""
    truth = np.asarray(truth, float)
    rng = np.random.default_rng((model.seed, STREAM, agent_id, k))
    u_miss, u_look, eps = rng.random(truth.size), rng.random(truth.size), \
        rng.standard_normal(truth.size)
    seen = (truth > 0.0) & (truth >= model.detection_limit)
    s = model.noise
    # Mean-preserving: E[exp(s eps - s^2 / 2)] = 1.
    noisy = truth * np.exp(s * eps - 0.5 * s * s) if s > 0.0 else truth.copy()
    out = np.where(seen & (u_miss >= model.false_negative), noisy, 0.0)
    return np.where(~seen & (u_look < model.false_positive), model.detection_limit, out)


def observe(model: SensorModel, truth: Field, agent_id: int, k: int, t_ns: int,
            x: float, y: float) -> Observation:
    """What agent_id's sensor reports at step k (sim time t_ns [ns]) over (x, y) [m, map]."""
    cells = footprint_cells(truth.grid, x, y, model.half_width)
    values = measure(model, truth.data.ravel()[cells], agent_id, k)
    return Observation(agent_id, t_ns, cells, values, model.half_width)


def true_detection(obs: Observation, truth: Field, threshold: float) -> bool:
    """The sample reports oil on a cell where the truth holds more than threshold [m]: a
    detection, not a look-alike."""
    flat = truth.data.ravel()
    return bool(np.any((obs.thickness > 0.0) & (flat[obs.cells] > threshold)))

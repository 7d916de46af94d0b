"""The agent's plain steps (AgentCore.plain_step, run by swarm_wake's compiled AgentPath between
radio steps): the command and state of step() in the cases the node hands to it. Pure: no rclpy."""
from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_common.errors import ConfigError
from swarm_common.grid import Field, Grid
from swarm_common.mission import MissionConfig
from swarm_common.step_path import step_path
from swarm_common.timebase import NS
from uav_agent.config import AgentConfig
from uav_agent.core import AgentCore

pytestmark = pytest.mark.unit

DT = 20_000_000  # 50 Hz [ns]


def square_oil(value: float = 1e-3) -> Field:
    """Uniform oil on the default 20 m square: the lone agent's centroid is (10, 10)."""
    return Field(Grid(0.0, 0.0, 1.0, 20, 20), np.full((20, 20), value), 0.0, 'oil_thickness', 'm')


def core_of(agent: dict | None = None, mission: dict | None = None) -> AgentCore:
    core = AgentCore(0, AgentConfig.resolve(agent or {}), MissionConfig.resolve(mission or {}))
    p = np.array([2.0, 3.0])
    core.hear(0.0, p, {0: core.beacon(0, p, np.zeros(2))})
    core.set_field(square_oil())
    return core


def test_a_plain_step_starts_its_filter_on_the_centroid_as_step_does():
    # The eq. 17 filter starts at the cell's centroid, (10, 10) by symmetry, so the error
    # e = p - C^a of the first step is (-8, -7) whatever the controller's gains.
    core = core_of()
    assert core.plain
    core.plain_step(0, 2.0, 3.0, 0.5, 0.0)
    assert core.last_error_norm == pytest.approx(math.hypot(8.0, 7.0), abs=1e-9)
    assert not core.converged


@pytest.mark.parametrize('mission', [{}, {'actuator_tau': 0.15, 'accel_limit': 0.5},
                                     {'dynamics': 'single_integrator'}])
def test_plain_steps_give_steps_commands_and_state_to_the_bit(mission):
    a, b = core_of(mission=mission), core_of(mission=mission)
    p, v = np.array([2.0, 3.0]), np.array([0.5, -0.25])
    for k in range(1, 60):
        t_ns = k * DT
        got = a.step(t_ns / NS, p, v)
        u = b.plain_step(t_ns, float(p[0]), float(p[1]), float(v[0]), float(v[1]))
        assert u == (float(got.u[0]), float(got.u[1]))
        assert (b.last_error_norm, b.converged) == (a.last_error_norm, a.converged)
        assert b.applied.tolist() == a.applied.tolist()
        assert b.last_tvd_b.tolist() == a.last_tvd_b.tolist()
        v = v + 0.02 * np.asarray(got.u)  # a crude vehicle: any motion the two see alike
        p = p + 0.02 * v


def test_a_core_that_needs_more_than_the_law_is_not_plain():
    assert core_of().plain
    assert not core_of(mission={'body_radius': 0.5}).plain  # the buffered cell
    assert not core_of({'controller': 'tvd'}).plain  # neighbour terms
    assert not core_of({'safety_filter': 'cbf'}, {'body_radius': 0.5}).plain
    assert not AgentCore(0, AgentConfig.resolve({}), MissionConfig.resolve({})).plain  # no cell


def test_spill_step_path_is_compiled_by_default_and_a_bad_value_is_named(monkeypatch):
    monkeypatch.delenv('SPILL_STEP_PATH', raising=False)
    assert step_path() == 'compiled'
    monkeypatch.setenv('SPILL_STEP_PATH', 'python')
    assert step_path() == 'python'
    monkeypatch.setenv('SPILL_STEP_PATH', 'fast')
    with pytest.raises(ConfigError, match="SPILL_STEP_PATH = 'fast': expected one of compiled"):
        step_path()

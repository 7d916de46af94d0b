"""Mission-wide parameters every node of a run shares (the `/**` section of a scenario). Pure."""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Mapping

from swarm_common.paramspec import Param, config_type
from swarm_common.tiles import effective_tile

DYNAMICS = ('double_integrator', 'single_integrator')

MISSION_SPECS = [
    Param('agents', 10, 'number of agents in the run; ids 0..agents-1', 1, 1000),
    Param('control_rate', 50.0, 'control steps per second; <= M/eps keeps eq. 18 stable [Hz]',
          0.1, 10000.0),
    Param('radio_rate', 10.0, 'beacons per second on /swarm/states; divides control_rate [Hz]',
          0.01, 10000.0),
    Param('density_period', 1.0, 'period of density-field updates [s]', 1e-3, 3600.0),
    Param('workspace', [0.0, 0.0, 20.0, 0.0, 20.0, 20.0, 0.0, 20.0],
          'convex workspace polygon G, flat [x0, y0, x1, y1, ...] [m, map]', -1e7, 1e7),
    Param('spray_height', 1.0, 'flight height h [m]', 0.01, 1000.0),
    Param('spray_angle', 30.0, 'full cone angle of the spray nozzle [deg]', 0.1, 179.0),
    Param('spray_flow_rate', 1e-4, 'dispersant flow of one spraying UAV [m^3/s]', 0.0, 1e3),
    # The vehicle: the world integrates it, every agent plans for it.
    Param('dynamics', 'double_integrator', 'vehicle model: double_integrator (eq. 19, the '
          'command an acceleration on /uav_<i>/cmd_accel) or single_integrator (p_dot = u, the '
          'command a velocity on /uav_<i>/cmd_vel)', choices=DYNAMICS),
    # PX4 v1.14 mc_pos_control_params.c, MPC_ACC_HOR_MAX = 5 m/s^2 (the default horizontal
    # acceleration limit of a PX4 multicopter); paper_table1 sets 0 for the paper's case.
    Param('accel_limit', 5.0, 'bound on |commanded acceleration|, applied by the world to every '
          'command and by each agent to its own; 0 = none [m/s^2]', 0.0, 1e4),
    Param('actuator_tau', 0.0, 'first-order actuator lag: the applied acceleration (double '
          'integrator) or velocity (single integrator) follows the command with this time '
          'constant; 0 = ideal [s]', 0.0, 100.0),
    # Issue 14: a real radio does not reach every peer.
    Param('radio_range', 0.0, 'range of the inter-UAV radio: an agent uses only beacons sent '
          'from within it, and its cell is the r-limited Voronoi cell, V_i within the disk of '
          'radius r/2 about p_i (Cortes, Martinez, Bullo 2005); 0 = unlimited [m]', 0.0, 1e7),
    # The fast path is the default: with a range, beacons go on tiles of twice the range.
    Param('radio_tile', -1.0, 'side of the square tiles the beacons are published on '
          '(/swarm/tile/x<ix>_y<iy>; each agent hears the tiles within one side of it), at '
          'least radio_range; -1 = 2 x radio_range when a range is set, else one topic; '
          '0 = one topic, /swarm/states, that every agent hears [m]', -1.0, 1e7),
    # Issue 15: the spill model removes the oil the world's deposits disperse.
    Param('removal', False, 'dispersant removes the oil it lands on: the world sends each '
          "density period's deposits on /world/deposits and the spill model publishes the "
          'remaining surface oil; false reproduces the paper (the oil stays)'),
    Param('body_radius', 0.0, 'radius of the disk each UAV occupies; > 0 keeps every goal in the '
          'buffered Voronoi cell (Zhou et al. 2017) and counts separation violations [m]',
          0.0, 1e4),
    Param('safety_margin', 0.1, 'clearance kept between two bodies on top of 2 body_radius '
          '(random starts and the safety filter), and half of it from a body to the workspace '
          'edge [m]', 0.0, 1e4),
]

MissionConfig = config_type('MissionConfig', MISSION_SPECS, '/**', 'The mission-wide parameters '
                            '(the `/**` section), typed and frozen; every node holds them all.')


def mission_config(values: Mapping[str, Any]) -> Any:
    """The MissionConfig of validated values, its radio_tile made effective: tiles wherever a
    radio range is set, unless the run chose (tiles.effective_tile)."""
    m = MissionConfig.of(values)
    return replace(m, radio_tile=effective_tile(m.radio_tile, m.radio_range))


def spray_radius(height: float, angle_deg: float) -> float:
    """Actuation radius r = h tan(angle / 2) of the circle S_i [m] (angle = full cone [deg])."""
    return height * math.tan(math.radians(angle_deg) / 2.0)


def command_topic(dynamics: str) -> str:
    """The name, relative to /uav_<i>, of a vehicle's command topic: cmd_vel (a velocity) for a
    single integrator, cmd_accel (an acceleration) for a double integrator; its type says what
    the command means."""
    return 'cmd_vel' if dynamics == 'single_integrator' else 'cmd_accel'


def radio_divider(control_rate: float, radio_rate: float) -> int:
    """Control steps per radio step, >= 1 (the radio rate is rounded to a divisor)."""
    return max(1, int(round(control_rate / radio_rate)))



"""Mission-wide parameters every node of a run shares (the `/**` section of a scenario). Pure."""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Mapping

from swarm_common.paramspec import Param, config_type
from swarm_common.tiles import effective_tile

DYNAMICS = ('double_integrator', 'single_integrator')
KNOWLEDGE = ('oracle', 'forecast', 'none')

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
    # Issue 40: what the agents know of the oil (docs/sensing.md). The world and the tools
    # always read the truth; agents read it only as the oracle.
    Param('knowledge', 'oracle', "what the agents know of the oil: oracle (the true field, the "
          "paper's case), forecast (a drift forecast on /spill/forecast and their own "
          'sensors) or none (a flat prior over search_box and their own sensors)',
          choices=KNOWLEDGE),
    # NOAA OR&R issued the Deepwater Horizon surface-oil trajectory forecasts once a day
    # (NOAA Office of Response and Restoration, "Deepwater Horizon trajectory maps", 2010):
    # a mission of minutes to hours flies on one forecast.
    Param('forecast_period', 86400.0, 'knowledge forecast: a forecast is issued at every '
          'multiple of this period, from where the true slick is then (an observation '
          'flight; the first from the release), and sent frame by frame at the density '
          'period; a multiple of density_period [s]', 1e-3, 1e8),
    Param('search_box', [0.0, 0.0, 0.0, 0.0], "knowledge none: [x0, y0, x1, y1] the agents' "
          'flat prior covers; all zeros = the bounding box of the workspace [m, map]',
          -1e7, 1e7),
    # FLIR Vue Pro 640 with its 13 mm lens (FLIR, Vue Pro datasheet): 45 x 37 deg; the
    # footprint is taken square on the wider angle.
    Param('sensor_fov', 45.0, "full field of view of each UAV's downward oil camera; the "
          'footprint is a square of side 2 spray_height tan(fov / 2) [deg]', 0.1, 179.0),
    # Bonn Agreement Oil Appearance Code (Bonn Agreement Counter Pollution Manual, ch. 4):
    # rainbow from 0.3 um; sheen below it is barely seen and cannot be given a thickness.
    Param('sensor_detection_limit', 3e-7, 'the camera reports oil thinner than this as none '
          '[m]', 0.0, 1.0),
    # A code's thickness band spans a factor of 10 (metallic 5-50 um): an observer's
    # thickness within it is uncertain by a factor of about 1.35 (an assumption).
    Param('sensor_noise', 0.3, 'log-normal multiplicative noise of a measured thickness, '
          'sigma of its logarithm; 0 = exact [1]', 0.0, 5.0),
    # Look-alikes (wind slicks, biogenic films, weed) are the common false alarms of oil
    # remote sensing (Fingas and Brown, Mar. Pollut. Bull. 83, 2014); the rates are assumed.
    Param('sensor_false_positive', 0.01, 'probability that a clean cell seen is reported as '
          'oil at the detection limit [1]', 0.0, 1.0),
    Param('sensor_false_negative', 0.05, 'probability that an oiled cell seen is reported as '
          'none [1]', 0.0, 1.0),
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




def sensing(mission: Any) -> bool:
    """The agents find the oil with their sensors (knowledge forecast or none), not the truth."""
    return mission.knowledge != 'oracle'

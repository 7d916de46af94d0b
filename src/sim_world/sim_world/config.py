"""Parameters of the world (the `sim_world` section of a scenario). Pure."""
from swarm_common.paramspec import Param, config_type

NO_AGENT_FLEW = 3  # the world's exit code when no agent was ready within start_timeout

WORLD_SPECS = [
    Param('mode', 'lockstep', 'lockstep (deterministic) or realtime (wall-clock timer)',
          choices=('lockstep', 'realtime')),
    Param('seed', 0, 'seed of initial positions and disturbance phases', 0, 2 ** 31 - 1),
    Param('initial_box', [10.0, 10.0, 18.0, 18.0],
          'box the agents start in, uniform random [xmin, ymin, xmax, ymax] [m, map]',
          -1e7, 1e7),
    Param('initial_layout', 'box', 'where the agents start: uniform random in initial_box, or '
          'at initial_positions', choices=('box', 'positions')),
    Param('initial_positions', [0.0, 0.0], 'initial_layout positions: [x0, y0, x1, y1, ...], '
          'one pair per agent [m, map]', -1e7, 1e7),
    Param('disturbance_alpha', 0.5, 'amplitude alpha of eq. 19 [m/s^2]', 0.0, 1e3),
    Param('disturbance_omega', 2.0, 'angular frequency omega of eq. 19 [rad/s]', 0.0, 1e4),
    Param('disturbance_random_phase', False, 'a random phase per agent instead of 0'),
    Param('substeps', 4, 'exact integration pieces per control step', 1, 1000),
    Param('max_speed', 0.0, 'speed bound, 0 = none [m/s]', 0.0, 1e4),
    Param('duration', 312.0, 'mission length in sim time [s]', 0.0, 1e7),
    Param('metrics_rate', 10.0, 'coverage metrics per second of sim time [Hz]', 0.01, 1e4),
    Param('start_timeout', 120.0, 'wall time to wait for every agent at start [s]', 0.1, 1e5),
    Param('oil_threshold', 1e-6, 'oil thickness above which dispersant counts as on oil [m]',
          0.0, 1e3),
    Param('dor', 20.0, 'dispersant-to-oil ratio 1 : DOR; a cell uses thickness / DOR [1]',
          1e-3, 1e6),
    # Holder, Conmy, Venosa 2015 (J. Environ. Prot. 6:628, doi:10.4236/jep.2015.66057): Corexit
    # 9500 in EPA's Baffled Flask Test dispersed 3.4 % to 93 % of 23 crude oils at 15 C; 0.5 is
    # the middle of that range, not a property of any one oil.
    Param('dispersant_effectiveness', 0.5, 'share of the DOR a deposit achieves: dispersant D '
          'on a cell disperses min(oil, effectiveness x DOR x D) (removal on) [1]', 0.0, 1.0),
    Param('aircraft_swath_width', 1.0, 'baseline aircraft: width of one spray swath [m]',
          1e-6, 1e6),
    # Issue 15's sorties. Air Tractor AT-802A (Air Tractor, AT-802A specifications): hopper
    # 3,104 L (820 US gal). Application rate 5 US gal/acre = 4.68e-6 m^3/m^2, the commonly
    # planned dispersant dose (NOAA, Dispersant Application Observer Job Aid, 2007). The
    # turnaround depends on the airfield's distance: 1 h is an assumption, set it for yours.
    Param('aircraft_hopper_volume', 3.104, 'baseline aircraft: dispersant per sortie [m^3]',
          1e-9, 1e6),
    Param('aircraft_application_rate', 4.68e-6, 'baseline aircraft: dispersant per sea area '
          '[m^3/m^2]', 1e-12, 1.0),
    Param('aircraft_turnaround', 3600.0, 'baseline aircraft: time between sorties [s]',
          1.0, 1e7),
    Param('dose_period', 10.0, 'sim time between /world/dose maps (and one at the end) [s]',
          1e-3, 1e7),
    Param('step_timeout', 10.0, 'wall time to wait for an agent command before declaring it '
          'lost [s]', 0.01, 1e5),
    # A simulator that falls behind the wall clock slows down rather than bursting, as
    # Gazebo's real-time factor does under load: steps integrated back to back to catch up
    # after a stall of the world's own gave the agents no time to answer the odometry between
    # them (2.5 to 3.9 % of steps on a stale command at N = 10, 50 Hz, measured; 0 % so).
    Param('realtime_reaction', 0.25, 'realtime: the least wall time between sending the '
          'odometry of a step and integrating the next, as a share of the control period; '
          'the world slows (real-time factor below 1) rather than catch up by bursting. '
          '0 = keep to the wall clock and burst [1]', 0.0, 1.0),
]

WorldConfig = config_type('WorldConfig', WORLD_SPECS, 'sim_world', 'The world\'s parameters (the '
                          '`sim_world` section), typed and frozen.')

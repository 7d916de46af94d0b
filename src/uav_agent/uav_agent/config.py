"""Parameters of one agent (the `/**/uav_agent` section of a scenario). Pure."""
from swarm_common.paramspec import Param, config_type

CONTROLLERS = ('smc', 'smc_smooth', 'lloyd', 'tvd')

AGENT_SPECS = [
    Param('agent_id', 0, "this agent's 0-based id; its namespace is /uav_<id>", 0, 999),
    Param('controller', 'smc', 'control law', choices=CONTROLLERS),
    Param('beta', 2.0, 'sliding-surface gain beta of eq. 10 [m^(1/2)/s]', 1e-6, 1e3),
    Param('m_gain', 5.0, 'switching gain M of eq. 11 [m/s^2]', 0.0, 1e4),
    Param('eps', 0.1, 'boundary layer epsilon of eq. 18 [m/s]', 1e-6, 1e3),
    Param('delta', 1e-4, 'regularisation of |z1|^(-1/2) in eq. 11 [m]', 1e-12, 1.0),
    Param('lambda_margin', 1.0, 'delta_lambda of eq. 12, lambda = beta + delta_lambda',
          0.0, 1e3),
    Param('accel_max', 0.0, "this agent's own bound on |u| on top of the mission's "
          'accel_limit, 0 = none [m/s^2]', 0.0, 1e4),
    Param('xi', 1.0, 'damping ratio xi of the eq. 17 filter [1]', 1e-3, 100.0),
    Param('theta', 5.0, 'natural frequency theta of the eq. 17 filter [rad/s]', 1e-3, 1e4),
    Param('tolerance', 0.1, 'tracking error below which the agent counts as converged [m]',
          1e-9, 1e6),
    Param('hold_time', 2.0, 'time the error must stay below tolerance [s]', 0.0, 1e6),
    # smc_smooth (super_twisting.py): Levant's gains k1 = 1.5 sqrt(L), k2 = 1.1 L with L = 2.
    Param('sta_k1', 2.12, 'smc_smooth: super-twisting gain k1 [m^(1/2)/s^2]', 0.0, 1e4),
    Param('sta_k2', 2.2, 'smc_smooth: super-twisting gain k2 [m/s^3]', 0.0, 1e4),
    Param('z1_layer', 0.01, 'smc_smooth: boundary layer on z1 of the sliding surface [m]',
          1e-9, 1e4),
    Param('lloyd_kappa', 1.0, 'lloyd on a single integrator: gain of p_dot = kappa (C - p) '
          '[1/s]', 0.0, 1e4),
    Param('lloyd_kp', 1.0, 'lloyd: proportional gain [1/s^2]', 0.0, 1e4),
    Param('lloyd_kd', 2.0, 'lloyd: derivative gain [1/s]', 0.0, 1e4),
    Param('tvd_kappa', 1.0, 'tvd: gain kappa toward the centroid [1/s]', 0.0, 1e4),
    Param('tvd_kv', 5.0, 'tvd: inner velocity-loop gain [1/s]', 0.0, 1e4),
    # The safety filter (safety_filter.py; Wang, Ames, Egerstedt, IEEE T-RO 2017): on by
    # default wherever bodies are set (body_radius > 0), under every controller.
    Param('safety_filter', 'cbf', 'collision and boundary filter of every command when '
          'body_radius > 0: cbf (barrier-certificate QP per agent) or off (the buffered cell '
          'and stopping-point cut alone)', choices=('cbf', 'off')),
    Param('safety_gamma', 5.0, 'class-K gain of the barrier condition h_dot >= -gamma h; '
          'gamma x control period <= 1 [1/s]', 1e-3, 1e4),
    Param('safety_disturbance', -1.0, 'bound on the acceleration disturbance |g| the filter is '
          'robust to; -1 = the world\'s eq. 19 amplitude, disturbance_alpha x sqrt(2) (it acts '
          'on both axes) [m/s^2]', -1.0, 1e4),
    # PX4 v1.14 MPC_ACC_HOR_MAX = 5 m/s^2: the braking the filter plans with when the mission
    # sets no accel_limit (the paper's unbounded case; no guarantee then, the log says so).
    Param('safety_accel', 5.0, 'braking the filter plans with when accel_limit is 0 [m/s^2]',
          1e-3, 1e4),
    # Runtime of the node: timeouts, rates and fault injection.
    Param('peer_timeout', 5.0, 'wall time to wait for a peer beacon before dropping it [s]',
          0.01, 1e5),
    Param('ready_timeout', 30.0, 'wall time to wait for every peer at start before going on '
          'with those heard [s]', 0.1, 1e5),
    Param('join_listen', 1.0, 'wall time to listen to the radio and the graph once every peer is '
          'heard, before flying (a twin with my id shows itself) [s]', 0.0, 1e3),
    Param('stale_timeout', 1.0, 'realtime: sim age after which a beacon is ignored [s]',
          0.01, 1e5),
    Param('status_rate', 10.0, 'AgentStatus messages per second of sim time [Hz]', 0.01, 1e4),
    Param('null_agent', False, 'benchmark: follow the protocol but compute nothing (u = 0)'),
    Param('radio_mute', False, 'fault injection: never broadcast a beacon'),
    Param('start_hints', [0.0], 'where the agents start, [x0, y0, x1, y1, ...] one pair per '
          'agent [m, map] (mission.sh writes them from the world\'s layout): with tiles an '
          'agent makes the readers and the writer of its start at construction, not at its '
          'first odometry; any other length (the default [0.0]) = not known', -1e7, 1e7),
    Param('command_drop_fraction', 0.0, 'fault injection, lockstep: withhold this fraction of '
          'the commands at their step (drawn per agent and step), each sent only when the '
          'world asks for it again, as a command lost to a reader not yet matched would be',
          0.0, 1.0),
    Param('radio_drop_fraction', 0.0, 'fault injection: drop this fraction of received beacons '
          '(Bernoulli, drawn per receiver, sender and radio period: lockstep stays '
          'reproducible)', 0.0, 1.0),
    Param('radio_burst_good_s', 0.0, 'fault injection, Gilbert-Elliott burst loss per link: '
          'mean time in the good state [s]; 0 = no burst loss', 0.0, 1e6),
    Param('radio_burst_bad_s', 0.5, 'Gilbert-Elliott: mean time in the bad state [s]',
          0.0, 1e6),
    Param('radio_burst_loss_good', 0.0, 'Gilbert-Elliott: loss probability in the good state',
          0.0, 1.0),
    Param('radio_burst_loss_bad', 1.0, 'Gilbert-Elliott: loss probability in the bad state',
          0.0, 1.0),
    Param('radio_latency', 0, 'radio latency in radio periods: in lockstep a radio step builds '
          'its cell from the beacons sent this many radio periods before (none before the '
          'first arrives); realtime has the transport\'s own latency', 0, 1000),
    Param('radio_reliability', 'reliable', '/swarm/states QoS: reliable, or best_effort (a lossy '
          'radio that never retransmits; realtime mode); every agent of a run must agree',
          choices=('reliable', 'best_effort')),
    Param('spray', True, 'take part in the dispersant phase (false: never spray)'),
    # Issue 15. Bonn Agreement Oil Appearance Code (Bonn Agreement Counter Pollution Manual,
    # ch. 4): sheen < 0.3 um, rainbow 0.3-5 um, metallic 5-50 um, true colours > 50 um; the
    # scenarios spray from metallic on (5 um), not sheen and rainbow, which dispersant cannot
    # treat usefully. 0 keeps the nozzle open over any water (the paper's rule).
    Param('nozzle_threshold', 0.0, 'in the dispersant phase, open the nozzle only where the oil '
          'under the UAV (the density cell holding it) is thicker than this; 0 = always open '
          '[m]', 0.0, 1e3),
    # Issue 15: a finite tank and a refill base. DJI Agras T30 (DJI, Agras T30 specifications):
    # operating tank 30 L (0.03 m^3), max spray rate 8 L/min, max operating speed 7 m/s; the
    # realistic scenario uses them. 0 = unlimited, the paper's case.
    Param('tank_volume', 0.0, 'dispersant tank of this UAV; when it holds less than one radio '
          'period of spray, the UAV leaves for refill_base; 0 = unlimited [m^3]', 0.0, 1e3),
    Param('refill_base', [0.0, 0.0], 'where an empty UAV refills (a ship, a shore station) '
          '[m, map]', -1e7, 1e7),
    Param('refill_time', 60.0, 'time at the base to fill the tank (no datasheet gives it: a '
          "crew's tank swap, an assumption) [s]", 0.0, 1e6),
    Param('refill_radius', 1.0, 'distance to the base (and back to where it left) that counts as '
          'arrived [m]', 1e-3, 1e5),
    Param('transit_speed', 1.0, 'speed of the transit to and from the base [m/s]', 1e-3, 1e3),
    Param('transit_gain', 2.0, 'transit: velocity gain toward the goal and velocity-error gain '
          '[1/s]', 1e-3, 1e3),
    Param('spray_deadline', 120.0, 'sim time at which the swarm sprays even if some live agent '
          'has not converged [s]', 0.0, 1e7),
    # Issue 40: the belief of a sensing run (knowledge forecast or none; belief.py).
    Param('belief_memory', 300.0, 'time constant with which a cell not seen again relaxes to '
          'the prior (the forecast, or the flat prior) [s]', 1e-3, 1e9),
    # ASCE Task Committee (J. Hydraul. Eng. 122, 1996): wind drift factors of 1-6 % are used,
    # 3 % most: a forecast's slick is where the truth's is only to within its own size.
    Param('forecast_sigma', 1.0, "the forecast's uncertainty, a share of its own thickness [1]",
          0.0, 100.0),
    Param('belief_sigma_floor', 1e-6, 'uncertainty of a cell where the prior has no oil; the '
          "1 um of oil_threshold by default [m]", 0.0, 1.0),
    Param('prior_thickness', 1e-5, 'knowledge none: the flat prior over search_box, and its '
          'uncertainty [m]', 1e-12, 1.0),
    # Measured (docs/sensing.md): 1.0 drew the swarm off the oil it had found; 0.1 keeps it on
    # the oil and still visits the forecast's slick where it has not looked.
    Param('explore_weight', 0.1, 'weight of the uncertainty above the floor, (sqrt(P) - '
          'belief_sigma_floor)+, in the density the controller covers (0 = the belief alone) '
          '[1]', 0.0, 1e6),
    Param('align_gain', 0.2, "knowledge forecast: share of each sample's Gauss-Newton estimate "
          "of where the true slick is from the forecast's that moves the belief's prior (0 = "
          'never move the forecast) [1]', 0.0, 1.0),
    # A 100 bbl slick 10 min old covers about 0.12 km^2 (lehr1984_realistic: 1164 cells of
    # 100 m^2 above 1 um), a disc of 190 m: a search closes in to that scale. Measured
    # (docs/sensing.md): 150 m put more on oil than 250 m and as much as 80 m.
    Param('search_radius', 150.0, 'knowledge none: once a sample confirms oil, the flat prior '
          'becomes itself times exp(-d^2 / (2 search_radius^2)), d the distance to the nearest '
          'cell where oil was found; 0 = it stays flat [m]', 0.0, 1e7),
    Param('belief_period', 10.0, "sensing runs: each agent publishes its belief's mean on "
          '/uav_<i>/belief at every multiple of this period (the tools score it against the '
          'truth) [s]', 1e-3, 1e7),
]

AgentConfig = config_type('AgentConfig', AGENT_SPECS, '/**/uav_agent', 'One agent\'s parameters '
                          '(the `/**/uav_agent` section and its agent_id), typed and frozen.')

"""Parameters of one agent (the `/**/uav_agent` section of a scenario). Pure."""
from swarm_common.paramspec import Param

CONTROLLERS = ('smc', 'lloyd', 'tvd')

AGENT_SPECS = [
    Param('agent_id', 0, "this agent's 0-based id; its namespace is /uav_<id>", 0, 999),
    Param('controller', 'smc', 'control law', choices=CONTROLLERS),
    Param('beta', 2.0, 'sliding-surface gain beta of eq. 10 [m^(1/2)/s]', 1e-6, 1e3),
    Param('m_gain', 5.0, 'switching gain M of eq. 11 [m/s^2]', 0.0, 1e4),
    Param('eps', 0.1, 'boundary layer epsilon of eq. 18 [m/s]', 1e-6, 1e3),
    Param('delta', 1e-4, 'regularisation of |z1|^(-1/2) in eq. 11 [m]', 1e-12, 1.0),
    Param('lambda_margin', 1.0, 'delta_lambda of eq. 12, lambda = beta + delta_lambda',
          0.0, 1e3),
    Param('accel_max', 0.0, 'bound on |u|, 0 = none [m/s^2]', 0.0, 1e4),
    Param('xi', 1.0, 'damping ratio xi of the eq. 17 filter [1]', 1e-3, 100.0),
    Param('theta', 5.0, 'natural frequency theta of the eq. 17 filter [rad/s]', 1e-3, 1e4),
    Param('tolerance', 0.1, 'tracking error below which the agent counts as converged [m]',
          1e-9, 1e6),
    Param('hold_time', 2.0, 'time the error must stay below tolerance [s]', 0.0, 1e6),
    Param('lloyd_kp', 1.0, 'lloyd: proportional gain [1/s^2]', 0.0, 1e4),
    Param('lloyd_kd', 2.0, 'lloyd: derivative gain [1/s]', 0.0, 1e4),
    Param('tvd_kappa', 1.0, 'tvd: gain kappa toward the centroid [1/s]', 0.0, 1e4),
    Param('tvd_kv', 5.0, 'tvd: inner velocity-loop gain [1/s]', 0.0, 1e4),
    Param('spray', True, 'take part in the dispersant phase (false: never spray)'),
    Param('spray_deadline', 120.0, 'sim time at which the swarm sprays even if some live agent '
          'has not converged [s]', 0.0, 1e7),
]

# The radio beacon an agent broadcasts on /swarm/states.

# stamp = sim time of the odometry it reports [s]; frame_id = map
std_msgs/Header header
# 0-based agent id, namespace /uav_<id>
uint32 agent_id
# position p_i [m, map]
geometry_msgs/Point position
# velocity v_i [m/s, map]
geometry_msgs/Vector3 velocity
# |e_i| = |p_i - C_Vi| of eq. 8 [m]
float64 tracking_error
# |e_i| has stayed below the tolerance for the hold time
bool converged
# the agent is spraying dispersant
bool spraying
# what the controller shares with its Voronoi neighbours [m/s, map]: for tvd the TVD-D1 term
# b_i = kappa (C_i - p_i) + dC_i/dt; zeros for smc and lloyd
geometry_msgs/Vector3 tvd_b

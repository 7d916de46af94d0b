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
# its payload phase: 0 covering, 1 transit to the refill base, 2 refilling,
# 3 returning; peers partition the workspace among the covering agents only
uint8 phase
# what the controller shares with its Voronoi neighbours [m/s, map]: for tvd the TVD-D1 term
# b_i = kappa (C_i - p_i) + dC_i/dt; zeros for smc and lloyd
geometry_msgs/Vector3 tvd_b
# the applied acceleration the agent models for its vehicle (its actuator lag run on its own
# commands; the command itself without a lag) [m/s^2, map]: peers' safety filters plan with it
geometry_msgs/Vector3 acceleration
# Sensing runs (knowledge forecast or none): the sender's own oil observation of its previous
# sample, shared with whoever hears this beacon (range-limited and lossy like the beacon);
# obs_stamp = its sample time [s] (zero and empty arrays: nothing shared)
builtin_interfaces/Time obs_stamp
# row-major cells of the density grid it saw (OilObservation.cells), at most 256
uint32[] obs_cells
# measured thickness of each [m]
float64[] obs_thickness
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

# Full diagnostic state of one agent's controller at one step.

# stamp = sim time of the step [s]; frame_id = map
std_msgs/Header header
# 0-based agent id
uint32 agent_id
# controller name: smc, smc_smooth, lloyd, tvd
string controller
# position p_i [m, map]
geometry_msgs/Point position
# Voronoi cell V_i, counter-clockwise vertices [m, map]
geometry_msgs/Polygon cell
# ids of the agents whose bisectors bound the cell
uint32[] neighbours
# integral of the density over the cell [field unit * m^2]
float64 cell_mass
# raw centroid C_Vi of eq. 7 [m, map]
geometry_msgs/Point centroid
# filtered centroid C^a of eq. 17 [m, map]
geometry_msgs/Point centroid_filtered
# filtered centroid velocity dC^a of eq. 17 [m/s, map]
geometry_msgs/Vector3 centroid_velocity
# filtered centroid acceleration ddC^a of eq. 17 [m/s^2, map]
geometry_msgs/Vector3 centroid_acceleration
# tracking error e_i = p_i - C_Vi of eq. 8 [m, map]
geometry_msgs/Vector3 error
# sliding surface sigma_i of eq. 10, per axis [m/s]
geometry_msgs/Vector3 sliding_surface
# acceleration command u_i of a double integrator [m/s^2, map]; zeros on a single integrator
geometry_msgs/Vector3 control
# cell cost H_i of eq. 6 with k = squared distance [field unit * m^4]
float64 cell_cost
# |e_i| has stayed below the tolerance for the hold time
bool converged
# the agent is spraying dispersant
bool spraying
# payload phase: 0 covering, 1 transit, 2 refilling, 3 returning
uint8 phase
# dispersant left in the tank [m^3]; 0 with an unlimited tank (tank_volume 0)
float64 tank_level
# refills completed since the start
uint32 refills
# velocity command u_i of a single integrator [m/s, map]; zeros on a double integrator
# (extension)
geometry_msgs/Vector3 velocity_command
# the goal the controller tracks: the centroid projected into the buffered Voronoi cell (the
# raw centroid when body_radius = 0) [m, map]
geometry_msgs/Point goal
# the radio since the start: beacons of other agents delivered to this agent
# by DDS (on /swarm/states, or the tiles it reads), of them dropped by the loss model
# (radio_drop_fraction, Gilbert-Elliott bursts), and peers' beacons its cells were built from
# (within radio_range) [1]
uint32 beacons_delivered
uint32 beacons_dropped
uint32 beacons_used
# the safety filter since the start (uav_agent/safety_filter.py; 0 when it is off): steps whose
# command it changed, and steps no command within the bound kept every body and edge clear [1]
uint32 safety_interventions
uint32 safety_infeasible
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

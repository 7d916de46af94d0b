# The nozzle command of one UAV: agent i -> sim_world on /uav_<i>/cmd_spray, once per radio step
# (before that step's cmd_accel). In lockstep the world waits for it by stamp at radio steps.

# stamp = sim time from which the state holds until the next command [s]; frame_id = map
std_msgs/Header header
# 0-based agent id, namespace /uav_<id>
uint32 agent_id
# nozzle open: spray the scenario's spray_flow_rate [m^3/s] over the circle of radius
# spray_height * tan(spray_angle / 2) [m] under the UAV
bool spraying
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

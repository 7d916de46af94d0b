# The nozzle command of one UAV: agent i -> sim_world on /uav_<i>/cmd_spray, once per radio step
# (before that step's cmd_accel). In lockstep the world waits for it by stamp at radio steps.

# stamp = sim time from which the state holds until the next command [s]; frame_id = map
std_msgs/Header header
# 0-based agent id, namespace /uav_<id>
uint32 agent_id
# nozzle open: spray the scenario's spray_flow_rate [m^3/s] over the circle of radius
# spray_height * tan(spray_angle / 2) [m] under the UAV
bool spraying

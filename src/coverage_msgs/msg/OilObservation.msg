# One UAV's downward oil sensor at one sample (sim_world -> /uav_<i>/oil_obs, the agent's own
# sensor; the world simulates it from the true thickness field, docs/sensing.md).

# stamp = sim time of the sample (a radio step) [s]; frame_id = map
std_msgs/Header header
# 0-based id of the UAV that carries the sensor
uint32 agent_id
# half side of the square footprint on the sea, flight height x tan(field of view / 2) [m]
float64 footprint_half_width
# row-major indices (row * width + col) in the density grid of the cells seen, ascending
uint32[] cells
# measured oil thickness of each cell seen [m]; 0 = no oil detected
float64[] thickness
# Bonn Agreement Oil Appearance Code of each measured thickness: 0 none, 1 sheen, 2 rainbow,
# 3 metallic, 4 discontinuous true colour, 5 continuous true colour
uint8[] bonn_code
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run.
uint32[4] mac

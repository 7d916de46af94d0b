# The radio channel at one radio step: sim_world -> /uav_<i>/radio_links with
# radio_tile > 0. The world simulates the medium, so it knows which beacons of t_k reach agent i
# (those sent from within radio_range of it). In lockstep the agent waits for exactly these
# peers' beacons on the tile topics; it still applies the range rule to what it hears itself and
# never reads a peer's position from here.

# stamp = t_k, the radio step [s]; frame_id = map
std_msgs/Header header
# the receiving agent
uint32 agent_id
# the live peers within radio_range of agent_id at t_k, ascending, agent_id not among them
uint32[] peers
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

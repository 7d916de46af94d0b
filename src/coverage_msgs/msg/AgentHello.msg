# An agent's hello: agent i -> sim_world on /swarm/hello, latched, once it
# is ready to fly (its command writer exists and its readers of the world's streams matched).
# The world starts on the agents that have sent a sealed hello of this run, not on the graph's
# count of endpoints, which an idle or foreign endpoint on a UAV's topic would fool.

# stamp: not used (0); frame_id: not used
std_msgs/Header header
# 0-based agent id, namespace /uav_<id>
uint32 agent_id
# message authentication code (swarm_common/auth.py): keyed BLAKE2b-128 under the run key over
# the topic name and this message's CDR bytes before this field, as 16 raw bytes; zeros in an
# unauthenticated run. Four uint32 so that the message ends 4-byte aligned.
uint32[4] mac

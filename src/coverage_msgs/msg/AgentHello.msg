# An agent's hello: agent i -> sim_world on /swarm/hello, latched, once it
# is ready to fly (its command writer exists and its readers of the world's streams matched).
# The world starts on the agents that have sent a sealed hello of this run, not on the graph's
# count of endpoints, which an idle or foreign endpoint on a UAV's topic would fool.

# Twins that both fly (two processes with one agent_id, each unheard by the other when it
# started): the one whose (stamp, frame_id) is the larger leaves once it hears the other's
# beacons (uav_agent/protocol.py, twin_that_flew_first).
# stamp: sim time of the agent's first step [s, sim]; frame_id: a random nonce (16 hex
# digits) drawn at start, which breaks a tie of stamps
std_msgs/Header header
# 0-based agent id, namespace /uav_<id>
uint32 agent_id
# message authentication code (swarm_common/auth.py): keyed BLAKE2b-128 under the run key over
# the topic name and this message's CDR bytes before this field, as 16 raw bytes; zeros in an
# unauthenticated run. Four uint32 so that the message ends 4-byte aligned.
uint32[4] mac

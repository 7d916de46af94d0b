# The world's sim time with the run's message authentication code, on /world/clock
# (extension). /clock stays a plain rosgraph_msgs/Clock for rclpy's time source and for tools; the
# nodes that act on time (the spill model) take it from here.

# sim time t_k [s]
rosgraph_msgs/Clock clock
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

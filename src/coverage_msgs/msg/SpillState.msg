# The spill model's state at one instant.

# stamp = sim time this state is valid at [s]; frame_id = map
std_msgs/Header header
# time since the spill began [s]
float64 age
# one entry per source
SpillSlick[] slicks
# message authentication code (extension, 0.7.0; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

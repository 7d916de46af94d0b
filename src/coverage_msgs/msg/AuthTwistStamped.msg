# A geometry_msgs/TwistStamped with the run's message authentication code (extension):
# agent i's velocity command u_i on /uav_<i>/cmd_vel (a single integrator).

# header.stamp = t_k the command holds from [s]; frame_id = map; twist.linear [m/s, map]
geometry_msgs/TwistStamped command
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

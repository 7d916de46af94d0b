# A geometry_msgs/AccelStamped with the run's message authentication code (extension):
# agent i's acceleration command u_i on /uav_<i>/cmd_accel (a double integrator).

# header.stamp = t_k the command holds from [s]; frame_id = map; accel.linear [m/s^2, map]
geometry_msgs/AccelStamped command
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

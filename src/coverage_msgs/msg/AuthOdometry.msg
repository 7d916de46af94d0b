# A nav_msgs/Odometry with the run's message authentication code (extension): the world's
# ground truth of agent i on /uav_<i>/odom. The odometry comes first, so its CDR bytes (and the
# offsets of every field) are those of a plain Odometry; the code follows.

# header.stamp = t_k [s]; frame_id = map, child_frame_id = uav_<i>/base_link; pose [m, map],
# twist [m/s, map]
nav_msgs/Odometry odometry
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

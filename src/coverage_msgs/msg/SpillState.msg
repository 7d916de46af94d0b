# The spill model's state at one instant.

# stamp = sim time this state is valid at [s]; frame_id = map
std_msgs/Header header
# time since the spill began [s]
float64 age
# one entry per source
SpillSlick[] slicks

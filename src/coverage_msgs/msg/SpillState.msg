# The spill model's state at one instant.

# stamp = sim time this state is valid at [s]; frame_id = map
std_msgs/Header header
# time since the spill began [s]
float64 age
# one entry per source
SpillSlick[] slicks
# the oil budget at stamp (issue 15, 0.8.0): released = surface + dispersed + left_grid
# oil released by every source [m^3]
float64 released
# oil on the surface and on the grid, the integral of /spill/density [m^3]
float64 surface
# oil dispersed by dispersant since the start of the run [m^3]
float64 dispersed
# oil on the surface outside the grid [m^3]
float64 left_grid
# dispersant landed on the grid since the start of the run [m^3]
float64 dispersant_applied
# dispersant removes oil in this run (parameter removal)
bool removal
# message authentication code (extension, 0.7.0; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

# Dispersant that landed on the density grid during one density period:
# sim_world -> spill_model on /world/deposits, at the first step of each period, with removal on.
# The spill model owns the oil, the world owns where the spray lands: before it publishes the
# field of header.stamp, the spill model disperses min(oil in cell, oil_per_dispersant * volume)
# of the oil each cell held at period_start.

# stamp = end of the period = the boundary whose field this feeds [s]; frame_id = map
std_msgs/Header header
# start of the period, the previous boundary [s]
builtin_interfaces/Time period_start
# the grid cells index (the density grid): resolution [m/cell], width, height [cells], origin [m]
nav_msgs/MapMetaData info
# oil dispersed per volume of dispersant, dispersant_effectiveness x DOR [m^3/m^3]
float64 oil_per_dispersant
# flat cell indices, row * info.width + col, ascending, each once
uint32[] cells
# dispersant landed in each of cells during the period [m^3], same length as cells
float64[] volumes
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned.
uint32[4] mac

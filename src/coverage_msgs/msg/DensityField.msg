# A scalar field on a regular grid in the map frame (oil thickness, dispersant dose, ...).
# Row-major: index = row * info.width + col; row 0 at info.origin, +x along a row, +y across rows.
# float64 because a Gaussian's tail 15 sigma out underflows float32 to zero, and those tails are
# what pulls a far-away agent's centroid toward the spill.

# stamp = sim time the field is valid from [s]; frame_id = map
std_msgs/Header header
# resolution [m/cell], width and height [cells], origin = lower-left corner of cell (0,0) [m, map]
nav_msgs/MapMetaData info
# what the values are, e.g. oil_thickness, dispersant_dose
string quantity
# unit of each value in data, e.g. m
string unit
# cell values [unit], length width*height
float64[] data
# sum of data times cell area [unit * m^2], e.g. oil volume [m^3]
float64 integral
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

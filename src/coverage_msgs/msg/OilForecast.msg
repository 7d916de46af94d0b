# One frame of a drift forecast of the slick as a responder gets it (spill_model ->
# /spill/forecast, latched): the thickness the forecast predicts for the frame's time and the
# drift it predicts; agents move their belief with it (uav_agent/belief.py). A forecast is a
# second run of the spill's source with its forcing perturbed, issued at every forecast_period
# and sent frame by frame at the density period; never the truth (docs/sensing.md).

# stamp = sim time the frame is valid from, a density-period boundary [s]; frame_id = map
std_msgs/Header header
# sim time the forecast this frame belongs to was issued [s]
builtin_interfaces/Time issued
# resolution [m/cell], width and height [cells], origin = lower-left corner of cell (0,0) [m, map]
nav_msgs/MapMetaData info
# forecast thickness at the frame's time [m], row-major, length width*height
float64[] data
# the drift velocity the forecast predicts from the issue time on [m/s, map]
geometry_msgs/Vector3 drift
# message authentication code (extension; swarm_common/auth.py), as in DensityField
uint32[4] mac

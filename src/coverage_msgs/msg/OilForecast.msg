# A drift forecast of the slick as a responder gets it (spill_model -> /spill/forecast, latched):
# the forecast thickness at its issue time and the drift it predicts; agents extrapolate it
# (uav_agent/belief.py). It is a second run of the spill's source with its forcing perturbed,
# never the truth (docs/sensing.md).

# stamp = issue time, a multiple of forecast_period [s]; frame_id = map
std_msgs/Header header
# resolution [m/cell], width and height [cells], origin = lower-left corner of cell (0,0) [m, map]
nav_msgs/MapMetaData info
# forecast thickness at the issue time [m], row-major, length width*height
float64[] data
# the drift velocity the forecast predicts from the issue time on [m/s, map]
geometry_msgs/Vector3 drift
# message authentication code (extension; swarm_common/auth.py), as in DensityField
uint32[4] mac

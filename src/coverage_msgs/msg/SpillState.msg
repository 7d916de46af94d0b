# The spill model's state at one instant.

# stamp = sim time this state is valid at [s]; frame_id = map
std_msgs/Header header
# time since the spill began [s]
float64 age
# one entry per source
SpillSlick[] slicks
# the oil budget at stamp: released = surface + dispersed + other_fates
# oil released by every source [m^3]
float64 released
# oil on the surface and on the grid, the integral of /spill/density [m^3]
float64 surface
# oil dispersed by dispersant since the start of the run [m^3]
float64 dispersed
# released oil neither on the grid's surface nor dispersed by treatment [m^3]: surface oil
# off the grid and, with openoil, oil evaporated, dispersed naturally, stranded or biodegraded
float64 other_fates
# dispersant landed on the grid since the start of the run [m^3]
float64 dispersant_applied
# dispersant removes oil in this run (parameter removal)
bool removal
# the oil budget by fate at stamp [kg]: budget_released = budget_surface +
# budget_evaporated + budget_dispersed_natural + budget_dispersed_treated + budget_stranded +
# budget_biodegraded + budget_left_grid. The analytic model has only surface, treated and
# left_grid; openoil books every fate from OpenOil's elements (spill_model/openoil.py).
# oil released so far [kg]
float64 budget_released
# surface oil on the grid [kg]
float64 budget_surface
# evaporated [kg]
float64 budget_evaporated
# dispersed into the water column without treatment (OpenOil's weathering and wave
# entrainment) [kg]
float64 budget_dispersed_natural
# dispersed by the swarm's dispersant [kg]
float64 budget_dispersed_treated
# stranded on the coast [kg]
float64 budget_stranded
# biodegraded [kg]
float64 budget_biodegraded
# on the surface off the grid, or retired by the model for any other reason [kg]
float64 budget_left_grid
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

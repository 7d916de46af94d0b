# Swarm-level metrics computed by the world at one step.

# stamp = sim time of the step [s]; frame_id = map
std_msgs/Header header
# control step index k
uint64 step
# agents the world still waits for
uint32 agents_alive
# coverage cost H of eq. 6 with k = squared distance [field unit * m^4]
float64 coverage_cost
# largest |e_i| over live agents [m]
float64 max_tracking_error
# mean |e_i| over live agents [m]
float64 mean_tracking_error
# the swarm is spraying
bool spraying
# dispersant sprayed so far [m^3, cumulative]
float64 dispersant_sprayed
# dispersant landed where the oil is thicker than the threshold [m^3, cumulative]
float64 dispersant_on_oil
# dispersant that treats oil at the dispersant-to-oil ratio [m^3, cumulative]
float64 dispersant_useful
# sim time advanced per wall time [1]
float64 real_time_factor
# ids of the agents the world has declared lost and no longer waits for (extension)
uint32[] lost_agents
# least distance between two live agents over the steps since the previous metrics message
# (inf with fewer than two) [m] (extension)
float64 min_separation
# (step, pair) instances with two live agents closer than 2 body_radius, cumulative [1]
uint64 separation_violations
# connected components of the radio graph of the live agents (linked within radio_range; 1
# with an unlimited radio) [1] (extension)
uint32 radio_components
# realtime quality (zeros in lockstep): per agent, the steps the world integrated on a command
# older than one control period, cumulative [1]; and the wall-clock lateness of the steps past
# their ticks so far, median, 99th percentile and largest [s]
uint32[] stale_commands
float64 lateness_p50
float64 lateness_p99
float64 lateness_max
# message authentication code (extension; swarm_common/auth.py): keyed BLAKE2b-128 under
# the run key over the topic name and this message's CDR bytes before this field, as 16 raw
# bytes; zeros in an unauthenticated run. Four uint32 so that the message ends 4-byte aligned:
# DDS pads a payload to 4 bytes on the wire without saying so, which would hide where the code
# ends.
uint32[4] mac

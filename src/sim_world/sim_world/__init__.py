"""spill-swarm sim_world package."""

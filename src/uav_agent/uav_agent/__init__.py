"""spill-swarm uav_agent package."""

"""spill-swarm spill_model package."""

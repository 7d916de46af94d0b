"""Shared plumbing of spill-swarm nodes: parameters, QoS, message conversion, node main."""

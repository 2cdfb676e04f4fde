"""swarm_controller package."""

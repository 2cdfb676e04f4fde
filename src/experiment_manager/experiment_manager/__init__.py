"""experiment_manager package."""

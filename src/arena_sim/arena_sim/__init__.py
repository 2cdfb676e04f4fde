"""arena_sim package."""

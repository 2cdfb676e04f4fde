"""What a sweep is: its keys, defaults, profiles and bounds, and the grid of runs it expands to (no ROS here)."""

"""Calibration of our world against ARGoS: the same quantities from both (issue 27, part 1)."""

"""Rosbag recording of a run, reading bags back, analysing and replaying them."""

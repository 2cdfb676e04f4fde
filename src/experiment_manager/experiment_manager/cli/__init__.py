"""Thin entry points of the console scripts sweep, analyze, replay and report."""

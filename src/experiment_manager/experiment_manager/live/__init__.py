"""Runs as they run: the live feed file for the dashboard and the Foxglove WebSocket bridge."""

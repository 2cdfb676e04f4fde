"""Clocks for a robot node's own timers."""
from rclpy.clock import Clock, ClockType


def steady_clock() -> Clock:
    """The node clock follows simulated time, which stands still before tick 0: start-up
    timers run on a steady clock (one per node: a clock shared by many timers is slow)."""
    return Clock(clock_type=ClockType.STEADY_TIME)

"""Typed exceptions of the arena simulator.

Every error raised on purpose by arena_sim derives from ``ArenaError`` so that the
ROS node can catch the domain's failures without swallowing programming errors.
"""
from __future__ import annotations


class ArenaError(Exception):
    """Base class of all arena_sim errors."""


class ArenaConfigError(ArenaError, ValueError):
    """A configuration value is invalid; the message names the key and the bad value."""

    def __init__(self, key: str, value: object, requirement: str) -> None:
        self.key = key
        self.value = value
        self.requirement = requirement
        super().__init__(f"{key}={value!r}: {requirement}")


class UnknownRobotError(ArenaError, KeyError):
    """A robot id that the arena does not know."""

    def __init__(self, robot_id: object) -> None:
        self.robot_id = robot_id
        super().__init__(robot_id)

    def __str__(self) -> str:  # KeyError would print only the repr of the key
        return f"unknown robot id {self.robot_id!r}"


class OutsideArenaError(ArenaError, ValueError):
    """A point lies outside the arena floor."""


class PlacementError(ArenaError):
    """Robots cannot be placed (no room, overlapping or out-of-arena initial poses)."""


class CommandError(ArenaError, ValueError):
    """A wheel command or a tick answer is malformed or arrives out of protocol."""


class RadioError(ArenaError):
    """Misuse of the radio medium (wrong tick, sender mismatch, unbuffered inbox)."""


class SchedulerError(ArenaError, ValueError):
    """An invalid lease or an out-of-order scheduler call."""

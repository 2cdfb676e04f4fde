"""arena_sim: pure-Python arena for the collective-perception benchmark.

Domain code only (no rclpy): configuration, tile floor, pymunk physics with e-puck
proximity sensors, range-filtered radio, the wake scheduler and the ``World`` facade the
ROS node (``arena_node``) drives.
"""
from .colours import BLACK, WHITE
from .config import ArenaConfig, difficulty_from_share, share_from_difficulty
from .errors import (
    ArenaConfigError,
    ArenaError,
    CommandError,
    OutsideArenaError,
    PlacementError,
    RadioError,
    SchedulerError,
    UnknownRobotError,
)
from .physics import Arena, Pose
from .radio import RadioMedium, RadioStats, within_range
from .scheduler import Lease, WakeScheduler
from .sensors import SENSOR_ANGLES_DEG, SENSOR_COUNT
from .tiles import TileMap
from .world import Command, Observation, World, WorldSnapshot

__all__ = [
    "Arena", "ArenaConfig", "ArenaConfigError", "ArenaError", "BLACK", "Command",
    "CommandError", "Lease", "Observation", "OutsideArenaError", "PlacementError", "Pose",
    "RadioError", "RadioMedium", "RadioStats", "SENSOR_ANGLES_DEG", "SENSOR_COUNT",
    "SchedulerError", "TileMap", "UnknownRobotError", "WHITE", "WakeScheduler", "World",
    "WorldSnapshot", "difficulty_from_share", "share_from_difficulty", "within_range",
]

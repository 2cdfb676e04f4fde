"""Arena configuration and the difficulty <-> black-share conversions.

Difficulty follows the benchmark (Valentini 2016, Strobel 2018, thesis eq. 8.1): the ratio
of the minority colour share to the majority share, here always expressed as black/white,
so ``difficulty_from_share(0.34) ~= 0.52`` and ``share_from_difficulty(0.92) ~= 0.48``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional

from .colours import BLACK, WHITE
from .errors import ArenaConfigError
from .peer_links import DEFAULT_LAG_S, PEER_DROPS, PEER_MODELS

PROXIMITY_MODELS = ("linear", "argos")  # sensors.SENSOR_MODELS (sensors.py imports msg types: not here)


def difficulty_from_share(black_share: float) -> float:
    """black/white ratio for a black share in [0, 1] (``inf`` for an all-black floor)."""
    _check_share("black_share", black_share)
    if black_share == 1.0:
        return math.inf
    return black_share / (1.0 - black_share)


def share_from_difficulty(difficulty: float) -> float:
    """Black share in [0, 1] for a black/white ratio >= 0 (``inf`` maps to 1)."""
    if isinstance(difficulty, bool) or not isinstance(difficulty, (int, float)) \
            or math.isnan(difficulty) or difficulty < 0:
        raise ArenaConfigError("difficulty", difficulty, "must be a number >= 0")
    if math.isinf(difficulty):
        return 1.0
    return difficulty / (1.0 + difficulty)


def _check_share(key: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
        raise ArenaConfigError(key, value, "must be a number within [0, 1]")


@dataclass(frozen=True)
class ArenaConfig:
    """Everything the arena needs; validated on construction (and on ``replace``)."""

    robot_count: int = 20
    arena_size_m: float = 2.0
    tiles_per_side: int = 20
    black_share: float = 0.34
    robot_radius_m: float = 0.035        # e-puck: 7 cm diameter
    axle_length_m: float = 0.053         # e-puck wheel distance
    max_speed_m_s: float = 0.16          # e-puck top wheel speed
    proximity_range_m: float = 0.07      # IR range measured from the body edge
    proximity_model: str = "linear"      # linear, or argos: ARGoS's e-puck (sensors.py)
    comm_range_m: float = 0.5            # thesis 8.4.1; Strobel's ARGoS configs used 0.22
    radio_loss_prob: float = 0.0
    max_inbox: int = 256                 # packets kept per sleeping robot before the oldest go
    ticks_per_second: int = 10
    physics_substeps: int = 5            # 20 ms solver steps: <= 3.2 mm of approach per step
    seed: int = 0
    #: how chain traffic travels (arena_sim.peer_links): radio (range-filtered, as every
    #: packet) or geth (over peer links the robots' controllers set up, whatever the range)
    peer_model: str = "radio"
    peer_link_lag_s: float = DEFAULT_LAG_S  # geth: a peer call takes effect this late
    peer_drop: str = "unheard"  # geth: unheard (the published code) | explore

    def __post_init__(self) -> None:
        _int(self, "robot_count", minimum=0)
        _int(self, "tiles_per_side", minimum=1)
        _int(self, "max_inbox", minimum=1)
        _int(self, "ticks_per_second", minimum=1)
        _int(self, "physics_substeps", minimum=1)
        _int(self, "seed", minimum=0)
        _check_share("black_share", self.black_share)
        _check_share("radio_loss_prob", self.radio_loss_prob)
        for key in ("arena_size_m", "robot_radius_m", "axle_length_m", "max_speed_m_s",
                    "proximity_range_m", "comm_range_m"):
            _positive(self, key)
        if self.proximity_model not in PROXIMITY_MODELS:
            raise ArenaConfigError("proximity_model", self.proximity_model,
                                   f"must be one of {', '.join(PROXIMITY_MODELS)}")
        if self.peer_model not in PEER_MODELS:
            raise ArenaConfigError("peer_model", self.peer_model, f"must be one of {', '.join(PEER_MODELS)}")
        if self.peer_drop not in PEER_DROPS:
            raise ArenaConfigError("peer_drop", self.peer_drop, f"must be one of {', '.join(PEER_DROPS)}")
        lag = self.peer_link_lag_s
        if isinstance(lag, bool) or not isinstance(lag, (int, float)) or not math.isfinite(lag) or lag < 0:
            raise ArenaConfigError("peer_link_lag_s", lag, "must be a finite number >= 0")
        if 2.0 * self.robot_radius_m >= self.arena_size_m:
            raise ArenaConfigError("robot_radius_m", self.robot_radius_m,
                                   f"a robot must fit in the arena of {self.arena_size_m} m")

    # -- derived quantities -------------------------------------------------------------
    @property
    def tile_size_m(self) -> float:
        return self.arena_size_m / self.tiles_per_side

    @property
    def tile_count(self) -> int:
        return self.tiles_per_side * self.tiles_per_side

    @property
    def black_tiles(self) -> int:
        """Exact number of black tiles: Python ``round(share * n * n)`` (half to even)."""
        return int(round(self.black_share * self.tile_count))

    @property
    def white_tiles(self) -> int:
        return self.tile_count - self.black_tiles

    @property
    def difficulty(self) -> float:
        """black/white share ratio of the configured share."""
        return difficulty_from_share(self.black_share)

    @property
    def tick_s(self) -> float:
        return 1.0 / self.ticks_per_second

    def majority_colour(self) -> Optional[int]:
        """Colour with more tiles (WHITE or BLACK); ``None`` when the counts tie."""
        if self.black_tiles > self.white_tiles:
            return BLACK
        if self.black_tiles < self.white_tiles:
            return WHITE
        return None

    # -- construction helpers -----------------------------------------------------------
    def replace(self, **changes: Any) -> "ArenaConfig":
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise ArenaConfigError(unknown[0], changes[unknown[0]], "unknown configuration key")
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "ArenaConfig":
        """Build from e.g. ROS parameters; unknown keys are errors, not silently ignored."""
        return cls().replace(**dict(values))

    @classmethod
    def from_difficulty(cls, difficulty: float, **others: Any) -> "ArenaConfig":
        return cls().replace(black_share=share_from_difficulty(difficulty), **others)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _int(cfg: ArenaConfig, key: str, minimum: int) -> None:
    value = getattr(cfg, key)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ArenaConfigError(key, value, "must be an int")
    if value < minimum:
        raise ArenaConfigError(key, value, f"must be >= {minimum}")


def _positive(cfg: ArenaConfig, key: str) -> None:
    value = getattr(cfg, key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value <= 0:
        raise ArenaConfigError(key, value, "must be a finite number > 0")

"""The floor: a square grid of black and white tiles laid out from the seed.

The grid is stored as ``grid[iy, ix]`` (row = y index, column = x index) so that
``imshow(grid, origin="lower", extent=(0, L, 0, L))`` draws it the right way round.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Optional

import numpy as np

from .colours import BLACK, WHITE
from .errors import ArenaConfigError, OutsideArenaError
from .rng import stream_rng

if TYPE_CHECKING:
    from .config import ArenaConfig


class TileMap:
    """Immutable tile layout with exactly ``black_count`` black tiles."""

    def __init__(self, grid: np.ndarray, arena_size_m: float) -> None:
        grid = np.array(grid, dtype=np.uint8)  # own copy: callers cannot mutate the floor
        if grid.ndim != 2 or grid.shape[0] != grid.shape[1] or grid.shape[0] == 0:
            raise ArenaConfigError("grid", grid.shape, "must be a non-empty square 2-D array")
        if not np.isin(grid, (WHITE, BLACK)).all():
            raise ArenaConfigError("grid", "values", "must contain only WHITE (0) and BLACK (1)")
        if not (math.isfinite(arena_size_m) and arena_size_m > 0):
            raise ArenaConfigError("arena_size_m", arena_size_m, "must be a finite number > 0")
        grid.setflags(write=False)
        self._grid = grid
        self._n = grid.shape[0]
        self._size = float(arena_size_m)
        self._tile = self._size / self._n
        self._black = int(grid.sum())

    @classmethod
    def random(cls, tiles_per_side: int, black_count: int, arena_size_m: float,
               seed: int) -> "TileMap":
        """Place ``black_count`` black tiles uniformly at random (seeded, stream "tiles")."""
        total = tiles_per_side * tiles_per_side
        if not 0 <= black_count <= total:
            raise ArenaConfigError("black_count", black_count, f"must be within [0, {total}]")
        flat = np.zeros(total, dtype=np.uint8)
        flat[stream_rng(seed, "tiles").permutation(total)[:black_count]] = BLACK
        return cls(flat.reshape(tiles_per_side, tiles_per_side), arena_size_m)

    @classmethod
    def from_config(cls, config: "ArenaConfig") -> "TileMap":
        return cls.random(config.tiles_per_side, config.black_tiles, config.arena_size_m,
                          config.seed)

    # -- counts -------------------------------------------------------------------------
    @property
    def tiles_per_side(self) -> int:
        return self._n

    @property
    def tile_size_m(self) -> float:
        return self._tile

    @property
    def arena_size_m(self) -> float:
        return self._size

    @property
    def tile_count(self) -> int:
        return self._n * self._n

    @property
    def black_count(self) -> int:
        return self._black

    @property
    def white_count(self) -> int:
        return self.tile_count - self._black

    @property
    def black_share(self) -> float:
        return self._black / self.tile_count

    def majority_colour(self) -> Optional[int]:
        """Colour with more tiles; ``None`` on a tie."""
        if self._black * 2 > self.tile_count:
            return BLACK
        if self._black * 2 < self.tile_count:
            return WHITE
        return None

    @property
    def grid(self) -> np.ndarray:
        """Read-only ``grid[iy, ix]`` of WHITE/BLACK values."""
        return self._grid

    # -- lookups ------------------------------------------------------------------------
    def tile_index(self, x: float, y: float) -> tuple[int, int]:
        """(ix, iy) of the tile under a point; the far edges belong to the last tile."""
        if not (0.0 <= x <= self._size and 0.0 <= y <= self._size):
            raise OutsideArenaError(f"point ({x!r}, {y!r}) is outside the "
                                    f"{self._size} m arena")
        last = self._n - 1
        return min(int(x / self._tile), last), min(int(y / self._tile), last)

    def colour_at(self, x: float, y: float) -> int:
        ix, iy = self.tile_index(x, y)
        return int(self._grid[iy, ix])

    def colours_at_clamped(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Vectorised lookup; points are clamped onto the floor (a robot centre pushed a
        hair into a wall by the solver still stands on the border tile)."""
        last = self._n - 1
        # floor() before the int cast so that tiny negatives map to -1, then clamp to 0;
        # np.minimum/np.maximum instead of np.clip, which costs ~10 us per call.
        ix = np.floor(np.asarray(xs, dtype=np.float64) / self._tile).astype(np.int64)
        iy = np.floor(np.asarray(ys, dtype=np.float64) / self._tile).astype(np.int64)
        np.minimum(np.maximum(ix, 0, out=ix), last, out=ix)
        np.minimum(np.maximum(iy, 0, out=iy), last, out=iy)
        return self._grid[iy, ix]

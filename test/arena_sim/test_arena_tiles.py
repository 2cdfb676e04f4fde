"""Tile floor: exact counts, seeded layout, coordinate lookups."""
import numpy as np
import pytest

from arena_sim import BLACK, WHITE, ArenaConfig, OutsideArenaError, TileMap


@pytest.mark.parametrize("share, n, expected", [
    (0.34, 20, 136), (0.342, 20, 137), (0.479, 20, 192), (0.48, 20, 192), (0.0, 20, 0),
    (1.0, 20, 400), (0.5, 20, 200), (0.3, 7, 15), (0.5, 5, 12),  # round half to even
])
def test_exact_black_count(share, n, expected):
    cfg = ArenaConfig(black_share=share, tiles_per_side=n, seed=3)
    tiles = TileMap.from_config(cfg)
    assert cfg.black_tiles == expected
    assert tiles.black_count == expected == int((tiles.grid == BLACK).sum())
    assert tiles.white_count == n * n - expected
    assert tiles.grid.shape == (n, n)


def test_layout_is_deterministic_and_depends_on_seed():
    a = TileMap.from_config(ArenaConfig(seed=11))
    b = TileMap.from_config(ArenaConfig(seed=11))
    c = TileMap.from_config(ArenaConfig(seed=12))
    assert np.array_equal(a.grid, b.grid)
    assert not np.array_equal(a.grid, c.grid)


def test_layout_is_spatially_uniform_over_seeds():
    # Each quadrant should hold ~34 % black tiles on average over many layouts.
    grids = np.stack([TileMap.from_config(ArenaConfig(seed=s)).grid for s in range(300)])
    for quad in (grids[:, :10, :10], grids[:, :10, 10:], grids[:, 10:, :10],
                 grids[:, 10:, 10:]):
        assert quad.mean() == pytest.approx(0.34, abs=0.01)


def test_grid_is_read_only():
    tiles = TileMap.from_config(ArenaConfig())
    with pytest.raises(ValueError):
        tiles.grid[0, 0] = 1


def test_colour_at_matches_grid_row_y_col_x():
    tiles = TileMap.from_config(ArenaConfig(seed=5))
    for iy in range(20):
        for ix in range(20):
            assert tiles.colour_at(ix * 0.1 + 0.05, iy * 0.1 + 0.05) == tiles.grid[iy, ix]
    grid = np.zeros((2, 2), dtype=np.uint8)
    grid[0, 1] = BLACK                      # row 0 (low y), column 1 (high x)
    small = TileMap(grid, 2.0)
    assert small.colour_at(1.5, 0.5) == BLACK and small.colour_at(0.5, 1.5) == WHITE
    assert small.colour_at(2.0, 0.0) == BLACK   # far edge belongs to the last tile
    assert small.tile_index(2.0, 2.0) == (1, 1)


@pytest.mark.parametrize("x, y", [(-0.01, 1.0), (1.0, 2.01), (float("nan"), 1.0)])
def test_outside_points_raise(x, y):
    with pytest.raises(OutsideArenaError):
        TileMap.from_config(ArenaConfig()).colour_at(x, y)


def test_vectorised_lookup_clamps_and_agrees():
    tiles = TileMap.from_config(ArenaConfig(seed=2))
    rng = np.random.default_rng(0)
    xs, ys = rng.uniform(0, 2, 100), rng.uniform(0, 2, 100)
    got = tiles.colours_at_clamped(xs, ys)
    assert got.tolist() == [tiles.colour_at(x, y) for x, y in zip(xs, ys)]
    assert tiles.colours_at_clamped(np.array([-1e-4]), np.array([2.0001]))[0] == tiles.grid[19, 0]


def test_majority_colour_of_map():
    assert TileMap.from_config(ArenaConfig(black_share=0.34)).majority_colour() == WHITE
    assert TileMap.from_config(ArenaConfig(black_share=0.66)).majority_colour() == BLACK
    assert TileMap.from_config(ArenaConfig(black_share=0.5)).majority_colour() is None

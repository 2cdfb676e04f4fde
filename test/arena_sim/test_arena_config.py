"""ArenaConfig validation and the difficulty <-> black share conversions."""
import math

import pytest
from hypothesis import given, strategies as st

from arena_sim import BLACK, WHITE, ArenaConfig, ArenaConfigError, difficulty_from_share, share_from_difficulty


def test_defaults_are_the_benchmark():
    c = ArenaConfig()
    assert (c.arena_size_m, c.tiles_per_side, c.robot_count) == (2.0, 20, 20)
    assert c.tile_size_m == pytest.approx(0.1)
    assert c.black_tiles == 136 and c.white_tiles == 264
    assert c.majority_colour() == WHITE
    assert c.tick_s == pytest.approx(0.1)


def test_thesis_difficulties_map_to_shares():
    assert share_from_difficulty(0.52) == pytest.approx(0.342, abs=1e-3)
    assert share_from_difficulty(0.92) == pytest.approx(0.479, abs=1e-3)
    assert difficulty_from_share(0.34) == pytest.approx(0.515, abs=1e-3)
    assert difficulty_from_share(0.48) == pytest.approx(0.923, abs=1e-3)
    assert ArenaConfig.from_difficulty(0.52).black_tiles == 137
    assert ArenaConfig.from_difficulty(0.92).black_tiles == 192
    assert difficulty_from_share(1.0) == math.inf and share_from_difficulty(math.inf) == 1.0


@given(st.floats(min_value=0.0, max_value=0.999))
def test_share_difficulty_round_trip(share):
    assert share_from_difficulty(difficulty_from_share(share)) == pytest.approx(share, abs=1e-9)


@pytest.mark.parametrize("share, expected", [(0.34, WHITE), (0.6, BLACK), (0.5, None)])
def test_majority_colour(share, expected):
    assert ArenaConfig(black_share=share).majority_colour() == expected


@pytest.mark.parametrize("key, bad", [
    ("black_share", -0.01), ("black_share", 1.5), ("black_share", float("nan")),
    ("black_share", "0.3"), ("robot_count", -1), ("robot_count", 2.5), ("robot_count", True),
    ("tiles_per_side", 0), ("comm_range_m", 0.0), ("comm_range_m", -0.5),
    ("comm_range_m", float("inf")), ("robot_radius_m", 0), ("max_speed_m_s", -0.1),
    ("arena_size_m", 0.0), ("ticks_per_second", 0), ("radio_loss_prob", 1.01),
    ("radio_loss_prob", -0.1), ("seed", -3), ("physics_substeps", 0), ("max_inbox", 0),
    ("proximity_range_m", 0.0), ("axle_length_m", -1.0),
])
def test_invalid_values_name_key_and_value(key, bad):
    with pytest.raises(ArenaConfigError) as info:
        ArenaConfig(**{key: bad})
    assert info.value.key == key
    assert key in str(info.value) and repr(bad) in str(info.value)
    assert isinstance(info.value, ValueError)


def test_robot_larger_than_arena_is_rejected():
    with pytest.raises(ArenaConfigError, match="robot_radius_m"):
        ArenaConfig(arena_size_m=0.05)


def test_from_mapping_rejects_unknown_keys_and_validates():
    c = ArenaConfig.from_mapping({"robot_count": 10, "black_share": 0.4, "seed": 7})
    assert (c.robot_count, c.black_share, c.seed) == (10, 0.4, 7)
    with pytest.raises(ArenaConfigError, match="comm_rang"):
        ArenaConfig.from_mapping({"comm_rang": 0.5})
    with pytest.raises(ArenaConfigError, match="robot_count=-2"):
        ArenaConfig().replace(robot_count=-2)
    assert ArenaConfig.from_mapping(c.to_dict()) == c


def test_share_from_difficulty_rejects_negative():
    with pytest.raises(ArenaConfigError, match="difficulty"):
        share_from_difficulty(-0.1)
    with pytest.raises(ArenaConfigError, match="black_share"):
        difficulty_from_share(1.2)

"""The ``argos`` proximity model: the demiurge e-puck (v48) that the thesis's published code ran.

The numbers here are written out from that plugin's source (epuck_entity.cpp: a ring of 8 rays
1 mm outside the 3.5 cm body, the first at pi/16, 5 cm long; epuck_proximity_default_sensor.cpp:
the reading 298.701 d^2 - 36.8961 d + 1.08212 for d <= 0.05, clipped to [0, 1];
ci_epuck_proximity_sensor.cpp: the labels 17, 50, 90, 150, 210, 270, 310, 343 deg), not read
from the code under test."""
import math

import pytest
from hypothesis import given, settings, strategies as st

from arena_sim import Arena, ArenaConfig, TileMap
from arena_sim.errors import ArenaConfigError
from arena_sim.sensors import ARGOS, LINEAR

R, L = 0.035, 2.0
PS0, PS1, PS2, PS3, PS4, PS5, PS6, PS7 = range(8)


def argos_reading(d):
    return min(1.0, max(0.0, 298.701 * d * d - 36.8961 * d + 1.08212)) if d <= 0.05 else 0.0


def arena_with(poses, model="argos", rng=0.05):
    cfg = ArenaConfig(robot_count=len(poses), proximity_model=model, proximity_range_m=rng)
    return Arena(cfg, TileMap.from_config(cfg), dict(enumerate(poses)))


def test_rays_leave_the_ring_where_argos_puts_them():
    # our ps_i keeps its label; its ray is the ARGoS ray that carries that label
    expected = {PS7: 11.25, PS6: 56.25, PS5: 101.25, PS4: 146.25,
                PS3: -168.75, PS2: -123.75, PS1: -78.75, PS0: -33.75}
    got = {i: math.degrees(a) for i, a in enumerate(ARGOS.ray_angles_rad)}
    assert got == pytest.approx(expected)
    assert ARGOS.origin_offset_m == 0.001 and LINEAR.origin_offset_m == 0.0


@pytest.mark.parametrize("d, value", [(0.0, 1.0), (0.002, None), (0.02, None), (0.045, None), (0.049, 0.0),
                                      (0.06, 0.0)])
def test_response_is_the_plugin_formula(d, value):
    expected = argos_reading(d) if value is None else value
    assert ARGOS.response(d, 0.05) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("gap", [0.004, 0.015, 0.03])
def test_wall_ahead_reads_on_the_two_front_rays_unequally(gap):
    x = L - R - gap
    p = arena_with([(x, 1.0, 0.0)]).proximity(0)
    start = R + 0.001
    for i, deg in ((PS7, 11.25), (PS0, -33.75)):
        c = math.cos(math.radians(deg))
        assert p[i] == pytest.approx(argos_reading((L - x - start * c) / c), abs=1e-9)
    assert p[PS7] > p[PS0]  # the ray at 11.25 deg meets the wall sooner than the one at -33.75
    assert p[PS2] == p[PS3] == p[PS4] == p[PS5] == 0.0


def test_nothing_beyond_five_centimetres():
    a = arena_with([(1.0, 1.0, 0.0), (1.0 + 2 * R + 0.001 + 0.0495, 1.0, 0.0)])
    assert a.proximity(0) == (0.0,) * 8
    assert not a.any_proximity_at_least(0, 1e-30)


@settings(max_examples=300, deadline=None)
@given(x=st.floats(R, L - R), y=st.floats(R, L - R), th=st.floats(-math.pi, math.pi),
       dist=st.floats(2 * R, 2 * R + 0.08), bearing=st.floats(-math.pi, math.pi),
       threshold=st.sampled_from([1.1754943508222875e-38, 1e-6, 0.01, 0.1, 0.5, 0.99]))
def test_cheap_threshold_path_agrees_with_full_readings(x, y, th, dist, bearing, threshold):
    ox, oy = x + dist * math.cos(bearing), y + dist * math.sin(bearing)
    poses = [(x, y, th)]
    if R <= ox <= L - R and R <= oy <= L - R:
        poses.append((ox, oy, 0.0))
    full = arena_with(poses).proximity(0)
    assert arena_with(poses).any_proximity_at_least(0, threshold) == (max(full) >= threshold)
    for mask in (0b10000001, 0b01000010, 0b00111100):
        want = any(v >= threshold for i, v in enumerate(full) if mask >> i & 1)
        assert arena_with(poses).any_proximity_at_least(0, threshold, mask) == want


def test_an_unknown_model_is_refused():
    with pytest.raises(ArenaConfigError, match="proximity_model"):
        ArenaConfig(proximity_model="argos3")


def test_the_config_names_exactly_the_sensor_models():
    from arena_sim.config import PROXIMITY_MODELS
    from arena_sim.sensors import SENSOR_MODELS

    assert set(PROXIMITY_MODELS) == set(SENSOR_MODELS)

"""The PoI slot under its two rules: the thesis text's exact Eq. 6.1/6.2 and its Go code
(``calculateTime``: ``(1 / i) * n`` in integers, noise in [0, n - 1], the slot truncated).
Expected values are worked out by hand from the formulas, for n = 10 and alpha = 0.8."""
from fractions import Fraction

import pytest

from poi_chain.engines.poi import PoIEngine, priority_offset, thesis_code_offset
from poi_chain.testing import make_swarm

ME, OTHER = b"\x01" * 20, b"\x02" * 20
PARENTS = [bytes([i]) * 32 for i in range(64)]  # many parents: the noise takes every value


def test_the_code_counts_only_the_parent_the_text_sums_every_recent_block():
    assert thesis_code_offset(ME, [ME, ME, OTHER], 10) == 10  # (1/1)*10; (1/2)*10 = 0 in integers
    assert thesis_code_offset(ME, [OTHER, ME, ME], 10) == 0
    assert thesis_code_offset(ME, [], 10) == 0
    assert priority_offset(ME, [ME, ME, OTHER], 10) == 15  # 10/1 + 10/2
    assert priority_offset(ME, [OTHER, ME, ME], 10) == Fraction(10, 2) + Fraction(10, 3)


@pytest.mark.parametrize("rule, offset, slots", [
    # thesis_code: floor(0.8 o + 0.2 r), r in 0..9, at least 1 s
    ("thesis_code", 0, {1}),  # floor(0 .. 1.8) = 0 or 1 -> 1
    ("thesis_code", 10, {8, 9}),  # floor(8 .. 9.8)
    # exact: ceil(0.8 o + 0.2 r), r in 1..10
    ("exact", 0, {1, 2}),  # ceil(0.2 .. 2)
    ("exact", 10, {9, 10}),  # ceil(8.2 .. 10)
    ("exact", 15, {13, 14}),  # ceil(12.2 .. 14)
])
def test_slots_by_rule(rule, offset, slots):
    engine = PoIEngine(n=10, offset_rule=rule)
    assert {engine.target_gap(ME, Fraction(offset), p) for p in PARENTS} == slots


def test_an_unknown_rule_is_refused_by_name():
    with pytest.raises(ValueError, match="offset_rule"):
        PoIEngine(offset_rule="thesis")


def _blocks_sealed_by_an_alternating_pair(rule: str, seconds: int = 120) -> int:
    s = make_swarm("poi", 2, seed="offset-rule", engine_params={"offset_rule": rule, "signer_limit": False})
    a, b = s.chains
    for t in range(1, seconds + 1):
        for sealer, other in ((a, b), (b, a)):
            raw = sealer.mine(t)
            if raw is not None:
                other.import_block(raw, t)
    assert a.head_hash == b.head_hash
    return a.height


def test_a_pair_in_radio_contact_seals_far_faster_under_the_code_rule():
    """Two robots taking turns: under the code only the parent counts, so the one that did
    not seal it may seal 1 s later; the exact sum remembers every block of the last n."""
    code = _blocks_sealed_by_an_alternating_pair("thesis_code")
    exact = _blocks_sealed_by_an_alternating_pair("exact")
    assert code >= 100  # ~1 block a second for 120 s
    assert exact * 3 <= code


def test_mining_every_tick_before_the_slot_asks_the_engine_once_and_seals_the_same_blocks():
    """The chain remembers the slot of its head: ticks before it cost no prepare() call, and
    the blocks are those a chain asked only at whole seconds seals."""
    def run(dt):
        s = make_swarm("poi", 1, seed="slot-cache")
        chain = s.chains[0]
        calls = []
        prepare = chain.engine.prepare
        chain.engine.prepare = lambda *a, **k: calls.append(1) or prepare(*a, **k)
        t, sealed = 0.0, []
        while t < 60:
            raw = chain.mine(t)
            if raw is not None:
                sealed.append(raw)
            t = round(t + dt, 3)
        return sealed, len(calls)

    every_tick, calls_tick = run(0.1)
    every_second, _ = run(1.0)
    assert every_tick == every_second and len(every_tick) >= 3
    assert calls_tick <= 3 * len(every_tick) + 3  # ~once per head (600 ticks in all)

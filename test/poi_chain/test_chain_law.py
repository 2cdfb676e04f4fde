"""The law of PoW block intervals does not change with chain.pow_work_scale, nor with
chain.pow_timing (drawn solutions against searched ones: the second half of this file).

A tick's chance to find a block is ``1 - (1 - 1/D)**B`` unscaled and ``1 - (1 - k/D)**(B/k)``
at work scale k: relatively ``(k - 1) / (2 D)`` apart (5e-5 at the sweeps' D = 400 000 and the
default k = 40).  Here D = 2 000 keeps the unscaled search cheap (2 000 keccaks a block) and
makes the two laws 1 % apart, 20 times more than in a sweep; B = 200 gives B/k = 5 keccaks a
tick.  Intervals come from the real engine's seal loop (real keccak, real targets), one seal
call a tick, each block's header a child of the previous one, and every sealed header is
checked as a receiver checks it.  At these sample sizes the mean of a geometric interval has
a standard error of ~2.6 % between the two samples: "means within 3 %" catches a wrong rate
of blocks, not a 1 % one; the scale's real effect on the law is the analytic 5e-5 above.

PoI and PoA draw nothing per tick (their slots and wiggles are functions of the parent hash,
the signer and a seed) and the work scale does not reach them: their runs stay bit-identical.
"""
import numpy as np
import pytest
from scipy.stats import ks_2samp

from poi_chain.engines.pow import POW_VANITY, PoWEngine
from poi_chain.testing import forge_header, make_swarm

D, B, K = 2_000, 200, 40  # K: config/defaults.yaml chain.pow_work_scale
BEFORE, AFTER = 2_000, 4_000  # intervals (the scaled ones are cheap)


def seal_intervals(difficulty: int, budget: int, work_scale: int, count: int, seed: str):
    """(ticks between blocks, keccaks computed) of one miner sealing block after block."""
    swarm = make_swarm("pow", 1, seed=seed)
    chain, miner = swarm.chains[0], swarm.addresses[0]
    engine = PoWEngine(miner, difficulty=difficulty, hash_budget=budget, work_scale=work_scale)
    header = forge_header(chain, chain.head, difficulty=engine.difficulty, coinbase=miner, extra_data=POW_VANITY)
    intervals, ticks = [], 0
    while len(intervals) < count:
        ticks += 1
        sealed = engine.seal(header)
        if sealed is None:
            continue
        assert engine.verify_seal(sealed) == miner  # a receiver's check: the scaled target, one keccak
        intervals.append(ticks)
        ticks = 0
        header = header.copy(parent_hash=sealed.hash, block_number=header.block_number + 1)
    return np.array(intervals), engine.hashes_tried


def tick_chance(difficulty: int, budget: float) -> float:
    return -np.expm1(budget * np.log1p(-1.0 / difficulty))


@pytest.fixture(scope="module")
def before():
    return seal_intervals(D, B, 1, BEFORE, seed="law")


@pytest.fixture(scope="module")
def after():
    return seal_intervals(D, B, K, AFTER, seed="law")


def test_scaled_intervals_have_the_unscaled_law(before, after):
    (x, work_x), (y, work_y) = before, after
    assert ks_2samp(x, y).pvalue > 0.01
    assert abs(y.mean() / x.mean() - 1) < 0.03
    # each sample is its own exact law (geometric in ticks, mean 1 / chance): within 4 standard errors
    for sample, chance in ((x, tick_chance(D, B)), (y, tick_chance(D // K, B // K))):
        sd = np.sqrt(1 - chance) / chance
        assert abs(sample.mean() - 1 / chance) < 4 * sd / np.sqrt(len(sample))
    # ... and the work per block fell by the scale (keccaks per interval, within 10 %)
    per_block_x, per_block_y = work_x / len(x), work_y / len(y)
    assert per_block_x / per_block_y == pytest.approx(K, rel=0.1)


def test_scaling_the_difficulty_alone_is_caught(before):
    """The control: headers at D/k with the unscaled budget find blocks ~k times as often,
    which the same comparison must refuse (it is what a forgotten budget scaling would be)."""
    x, _ = before
    wrong, _ = seal_intervals(D // K, B, 1, BEFORE, seed="law")
    assert ks_2samp(x, wrong).pvalue < 1e-6
    assert abs(wrong.mean() / x.mean() - 1) > 0.5


# -- the drawn timing (chain.pow_timing) -----------------------------------------------------
# A miner that draws the hashes to its solution and builds its candidate only then must find
# its blocks at the ticks a searching miner does, in law: the producer's own loop, one mine()
# call a tick, the first blocks imported by a second robot (seal, state root, all of it).
# One tick is one second here, so the one-second timestamp step never holds a block back and
# the exact geometric law applies.  B = 500 is 12.5 keccaks a tick at k = 40: the carry of
# the half keccak is exercised.  The ratio of two means of 10 000 geometric intervals has a
# standard error of 1.4 %: "within 3 %" is ~2 standard errors.
DRAWN_D, DRAWN_B, DRAWN_K = 4_000, 500, 40  # headers of difficulty 100: ~8 ticks a block
DRAWN_BLOCKS, CHECKED_BLOCKS = 10_000, 300


def mined_intervals(timing: str, count: int, seed: str, budget: int = DRAWN_B):
    """Ticks between the blocks one robot mines on its own head, its first blocks checked by another."""
    params = {"difficulty": DRAWN_D, "work_scale": DRAWN_K, "hash_budget": budget, "timing": timing}
    swarm = make_swarm("pow", 2, seed=seed, engine_params=params)
    miner, receiver = swarm.chains
    intervals, last, tick = [], 0, 0
    while len(intervals) < count:
        tick += 1
        raw = miner.mine(tick, budget)
        if raw is None:
            continue
        if len(intervals) < CHECKED_BLOCKS:
            assert receiver.import_block(raw, tick).head_changed and receiver.head_hash == miner.head_hash
        intervals.append(tick - last)
        last = tick
    return np.array(intervals), miner


@pytest.fixture(scope="module")
def searched_blocks():
    return mined_intervals("searched", DRAWN_BLOCKS, seed="law-drawn")


@pytest.fixture(scope="module")
def drawn_blocks():
    return mined_intervals("drawn", DRAWN_BLOCKS, seed="law-drawn")


def test_drawn_solutions_have_the_law_of_searched_ones(searched_blocks, drawn_blocks):
    (x, searcher), (y, drawer) = searched_blocks, drawn_blocks
    assert ks_2samp(x, y).pvalue > 0.01
    assert abs(y.mean() / x.mean() - 1) < 0.03
    chance = tick_chance(DRAWN_D // DRAWN_K, DRAWN_B / DRAWN_K)
    sd = np.sqrt(1 - chance) / chance
    for sample in (x, y):  # each against the exact law, within 4 standard errors
        assert abs(sample.mean() - 1 / chance) < 4 * sd / np.sqrt(len(sample))
    assert searcher.stats.blocks_sealed_by_me == drawer.stats.blocks_sealed_by_me == DRAWN_BLOCKS


def test_a_drawn_law_at_twice_the_rate_is_caught(searched_blocks):
    """The control: a drawn miner spending twice its budget (what a carry or scale slip would
    do) finds blocks about twice as often; the same comparison refuses it."""
    x, _ = searched_blocks
    wrong, _ = mined_intervals("drawn", 500, seed="law-drawn", budget=2 * DRAWN_B)
    assert ks_2samp(x, wrong).pvalue < 1e-6
    assert abs(wrong.mean() / x.mean() - 1) > 0.3

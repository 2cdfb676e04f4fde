"""PoW (keccak target) and Clique-style PoA engines."""
import pytest
import rlp
from eth.vm.forks.london.blocks import LondonBlock

from chain_assertions import rejects
from poi_chain.engines import make_engine
from poi_chain.engines.pow import POW_VANITY, _search_nonce, pow_digest
from poi_chain.testing import (
    address,
    block_rlp,
    forge_header,
    forge_poa_block,
    forge_pow_block,
    key_from_seed,
    make_swarm,
    reseal,
)

DIFF = 64


# ---------------------------------------------------------------------------------- PoW
@pytest.fixture
def pow_swarm():
    return make_swarm("pow", 3, seed="pow-tests", engine_params={"difficulty": DIFF, "hash_budget": 50})


def test_pow_valid_block_and_target(pow_swarm):
    a, x = pow_swarm.chains[0], pow_swarm.chains[2]
    raw, t = None, 0
    while raw is None:  # 50 hashes per tick: several ticks on average (resumable search)
        t += 1
        raw = a.mine(t)
    h = rlp.decode(raw, sedes=LondonBlock).header
    assert pow_digest(h.mining_hash, h.nonce) == h.mix_hash
    assert int.from_bytes(h.mix_hash, "big") <= 2**256 // DIFF
    assert h.coinbase == pow_swarm.addresses[0] and h.difficulty == DIFF
    x.import_block(raw, t)
    assert x.head_hash == a.head_hash


def test_pow_search_is_resumable_and_deterministic():
    s1 = make_swarm("pow", 2, seed="pow-det", engine_params={"difficulty": 4096, "hash_budget": 100})
    s2 = make_swarm("pow", 2, seed="pow-det", engine_params={"difficulty": 4096, "hash_budget": 100000})
    ticks = 0
    raw1 = None
    while raw1 is None:
        ticks += 1
        raw1 = s1.chains[0].mine(1)
    raw2 = s2.chains[0].mine(1)
    assert raw1 == raw2  # same nonce found, whatever the per-tick budget
    assert ticks > 1
    assert s1.chains[0].engine.hashes_tried == s2.chains[0].engine.hashes_tried


def _first_solution(mining_hash, start, count, difficulty):
    """The definition, spelled out: nonces start, start+1, ... mod 2**64, integer target;
    (hashes tried, nonce bytes, digest) of the first solution."""
    for i in range(count):
        nb = ((start + i) % 2**64).to_bytes(8, "big")
        d = pow_digest(mining_hash, nb)
        if int.from_bytes(d, "big") <= 2**256 // difficulty:
            return i + 1, nb, d
    return None


@pytest.mark.parametrize("start", [0, 12345, 2**64 - 40, 2**64 - 1, 2**64 + 7])
@pytest.mark.parametrize("difficulty", [1, 2, 37, 4096])
def test_pow_nonce_search_is_the_definition(start, difficulty):
    mining_hash = bytes(range(32))
    target = min(2**256 // difficulty, 2**256 - 1).to_bytes(32, "big")
    for count in (0, 1, 80):  # from 2**64 - 40, 80 nonces cross the wrap
        expected = _first_solution(mining_hash, start, count, difficulty)
        assert _search_nonce(mining_hash, start, count, target) == expected


def test_pow_nonce_search_finds_past_the_wrap():
    mining_hash = bytes([4]) * 32  # at difficulty 32 its first solution from 2**64 - 40 is 2**64 + 7
    found = _search_nonce(mining_hash, 2**64 - 40, 80, (2**256 // 32).to_bytes(32, "big"))
    assert found == _first_solution(mining_hash, 2**64 - 40, 80, 32)
    assert found[0] == 48 and found[1] == (7).to_bytes(8, "big")  # 40 before the wrap, then 0-7


@pytest.mark.security(
    finding="identity",
    attack="PoW target not met, or mix hash not matching the nonce",
    engine="pow",
    outcome="rejected: rule `pow_target`",
)
def test_pow_target_not_met(pow_swarm):
    x = pow_swarm.chains[2]
    header = forge_header(x, x.head, timestamp=1, difficulty=DIFF, coinbase=pow_swarm.addresses[0])
    # find a nonce that misses the target, with a correct mix_hash
    for n in range(1000):
        nonce = n.to_bytes(8, "big")
        d = pow_digest(header.mining_hash, nonce)
        if int.from_bytes(d, "big") > 2**256 // DIFF:
            break
    bad = header.copy(nonce=nonce, mix_hash=d)
    rejects(x, block_rlp(bad), 1, "pow_target")
    # mix_hash not matching the nonce
    good = rlp.decode(forge_pow_block(x, x.head, coinbase=pow_swarm.addresses[0], difficulty=DIFF, timestamp=1),
                      sedes=LondonBlock)
    wrong_mix = good.copy(header=good.header.copy(mix_hash=b"\x00" * 32))
    exc = rejects(x, rlp.encode(wrong_mix), 1, "pow_target")
    assert exc.field == "mix_hash"
    x.import_block(rlp.encode(good), 1)


@pytest.mark.security(
    finding="identity",
    attack="wrong difficulty (PoI priority encoding, PoW target, PoA in-turn)",
    engine="pow",
    outcome="rejected: rule `wrong_difficulty`",
)
@pytest.mark.security(
    finding="identity",
    attack="block stamped beyond the allowed clock drift",
    engine="pow",
    outcome="deferred: rule `future_timestamp`",
)
def test_pow_wrong_difficulty_and_future(pow_swarm):
    x = pow_swarm.chains[2]
    easy = forge_pow_block(x, x.head, coinbase=pow_swarm.addresses[0], difficulty=2, timestamp=1)
    rejects(x, easy, 1, "wrong_difficulty")
    future = forge_pow_block(x, x.head, coinbase=pow_swarm.addresses[0], difficulty=DIFF, timestamp=50)
    rejects(x, future, 10, "future_timestamp")


def test_pow_longest_chain_then_lower_hash(pow_swarm):
    a, b, x = pow_swarm.chains
    a1 = forge_pow_block(x, x.head, coinbase=pow_swarm.addresses[0], difficulty=DIFF, timestamp=1)
    b1 = forge_pow_block(x, x.head, coinbase=pow_swarm.addresses[1], difficulty=DIFF, timestamp=1)
    x.import_block(a1, 1)
    x.import_block(b1, 1)
    h_a = rlp.decode(a1, sedes=LondonBlock).header
    h_b = rlp.decode(b1, sedes=LondonBlock).header
    assert x.head_hash == min(h_a.hash, h_b.hash)
    loser = h_a if h_a.hash > h_b.hash else h_b
    c2 = forge_pow_block(x, loser, coinbase=pow_swarm.addresses[2], difficulty=DIFF, timestamp=2)
    res = x.import_block(c2, 2)
    assert res.reorg and x.height == 2 and x.get_header(x.head.parent_hash).hash == loser.hash


# ------------------------------------------------------------------- PoW work scale
SCALED = {"difficulty": 4000, "work_scale": 40, "hash_budget": 400}  # headers at 100, 10 keccaks a tick


@pytest.fixture
def scaled_swarm():
    return make_swarm("pow", 2, seed="pow-scaled", engine_params=SCALED)


def test_scaled_block_is_real_pow_and_a_receiver_verifies_it(scaled_swarm):
    a, x = scaled_swarm.chains
    raw, t = None, 0
    while raw is None:
        t += 1
        raw = a.mine(t)
    h = rlp.decode(raw, sedes=LondonBlock).header
    assert h.difficulty == 100  # the header carries difficulty / work_scale ...
    assert pow_digest(h.mining_hash, h.nonce) == h.mix_hash
    assert int.from_bytes(h.mix_hash, "big") <= 2**256 // 100  # ... and its seal meets that target
    assert a.engine.hashes_tried <= 10 * t  # budget 400 a tick at scale 40: 10 keccaks
    x.import_block(raw, t)
    assert x.head_hash == a.head_hash


def test_scaled_receiver_refuses_a_seal_missing_the_scaled_target(scaled_swarm):
    x = scaled_swarm.chains[1]
    header = forge_header(x, x.head, timestamp=1, difficulty=100, coinbase=scaled_swarm.addresses[0],
                          extra_data=POW_VANITY)
    for n in range(10_000):  # a correct mix hash whose digest is above the scaled target
        nonce = n.to_bytes(8, "big")
        d = pow_digest(header.mining_hash, nonce)
        if int.from_bytes(d, "big") > 2**256 // 100:
            break
    rejects(x, block_rlp(header.copy(nonce=nonce, mix_hash=d)), 1, "pow_target")
    # an unscaled block (difficulty 4000, a valid seal for it) is not this chain's difficulty
    unscaled = forge_pow_block(x, x.head, coinbase=scaled_swarm.addresses[0], difficulty=4000, timestamp=1)
    rejects(x, unscaled, 1, "wrong_difficulty")
    assert x.height == 0


def test_work_scale_carries_a_budget_it_does_not_divide():
    never = 40 * 10**30  # no solution in a test's lifetime: every call spends its whole budget
    e = make_engine("pow", coinbase=b"\x01" * 20, difficulty=never, work_scale=40)
    chain = make_swarm("pow", 1, seed="carry").chains[0]
    header = forge_header(chain, chain.head, difficulty=e.difficulty, coinbase=b"\x01" * 20)
    for _ in range(8):
        assert e.seal(header, 50) is None  # 50 / 40 = 1.25 keccaks a call
    assert e.hashes_tried == 10  # floor(8 * 50 / 40): the fraction is carried, neither lost nor rounded up
    e.seal(header, 30)
    assert e.hashes_tried == 10  # 30 / 40: not a keccak yet ...
    e.seal(header, 10)
    assert e.hashes_tried == 11  # ... until the carried 30 and these 10 make one


def test_scaled_search_is_deterministic_whatever_the_budget_split():
    """The carried remainder keeps one nonce sequence: a budget of 50 a tick (1.25 keccaks)
    and one of 4 000 000 (100 000 keccaks) find the same block after the same keccaks."""
    params = {"difficulty": 4096 * 40, "work_scale": 40}
    slow = make_swarm("pow", 2, seed="pow-det", engine_params=dict(params, hash_budget=50)).chains[0]
    fast = make_swarm("pow", 2, seed="pow-det", engine_params=dict(params, hash_budget=4_000_000)).chains[0]
    raw1, ticks = None, 0
    while raw1 is None:
        ticks += 1
        raw1 = slow.mine(1)
    raw2 = fast.mine(1)
    assert raw1 == raw2 and ticks > 1
    assert slow.engine.hashes_tried == fast.engine.hashes_tried


@pytest.mark.parametrize("scale, named", [(0, "work_scale must be an integer >= 1, got 0"),
                                          (1.5, "work_scale must be an integer >= 1, got 1.5"),
                                          (True, "work_scale must be an integer >= 1, got True"),
                                          (7, "work_scale 7 must divide difficulty 4000")])
def test_work_scale_is_checked(scale, named):
    with pytest.raises(ValueError, match=named):
        make_engine("pow", coinbase=b"\x01" * 20, difficulty=4000, work_scale=scale)


# ---------------------------------------------------------------------------------- PoA
@pytest.fixture
def poa_swarm():
    # 4 robots, the first 3 are signers
    return make_swarm("poa", 4, seed="poa-tests", poa_signers=[0, 1, 2])


def _by_addr(swarm, addr):
    return swarm.keys[swarm.addresses.index(addr)]


def test_poa_in_turn_and_out_of_turn(poa_swarm):
    x = poa_swarm.chains[3]
    signers = x.signers
    assert len(signers) == 3 and list(signers) == sorted(signers)
    in_turn = _by_addr(poa_swarm, signers[1 % 3])
    out_turn = _by_addr(poa_swarm, signers[2 % 3])
    b_in = forge_poa_block(x, x.head, key=in_turn, timestamp=1)
    b_out = forge_poa_block(x, x.head, key=out_turn, timestamp=1)
    assert rlp.decode(b_in, sedes=LondonBlock).header.difficulty == 2
    assert rlp.decode(b_out, sedes=LondonBlock).header.difficulty == 1
    x.import_block(b_out, 1)
    res = x.import_block(b_in, 1)
    assert res.reorg and x.head.difficulty == 2  # in-turn wins


def test_poa_miner_loop(poa_swarm):
    chains = poa_swarm.chains
    produced = []
    for t in range(1, 30):
        for c in chains:
            raw = c.mine(t)
            if raw is not None:
                produced.append(raw)
                for o in chains:
                    if o is not c:
                        o.import_block(raw, t)
    heads = {c.head_hash for c in chains}
    assert len(heads) == 1 and chains[0].height >= 10
    assert chains[3].status().blocks_sealed_by_me == 0  # not a signer
    # limit: nobody sealed two consecutive blocks (N=3 -> one of every 2)
    c = chains[0]
    authors = [c.get_header(c.canonical_hash(i)).coinbase for i in range(1, c.height + 1)]
    assert all(authors[i] != authors[i + 1] for i in range(len(authors) - 1))


@pytest.mark.security(
    finding="identity",
    attack="block sealed by a key outside the PoA signer set",
    engine="poa",
    outcome="rejected: rule `not_a_signer`",
)
def test_poa_not_a_signer(poa_swarm):
    x = poa_swarm.chains[0]
    raw = forge_poa_block(x, x.head, key=poa_swarm.keys[3], timestamp=1)
    rejects(x, raw, 1, "not_a_signer")


@pytest.mark.security(
    finding="identity",
    attack="wrong difficulty (PoI priority encoding, PoW target, PoA in-turn)",
    engine="poa",
    outcome="rejected: rule `wrong_difficulty`",
)
def test_poa_wrong_difficulty(poa_swarm):
    x = poa_swarm.chains[3]
    signer = _by_addr(poa_swarm, x.signers[1])  # in turn for block 1
    rejects(x, forge_poa_block(x, x.head, key=signer, timestamp=1, difficulty=1), 1, "wrong_difficulty")
    other = _by_addr(poa_swarm, x.signers[0])
    rejects(x, forge_poa_block(x, x.head, key=other, timestamp=1, difficulty=2), 1, "wrong_difficulty")


@pytest.mark.security(
    finding="identity",
    attack="sealing more often than the signer limit allows",
    engine="poa",
    outcome="rejected: rule `signer_limit`",
)
@pytest.mark.security(
    finding="identity",
    attack="sealing before the engine's time slot (PoI priority slot, PoA period)",
    engine="poa",
    outcome="rejected: rule `timestamp_too_early`",
)
@pytest.mark.security(
    finding="identity",
    attack="block stamped beyond the allowed clock drift",
    engine="poa",
    outcome="deferred: rule `future_timestamp`",
)
def test_poa_signer_limit_and_period(poa_swarm):
    x = poa_swarm.chains[3]
    s0 = _by_addr(poa_swarm, x.signers[0])
    s1 = _by_addr(poa_swarm, x.signers[1])
    x.import_block(forge_poa_block(x, x.head, key=s0, timestamp=1), 1)
    rejects(x, forge_poa_block(x, x.head, key=s0, timestamp=2), 2, "signer_limit")
    # period 1 s: same timestamp as the parent is refused by py-evm's own header rule,
    # a 2 s period engine refuses +1 s
    rejects(x, forge_poa_block(x, x.head, key=s1, timestamp=1), 1, "invalid_header")
    x.import_block(forge_poa_block(x, x.head, key=s1, timestamp=2), 2)
    rejects(x, forge_poa_block(x, x.head, key=s0, timestamp=50), 10, "future_timestamp")
    slow = make_swarm("poa", 3, seed="poa-tests", engine_params={"period_s": 5}).chains[0]
    rejects(slow, forge_poa_block(slow, slow.head, key=s0, timestamp=3), 3, "timestamp_too_early")


@pytest.mark.security(
    finding="identity",
    attack="bad seal (zeroed, bad recovery id, high-s twin of a valid one)",
    engine="poa",
    outcome="rejected: rule `bad_seal`",
)
@pytest.mark.security(
    finding="identity",
    attack="coinbase names another robot than the sealer",
    engine="poa",
    outcome="rejected: rule `wrong_author`",
)
def test_poa_bad_seal_and_wrong_author(poa_swarm):
    x = poa_swarm.chains[3]
    s0 = _by_addr(poa_swarm, x.signers[0])
    good = rlp.decode(forge_poa_block(x, x.head, key=s0, timestamp=1), sedes=LondonBlock)
    bad = good.copy(header=good.header.copy(extra_data=good.header.extra_data[:-65] + b"\x00" * 65))
    rejects(x, rlp.encode(bad), 1, "bad_seal")
    # coinbase claims another signer: the seal recovers s0
    hdr = forge_header(x, x.head, timestamp=1, difficulty=good.header.difficulty,
                       coinbase=x.signers[1], extra_data=good.header.extra_data)
    rejects(x, block_rlp(reseal(hdr, s0)), 1, "wrong_author")
    # extra data of the wrong size
    hdr = forge_header(x, x.head, timestamp=1, difficulty=1, coinbase=address(s0), extra_data=b"\x00" * 40)
    rejects(x, block_rlp(hdr), 1, "bad_extra_data")


def test_make_engine_factory():
    k = key_from_seed("factory")
    assert make_engine("pow", key=k).miner == address(k)
    assert make_engine("poa", key=k).name == "poa"
    assert make_engine("poi").miner is None
    with pytest.raises(ValueError):
        make_engine("pos")

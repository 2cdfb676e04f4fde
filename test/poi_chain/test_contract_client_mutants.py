"""The client's pure-Python mirrors of the contracts' draws and rules, without an EVM, against
the rule definitions (contract README): the draws are recomputed here from their stated
definition, the outcomes written from the rules, so a changed mirror shows up as a wrong
colour in milliseconds (the cross-checks against the EVM are in test_contract_strobel.py and
test_contract_native.py)."""
import eth_abi
import pytest
from eth_utils import keccak, to_checksum_address

from poi_chain.contract import DecisionContract, constants as C
from poi_chain.contract.client import native_pick, native_rule, strobel_draw, strobel_rule

W, B, NONE = C.WHITE, C.BLACK, C.NO_COLOUR
DMVD, DC, DMMD = C.RULE_DMVD, C.RULE_DC, C.RULE_DMMD
HASHES = [keccak(bytes([i])) for i in range(12)]
ROBOTS = [keccak(b"robot" + bytes([i]))[:20] for i in range(12)]


def drawn(stable_hash, robot, n):
    """strobel.vy: seed = keccak(blockhash(S) ++ robot); i_k = keccak(seed ++ uint256(k)) mod n (k = 0, 1),
    pick = keccak(seed ++ uint256(2)) mod 2."""
    seed = keccak(stable_hash + robot)
    word = [int.from_bytes(keccak(seed + k.to_bytes(32, "big")), "big") for k in range(3)]
    return word[0] % n, word[1] % n, word[2] % 2


def picked(prev_hash, robot, n, own):
    """native.vy: r = keccak(prev_hash ++ robot) mod (n - 1 if the caller published else n),
    then skip the caller's own index."""
    m = n - (own is not None)
    r = int.from_bytes(keccak(prev_hash + robot), "big") % m
    return r + 1 if own is not None and r >= own else r


def test_strobel_draw_is_the_stated_definition_for_every_vote_count():
    seen_picks = set()
    for h in HASHES:
        for robot in ROBOTS:
            for n in (1, 2, 3, 7):
                got = strobel_draw(h, robot, n)
                assert got == drawn(h, robot, n)
                assert 0 <= got[0] < n and 0 <= got[1] < n
                seen_picks.add(got[2])
    assert seen_picks == {0, 1}
    # the hash may be given as hex, with or without 0x
    assert strobel_draw("0x" + HASHES[0].hex(), ROBOTS[0], 5) == strobel_draw(HASHES[0].hex(), ROBOTS[0], 5)


def test_strobel_rules_against_their_definitions():
    votes = ((B, 2000), (W, 6000), (B, 9000))
    for h in HASHES:
        for robot in ROBOTS:
            i1, i2, pick = drawn(h, robot, len(votes))
            sampled = votes[i1] if pick == 0 else votes[i2]
            assert strobel_rule(DMVD, W, 5000, votes, h, robot) == sampled[0]
            # DC: the sampled colour only if its quality is strictly above the caller's
            for q in (sampled[1] - 1, sampled[1], sampled[1] + 1):
                want = sampled[0] if sampled[1] > q else W
                assert strobel_rule(DC, W, q, votes, h, robot) == want, q
            cols = [votes[i1][0], votes[i2][0]]
            for own in (W, B):
                w, b = (cols + [own]).count(W), (cols + [own]).count(B)
                assert strobel_rule(DMMD, own, 5000, votes, h, robot) == (W if w > b else B)


def test_strobel_dmmd_split_keeps_own_and_nothing_to_sample_keeps_own():
    # with only colours W and B and three voices there is always a majority; a NONE own
    # colour with two different drawn votes is the tie
    votes = ((B, 1000), (W, 1000))
    ties = [(h, r) for h in HASHES for r in ROBOTS if len(set(drawn(h, r, 2)[:2])) == 2]
    assert ties
    for h, robot in ties:
        assert strobel_rule(DMMD, NONE, 5000, votes, h, robot) == NONE
    for rule in (DMVD, DC, DMMD):
        assert strobel_rule(rule, B, 0, (), HASHES[0], ROBOTS[0]) == B


def test_strobel_refuses_an_unknown_rule_and_a_quality_above_the_scale():
    votes = ((B, 9000),)
    for rule in (0, 4, 255):
        assert strobel_rule(rule, W, 5000, votes, HASHES[0], ROBOTS[0]) == NONE
        assert strobel_rule(rule, W, 5000, (), HASHES[0], ROBOTS[0]) == NONE
    assert strobel_rule(DMVD, W, C.QUALITY_SCALE + 1, votes, HASHES[0], ROBOTS[0]) == NONE
    assert strobel_rule(DMVD, W, C.QUALITY_SCALE, votes, HASHES[0], ROBOTS[0]) == B
    # one vote: both draws take it
    assert strobel_rule(DMMD, W, 5000, votes, HASHES[1], ROBOTS[1]) == B
    assert strobel_rule(DC, W, 8999, votes, HASHES[1], ROBOTS[1]) == B
    assert strobel_rule(DC, W, 9000, votes, HASHES[1], ROBOTS[1]) == W


def test_native_pick_is_the_stated_definition_and_never_the_caller():
    for h in HASHES:
        for robot in ROBOTS:
            for n in (2, 3, 5):
                for own in (None, *range(n)):
                    j = native_pick(h, robot, n, own)
                    assert j == picked(h, robot, n, own)
                    assert 0 <= j < n and j != own
    assert native_pick(HASHES[0], ROBOTS[0], 1, 0) is None   # alone
    assert native_pick(HASHES[0], ROBOTS[0], 0, None) is None
    assert native_pick(HASHES[0], ROBOTS[0], 1, None) == 0   # never published: the one robot


def test_native_rules_against_their_definitions():
    opinions = ((W, 3000), (B, 7000), (B, 5000), (W, 9000))
    for h in HASHES:
        for robot in ROBOTS:
            for me in (None, 0, 1, 2, 3):
                own, own_q = opinions[me] if me is not None else (NONE, 0)
                c, q = opinions[picked(h, robot, len(opinions), me)]
                assert native_rule(DMVD, me, opinions, h, robot) == c
                assert native_rule(DC, me, opinions, h, robot) == (c if q > own_q else own)
                # DMMD: the majority of every published opinion, a tie keeps the own one
                assert native_rule(DMMD, me, opinions, h, robot) == own
                if me != 3:
                    assert native_rule(DMMD, me, opinions[:3], h, robot) == B
                assert native_rule(DMMD, me, opinions + ((W, 1),), h, robot) == W
                assert native_rule(9, me, opinions, h, robot) == NONE


@pytest.mark.parametrize("rule", [DMVD, DC])
def test_native_alone_keeps_own_and_dc_needs_a_strictly_better_quality(rule):
    assert native_rule(rule, 0, ((B, 4000),), HASHES[0], ROBOTS[0]) == B
    pair = ((W, 5000), (B, 5000))   # the other robot is always the one sampled
    assert native_rule(DC, 0, pair, HASHES[0], ROBOTS[0]) == W
    assert native_rule(DC, 0, ((W, 4999), (B, 5000)), HASHES[0], ROBOTS[0]) == B
    assert native_rule(DMVD, 0, pair, HASHES[0], ROBOTS[0]) == B


def test_a_hash_of_the_wrong_length_is_refused_naming_the_length():
    strobel = DecisionContract("strobel")
    for bad in (bytes(31), bytes(33), "0x" + "00" * 31):
        with pytest.raises(ValueError, match="^expected a 32-byte hash$"):
            strobel.vote_calldata(W, 5000, 12, bad)


def test_a_decoded_address_is_checksummed():
    strobel = DecisionContract("strobel")
    raw = b"\xab" * 20
    (got,) = strobel.decode("controller", eth_abi.encode(["address"], [raw]))
    assert got == to_checksum_address(raw) == "0xABaBaBaBABabABabAbAbABAbABabababaBaBABaB"

"""Strobel-mode decision contract against expectations worked out by hand, on the real EVM.

Every expected value below was written from the rule definitions (thesis ch. 6 after Strobel's
``Byzantine.sol``; contract README), not from the contract or from ``client.strobel_rule``:

* DMVD: the colour of the sampled vote.
* DC: the sampled vote's colour if its quality is strictly greater than the caller's CURRENT
  quality (the argument of apply_rule), else the caller's own colour.
* DMMD: majority of the two drawn votes and the caller's own colour (a 1-1 split: own wins).
* No vote mined in the stable block S: own colour, whatever the rule.

A rule case lists the votes mined in S (mining order) and, for the outcome, either one colour
(forced: every draw gives it) or one colour per possible draw: for DMVD/DC keyed by the index
of the sampled vote, for DMMD keyed by the sorted pair of drawn indices. The draw itself is
computed here from its definition (keccak, below), so a wrong draw in the contract shows up as
a wrong colour. Each case runs for several callers (different addresses, hence different
draws) that share one own colour and one current quality.

Result codes: every check of register / vote / apply_rule at its boundary, and the order in
which the checks apply when a transaction breaks several rules.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional, Tuple, Union

import eth_abi
import pytest
from eth_utils import keccak

from contract_chain_fixture import ContractChain
from poi_chain.contract import constants as C

W, B = C.WHITE, C.BLACK
DMVD, DC, DMMD = C.RULE_DMVD, C.RULE_DC, C.RULE_DMMD
N_CALLERS = 6
PRE_BLOCKS = 10          # registration is mined in block 11 -> assignment for stable block 5


def drawn(stable_hash: bytes, robot: bytes, n: int) -> Tuple[int, int, int]:
    """(i1, i2, pick) by the contract's stated definition:
    seed = keccak256(blockhash(S) ++ bytes20(robot)); i_k = uint256(keccak256(seed ++ uint256(k)))."""
    seed = keccak(stable_hash + robot)
    word = [int.from_bytes(keccak(seed + k.to_bytes(32, "big")), "big") for k in range(3)]
    return word[0] % n, word[1] % n, word[2] % 2


def codes(ch, mined):
    return [ch.contract.decode_code(o) for o in mined.outputs()]


def event_codes(ch, receipt):
    return [e.args["code"] for e in ch.contract.decode_logs(receipt.logs)]


# ---------------------------------------------------------------- decision rules
@dataclass(frozen=True)
class RuleCase:
    id: str
    rule: int
    own: int                                   # the callers' assigned colour
    quality: int                               # the callers' current quality (apply_rule's argument)
    stable_votes: Tuple[Tuple[int, int], ...]  # (colour, quality) mined in S, in this order
    expect: Union[int, Dict]                   # forced colour, or colour per draw (module doc)
    last_vote: Optional[int] = None            # quality of the callers' last vote, mined before S


RULE_CASES = [
    # nothing to sample in S: own colour for every rule, even DC with quality 0
    RuleCase("no-votes-dmvd", DMVD, W, 5000, (), W),
    RuleCase("no-votes-dc-q0", DC, W, 0, (), W),
    RuleCase("no-votes-dmmd", DMMD, B, 5000, (), B),
    # one vote in S: both draws take it
    RuleCase("one-vote-dmvd", DMVD, W, 5000, ((B, 9000),), B),
    RuleCase("one-vote-dmmd-drawn-twice", DMMD, W, 5000, ((B, 9000),), B),   # B, B, own W -> B
    RuleCase("dc-lower-current-adopts", DC, W, 8999, ((B, 9000),), B),
    RuleCase("dc-equal-keeps-own", DC, W, 9000, ((B, 9000),), W),
    RuleCase("dc-higher-keeps-own", DC, W, 9001, ((B, 9000),), W),
    RuleCase("dc-top-quality-beats-9999", DC, W, 9999, ((B, 10_000),), B),
    RuleCase("dc-top-quality-never-beaten", DC, W, 10_000, ((B, 10_000),), W),
    RuleCase("dc-zero-does-not-beat-zero", DC, W, 0, ((B, 0),), W),
    RuleCase("dc-one-beats-zero", DC, W, 0, ((B, 1),), B),
    # DC uses the current quality, not the one of the caller's last accepted vote:
    # last vote 0.95 but now 0.8999 -> the 0.9 votes win (the old contract kept white)
    RuleCase("dc-current-below-last-vote", DC, W, 8999, ((B, 9000), (B, 9000)), B, last_vote=9500),
    # never voted (the old contract compared with 0) but now 0.95 -> keeps white
    RuleCase("dc-first-decision-uses-current", DC, W, 9500, ((B, 9000), (B, 9000)), W),
    # a vote before S is not sampled: the callers' own white 0.1 vote in S-1 changes nothing
    RuleCase("vote-before-stable-block-ignored", DMVD, W, 1000, ((B, 4000), (B, 4000)), B, last_vote=1000),
    # unanimous S, caller black
    RuleCase("unanimous-white-dmvd", DMVD, B, 5000, ((W, 4000), (W, 4000), (W, 4000)), W),
    RuleCase("unanimous-white-dmmd", DMMD, B, 5000, ((W, 4000), (W, 4000), (W, 4000)), W),
    RuleCase("unanimous-white-dc-adopts", DC, B, 3999, ((W, 4000), (W, 4000), (W, 4000)), W),
    RuleCase("unanimous-white-dc-keeps", DC, B, 4000, ((W, 4000), (W, 4000), (W, 4000)), B),
    # two votes of different colours: the outcome depends on the draw
    RuleCase("split-dmvd", DMVD, W, 5000, ((B, 3000), (W, 7000)), {0: B, 1: W}),
    RuleCase("split-dc-only-better-vote-wins", DC, B, 5000, ((B, 3000), (W, 7000)), {0: B, 1: W}),
    RuleCase("split-dc-equal-to-best-keeps", DC, B, 7000, ((B, 3000), (W, 7000)), {0: B, 1: B}),
    RuleCase("split-dc-below-both", DC, W, 2000, ((B, 3000), (W, 7000)), {0: B, 1: W}),
    RuleCase("split-dmmd-own-black", DMMD, B, 5000, ((B, 3000), (W, 7000)),
             {(0, 0): B, (0, 1): B, (1, 1): W}),
    RuleCase("split-dmmd-own-white", DMMD, W, 5000, ((B, 3000), (W, 7000)),
             {(0, 0): B, (0, 1): W, (1, 1): W}),
    # three votes
    RuleCase("three-dmvd", DMVD, W, 5000, ((B, 2000), (W, 6000), (B, 9000)), {0: B, 1: W, 2: B}),
    RuleCase("three-dc", DC, W, 6000, ((B, 2000), (W, 6000), (B, 9000)), {0: W, 1: W, 2: B}),
    RuleCase("three-dmmd", DMMD, W, 5000, ((B, 2000), (W, 6000), (B, 9000)),
             {(0, 0): B, (0, 1): W, (0, 2): B, (1, 1): W, (1, 2): W, (2, 2): B}),
]


def expected(case: RuleCase, draw: Tuple[int, int, int]):
    """(colour, key of the hand table entry used)."""
    if isinstance(case.expect, int):
        return case.expect, None
    i1, i2, pick = draw
    key = tuple(sorted((i1, i2))) if case.rule == DMMD else (i1 if pick == 0 else i2)
    return case.expect[key], key


@pytest.mark.parametrize("case", RULE_CASES, ids=lambda c: c.id)
def test_rule_outcome_matches_hand_worked_table(case):
    voters = list(range(len(case.stable_votes)))
    callers = [len(voters) + k for k in range(N_CALLERS)]
    ch = ContractChain("strobel", n_robots=len(voters) + N_CALLERS)
    ch.mine_empty(PRE_BLOCKS)
    colours = [c for c, _ in case.stable_votes] + [case.own] * N_CALLERS
    assert codes(ch, ch.mine([ch.tx(i, "register", c) for i, c in enumerate(colours)])) == [C.OK] * len(colours)

    def vote(i, q):
        a = ch.assignment(i)
        return ch.tx(i, "vote", a.opinion, q, a.stable_block, a.stable_hash)

    if case.last_vote is not None:
        m = ch.mine([vote(i, case.last_vote) for i in callers])
        assert codes(ch, m) == [C.OK] * N_CALLERS
    m = ch.mine([vote(i, q) for i, (_, q) in zip(voters, case.stable_votes)])
    assert codes(ch, m) == [C.OK] * len(voters)
    s = m.block.header.block_number
    ch.mine_until(s + C.BLOCK_DELAY - 1)      # views run as block S+6, whose stable block is S

    wants, keys = [], set()
    for i in callers:
        draw = drawn(ch.block_hash(s), ch.addresses[i], len(voters)) if voters else None
        want, key = expected(case, draw) if voters else (case.expect, None)
        wants.append(want)
        keys.add(key)
        assert ch.ask(i, case.rule, case.quality) == want, (i, draw)
        assert ch.contract.decode_ask_for(
            ch.view(ch.contract.ask_for_calldata(ch.addresses[i], case.rule, case.quality))) == want
    if isinstance(case.expect, dict):
        # the callers' draws reach more than one entry of the hand table
        assert len(keys) > 1, keys

    m = ch.mine([ch.tx(i, "apply_rule", case.rule, case.quality) for i in callers])
    assert m.block.header.block_number == s + C.BLOCK_DELAY
    assert codes(ch, m) == wants
    for i, want, receipt in zip(callers, wants, m.receipts):
        assert tuple(ch.assignment(i)) == (want, s, ch.block_hash(s))
        ev = ch.contract.decode_logs(receipt.logs)
        assert [(e.name, e.args["code"], e.args["rule"], e.args["opinion"]) for e in ev] == \
            [("OpinionAssigned", C.OK, case.rule, want)]


def test_votes_beside_the_stable_block_are_not_sampled():
    # black votes in S-1 and S+1, none in S: the rule is applied to nothing -> own white
    ch = ContractChain("strobel", n_robots=4)
    ch.mine_empty(PRE_BLOCKS)
    ch.mine([ch.tx(0, "register", W), ch.tx(1, "register", B)])

    def black_vote():
        a = ch.assignment(1)
        return ch.tx(1, "vote", B, 10_000, a.stable_block, a.stable_hash)

    assert codes(ch, ch.mine([black_vote()])) == [C.OK]
    s = ch.mine().block.header.block_number
    assert codes(ch, ch.mine([black_vote()])) == [C.OK]
    ch.mine_until(s + C.BLOCK_DELAY - 1)
    for rule in (DMVD, DC, DMMD):
        assert ch.ask(0, rule, 0) == W
    m = ch.mine([ch.tx(0, "apply_rule", DMVD, 0)])
    assert codes(ch, m) == [W] and tuple(ch.assignment(0)) == (W, s, ch.block_hash(s))


def test_caller_may_draw_its_own_vote():
    # the only vote in S is the caller's own white one: DMVD and DMMD give white, and DC keeps
    # white whatever the quality (adopting its own vote gives the same colour)
    ch = ContractChain("strobel", n_robots=3)
    ch.mine_empty(PRE_BLOCKS)
    ch.mine([ch.tx(0, "register", W), ch.tx(1, "register", B)])
    a = ch.assignment(0)
    s = ch.mine([ch.tx(0, "vote", W, 9000, a.stable_block, a.stable_hash)]).block.header.block_number
    ch.mine_until(s + C.BLOCK_DELAY - 1)
    assert [ch.ask(0, r, q) for r, q in ((DMVD, 0), (DMMD, 0), (DC, 0), (DC, 10_000))] == [W] * 4
    assert [ch.ask(1, r, q) for r, q in ((DMVD, 5000), (DMMD, 5000), (DC, 8999), (DC, 9000))] == [W, W, W, B]


# ---------------------------------------------------------------- result codes of vote()
@dataclass(frozen=True)
class VoteCase:
    id: str
    code: int
    robot: int = 0                 # robot 0 registered white, robot 1 black, robot 2 never registered
    colour: Optional[int] = None   # None: the colour assigned to robot 0
    quality: int = 5000
    block: str = "assigned"        # assigned | next | before | future
    hash: str = "right"            # right | wrong | other-block
    mined_age: int = 8             # block number of the vote's block minus stable block 5
    pre: str = ""                  # "" | flagged | contingent-full
    flags: bool = False            # robot 0 is Byzantine afterwards


STABLE = PRE_BLOCKS + 1 - C.BLOCK_DELAY      # 5: stable block of the registration in block 11
VOTE_CASES = [
    VoteCase("accepted", C.OK),
    VoteCase("quality-0-accepted", C.OK, quality=0),
    VoteCase("quality-10000-accepted", C.OK, quality=10_000),
    VoteCase("age-24-accepted", C.OK, mined_age=24),
    # 14: bad input
    VoteCase("quality-10001", C.REJECT_BAD_INPUT, quality=10_001),
    VoteCase("colour-none", C.REJECT_BAD_INPUT, colour=C.NO_COLOUR),
    VoteCase("colour-3", C.REJECT_BAD_INPUT, colour=3),
    # 8: block.number - stable_block >= 25
    VoteCase("age-25-outdated", C.REJECT_OUTDATED, mined_age=25),
    VoteCase("age-40-outdated", C.REJECT_OUTDATED, mined_age=40),
    # 9: no assignment for the referenced block
    VoteCase("unregistered-robot", C.REJECT_NO_OPINION, robot=2, colour=W),
    VoteCase("block-after-assignment", C.REJECT_NO_OPINION, block="next"),
    VoteCase("block-before-assignment", C.REJECT_NO_OPINION, block="before"),
    VoteCase("future-block", C.REJECT_NO_OPINION, block="future", hash="wrong"),
    # 10: the hash of the referenced block is not this chain's
    VoteCase("wrong-hash", C.REJECT_HASH_MISMATCH, hash="wrong"),
    VoteCase("hash-of-another-block", C.REJECT_HASH_MISMATCH, hash="other-block"),
    # 11: colour differs from the assignment -> flagged
    VoteCase("wrong-colour", C.REJECT_WRONG_COLOUR, colour=B, quality=10_000, flags=True),
    # 12: 50 votes already accepted for this stable block
    VoteCase("contingent-exhausted", C.REJECT_CONTINGENT, pre="contingent-full"),
    # 13: flagged earlier
    VoteCase("flagged-correct-vote", C.REJECT_BYZANTINE, pre="flagged", flags=True),
    # the order of the checks when a vote breaks several rules
    VoteCase("flagged-before-bad-input", C.REJECT_BYZANTINE, pre="flagged", colour=3, flags=True),
    VoteCase("bad-input-before-outdated", C.REJECT_BAD_INPUT, colour=3, mined_age=30),
    VoteCase("outdated-before-no-opinion", C.REJECT_OUTDATED, block="before", mined_age=25),
    VoteCase("no-opinion-before-hash", C.REJECT_NO_OPINION, block="next", hash="wrong"),
    VoteCase("hash-before-wrong-colour-no-flag", C.REJECT_HASH_MISMATCH, colour=B, hash="wrong"),
    VoteCase("wrong-colour-before-contingent", C.REJECT_WRONG_COLOUR, colour=B, pre="contingent-full",
             flags=True),
]


def _view(ch, fn, *args):
    return ch.contract.decode_one(fn, ch.view(ch.contract.calldata(fn, *args)))


@pytest.mark.parametrize("case", VOTE_CASES, ids=lambda c: c.id)
def test_vote_code_matches_hand_worked_table(case):
    ch = ContractChain("strobel", n_robots=3)
    ch.mine_empty(PRE_BLOCKS)
    assert codes(ch, ch.mine([ch.tx(0, "register", W), ch.tx(1, "register", B)])) == [C.OK, C.OK]
    a = ch.assignment(0)
    assert (a.opinion, a.stable_block) == (W, STABLE)
    if case.pre == "flagged":
        assert codes(ch, ch.mine([ch.tx(0, "vote", B, 5000, a.stable_block, a.stable_hash)])) == \
            [C.REJECT_WRONG_COLOUR]
    elif case.pre == "contingent-full":
        m = ch.mine([ch.tx(0, "vote", W, 5000, a.stable_block, a.stable_hash) for _ in range(C.CONTINGENT)])
        assert codes(ch, m) == [C.OK] * C.CONTINGENT
    ch.mine_until(STABLE + case.mined_age - 1)
    block = {"assigned": STABLE, "next": STABLE + 1, "before": STABLE - 1, "future": 10**9}[case.block]
    block_hash = {"right": ch.block_hash(block) if block <= ch.head.block_number else None,
                  "wrong": b"\x42" * 32, "other-block": ch.block_hash(STABLE + 1)}[case.hash]
    colour = W if case.colour is None else case.colour
    before = (ch.info(0), ch.counts(), _view(ch, "contingent_used", ch.addresses[case.robot], block))

    m = ch.mine([ch.tx(case.robot, "vote", colour, case.quality, block, block_hash)])
    n = m.block.header.block_number
    assert n - STABLE == case.mined_age
    assert codes(ch, m) == [case.code]
    assert not m.computations[0].is_error                 # a rule violation never reverts
    ev = ch.contract.decode_logs(m.receipts[0].logs)
    assert [(e.name, e.args["code"], e.args["opinion"], e.args["quality"], e.args["stable_block"]) for e in ev] == \
        [("VoteCast", case.code, colour, case.quality, block)]
    assert _view(ch, "last_code", ch.addresses[case.robot]) == case.code
    assert _view(ch, "is_byzantine", ch.addresses[0]) == case.flags
    info0, counts0, used0 = before
    if case.code == C.OK:
        assert _view(ch, "votes_in_block", n) == 1
        assert ch.contract.decode("get_vote", ch.view(ch.contract.calldata("get_vote", n, 0))) == (W, case.quality)
        assert ch.counts() == (counts0[0] + 1, counts0[1])
        assert ch.info(0).quality == case.quality and ch.info(0).vote_count == info0.vote_count + 1
        assert _view(ch, "contingent_used", ch.addresses[0], block) == used0 + 1
    else:
        # stored nothing: no vote in this block, counts, quality, accepted votes and contingent as before
        assert _view(ch, "votes_in_block", n) == 0
        assert ch.counts() == counts0
        assert (ch.info(0).quality, ch.info(0).vote_count) == (info0.quality, info0.vote_count)
        assert _view(ch, "contingent_used", ch.addresses[case.robot], block) == used0
        assert _view(ch, "rejected_count", ch.addresses[case.robot]) >= 1
    assert ch.assignment(0).opinion == W                   # a vote never changes the assignment


# ---------------------------------------------------------------- register() and apply_rule()
def test_register_codes():
    ch = ContractChain("strobel", n_robots=4)
    ch.mine_empty(PRE_BLOCKS)
    m = ch.mine([ch.tx(0, "register", C.NO_COLOUR), ch.tx(1, "register", 3), ch.tx(2, "register", B)])
    assert codes(ch, m) == [C.REJECT_BAD_INPUT, C.REJECT_BAD_INPUT, C.OK]
    assert [_view(ch, "registered", ch.addresses[i]) for i in range(3)] == [False, False, True]
    assert _view(ch, "robot_count") == 1
    # once per address; bad input is checked before "already registered"
    m = ch.mine([ch.tx(2, "register", W), ch.tx(2, "register", 3), ch.tx(0, "register", W)])
    assert codes(ch, m) == [C.REJECT_ALREADY_REGISTERED, C.REJECT_BAD_INPUT, C.OK]
    assert [event_codes(ch, r) for r in m.receipts] == \
        [[C.REJECT_ALREADY_REGISTERED], [C.REJECT_BAD_INPUT], [C.OK]]
    assert ch.assignment(2).opinion == B and _view(ch, "robot_count") == 2


@pytest.mark.parametrize("robot, rule, quality, code", [
    (0, DMVD, 10_000, C.OK),
    (0, DC, 0, C.OK),
    (0, 0, 5000, C.REJECT_BAD_RULE),
    (0, 4, 5000, C.REJECT_BAD_RULE),
    (0, 255, 5000, C.REJECT_BAD_RULE),
    (0, DC, 10_001, C.REJECT_BAD_INPUT),
    (0, DMMD, 2**256 - 1, C.REJECT_BAD_INPUT),
    (1, DMVD, 5000, C.REJECT_NOT_REGISTERED),
    # order: not registered, then the rule, then the quality
    (1, 9, 10_001, C.REJECT_NOT_REGISTERED),
    (0, 9, 10_001, C.REJECT_BAD_RULE),
], ids=["dmvd-q10000", "dc-q0", "rule-0", "rule-4", "rule-255", "q-10001", "q-max-uint",
        "unregistered", "unregistered-before-rule", "rule-before-quality"])
def test_apply_rule_codes(robot, rule, quality, code):
    ch = ContractChain("strobel", n_robots=2)
    ch.mine_empty(PRE_BLOCKS)
    ch.mine([ch.tx(0, "register", B)])
    before = tuple(ch.assignment(0))
    ch.mine_empty(3)
    m = ch.mine([ch.tx(robot, "apply_rule", rule, quality)])
    assert not m.computations[0].is_error
    assert event_codes(ch, m.receipts[0]) == [code]
    if code == C.OK:
        s = m.block.header.block_number - C.BLOCK_DELAY
        assert codes(ch, m) == [B]                         # no votes in S: keeps black
        assert tuple(ch.assignment(0)) == (B, s, ch.block_hash(s))
    else:
        assert codes(ch, m) == [C.NO_COLOUR]               # rejected: no colour, nothing assigned
        assert tuple(ch.assignment(0)) == before
        assert not _view(ch, "registered", ch.addresses[1])
        assert ch.contract.decode_ask(ch.view(ch.contract.calldata("ask", rule, quality), ch.addresses[robot])) \
            == C.NO_COLOUR


def test_out_of_range_abi_words_revert_without_state_change():
    # raw call data no honest client builds: a uint8 word of 256, and call data cut short
    ch = ContractChain("strobel", n_robots=2)
    ch.mine_empty(PRE_BLOCKS)
    ch.mine([ch.tx(0, "register", W)])
    a = ch.assignment(0)
    vote_sel = ch.contract.calldata("vote", W, 0, 0, a.stable_hash)[:4]
    rule_sel = ch.contract.calldata("apply_rule", DMVD, 0)[:4]
    bad = [vote_sel + eth_abi.encode(["uint256", "uint256", "uint256", "bytes32"],
                                     [256 + W, 5000, a.stable_block, a.stable_hash]),
           rule_sel + eth_abi.encode(["uint256", "uint256"], [256 + DMVD, 5000]),
           ch.contract.calldata("apply_rule", DMVD, 5000)[:4 + 32]]
    raws = []
    for data in bad:
        raws.append(ch.contract.signed_tx(data, nonce=ch.nonces[ch.addresses[0]], chain_id=4242,
                                          private_key=ch.keys[0].to_bytes(), gas=200_000,
                                          max_fee_per_gas=50 * 10**9))
        ch.nonces[ch.addresses[0]] += 1
    m = ch.mine(raws)
    assert [c.is_error for c in m.computations] == [True, True, True]
    assert [r.logs for r in m.receipts] == [(), (), ()]
    info = ch.info(0)
    assert (info.vote_count, info.last_code, _view(ch, "rejected_count", ch.addresses[0])) == (0, 0, 0)
    assert tuple(ch.assignment(0)) == tuple(a)

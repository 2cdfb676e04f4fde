"""Decision contract, mode strobel, on a real py-evm LondonVM chain."""
from eth_utils import to_checksum_address

from contract_chain_fixture import ContractChain
from poi_chain.contract import constants as C
from poi_chain.contract.client import strobel_draw, strobel_rule


def codes(chain, mined):
    return [chain.contract.decode_code(o) for o in mined.outputs()]


def registered_chain(colours, pre_blocks=10, **kw):
    """Chain with robots i registered with colours[i] in block pre_blocks+1."""
    ch = ContractChain("strobel", n_robots=max(len(colours) + 1, 2), **kw)
    ch.mine_empty(pre_blocks)
    m = ch.mine([ch.tx(i, "register", c) for i, c in enumerate(colours)])
    assert codes(ch, m) == [C.OK] * len(colours)
    return ch


def vote_args(ch, i, colour=None, quality=5000):
    a = ch.assignment(i)
    return (a.opinion if colour is None else colour, quality, a.stable_block, a.stable_hash)


def test_register_assigns_stable_block():
    ch = registered_chain([C.WHITE, C.BLACK])
    a = ch.assignment(0)
    reg_block = ch.head.block_number                   # 11
    assert a.opinion == C.WHITE
    assert a.stable_block == reg_block - C.BLOCK_DELAY
    assert a.stable_hash == ch.block_hash(a.stable_block)
    assert ch.assignment(1).opinion == C.BLACK
    n, h = ch.contract.decode_stable_block(ch.view(ch.contract.stable_block_calldata()))
    assert (n, h) == (reg_block + 1 - C.BLOCK_DELAY, ch.block_hash(reg_block + 1 - C.BLOCK_DELAY))
    # register once only
    m = ch.mine([ch.tx(0, "register", C.BLACK)])
    assert codes(ch, m) == [C.REJECT_ALREADY_REGISTERED]
    assert ch.assignment(0).opinion == C.WHITE
    ev = ch.contract.decode_logs(m.receipts[0].logs)
    assert ev[0].name == "OpinionAssigned" and ev[0].args["code"] == C.REJECT_ALREADY_REGISTERED


def test_valid_vote_accepted():
    ch = registered_chain([C.WHITE, C.BLACK])
    m = ch.mine([ch.tx(0, "vote", *vote_args(ch, 0, quality=7300)),
                 ch.tx(1, "vote", *vote_args(ch, 1, quality=4100))])
    assert codes(ch, m) == [C.OK, C.OK]
    assert not any(c.is_error for c in m.computations)
    ev = ch.contract.decode_logs(m.receipts[0].logs)
    assert [e.name for e in ev] == ["VoteCast"]
    assert ev[0].args == {"robot": to_checksum_address(ch.addresses[0]),
                          "code": C.OK, "opinion": C.WHITE, "quality": 7300,
                          "stable_block": ch.assignment(0).stable_block}
    info = ch.info(0)
    assert (info.opinion, info.quality, info.is_byzantine, info.vote_count, info.last_code) == \
        (C.WHITE, 7300, False, 1, C.OK)
    assert ch.counts() == (1, 1)
    n = m.block.header.block_number
    vib = ch.contract.decode_one("votes_in_block", ch.view(ch.contract.calldata("votes_in_block", n)))
    assert vib == 2
    assert ch.contract.decode("get_vote", ch.view(ch.contract.calldata("get_vote", n, 1))) == (C.BLACK, 4100)


def test_outdated_vote_rejected():
    ch = registered_chain([C.WHITE])
    a = ch.assignment(0)
    # a vote mined in block N is outdated when N - stable_block >= 25
    ch.mine_until(a.stable_block + C.MAX_AGE - 2)      # next block: N - stable = 24
    m = ch.mine([ch.tx(0, "vote", *vote_args(ch, 0))])
    assert m.block.header.block_number - a.stable_block == 24
    assert codes(ch, m) == [C.OK]
    m = ch.mine([ch.tx(0, "vote", *vote_args(ch, 0))])  # 25 blocks old
    assert codes(ch, m) == [C.REJECT_OUTDATED]
    info = ch.info(0)
    assert info.last_code == C.REJECT_OUTDATED and info.vote_count == 1 and not info.is_byzantine
    out = ch.view(ch.contract.calldata("rejected_count", ch.addresses[0]))
    assert ch.contract.decode_one("rejected_count", out) == 1


def test_no_opinion_for_block_rejected():
    ch = registered_chain([C.WHITE])
    a = ch.assignment(0)
    other = a.stable_block + 1                           # a real block, but no assignment for it
    m = ch.mine([ch.tx(0, "vote", C.WHITE, 5000, other, ch.block_hash(other)),
                 ch.tx(1, "vote", C.WHITE, 5000, a.stable_block, a.stable_hash)])  # robot 1 never registered
    assert codes(ch, m) == [C.REJECT_NO_OPINION, C.REJECT_NO_OPINION]
    # a future block number cannot have an assignment either
    m = ch.mine([ch.tx(0, "vote", C.WHITE, 5000, 10**9, b"\x00" * 32)])
    assert codes(ch, m) == [C.REJECT_NO_OPINION]
    assert not ch.info(0).is_byzantine


def test_wrong_block_hash_rejected_other_fork():
    # two chains from the same genesis, blocks with different timestamps -> different hashes
    a_chain = registered_chain([C.WHITE], pre_blocks=10, block_period=1)
    b_chain = registered_chain([C.WHITE], pre_blocks=10, block_period=2)
    assert a_chain.block_hash(0) == b_chain.block_hash(0)
    a, b = a_chain.assignment(0), b_chain.assignment(0)
    assert a.stable_block == b.stable_block and a.stable_hash != b.stable_hash
    # the robot's vote built from chain A's view lands on chain B: other fork
    m = b_chain.mine([b_chain.tx(0, "vote", C.WHITE, 5000, a.stable_block, a.stable_hash)])
    assert codes(b_chain, m) == [C.REJECT_HASH_MISMATCH]
    m = b_chain.mine([b_chain.tx(0, "vote", C.WHITE, 5000, b.stable_block, b"\x42" * 32)])
    assert codes(b_chain, m) == [C.REJECT_HASH_MISMATCH]
    info = b_chain.info(0)
    assert not info.is_byzantine and info.vote_count == 0
    m = b_chain.mine([b_chain.tx(0, "vote", C.WHITE, 5000, b.stable_block, b.stable_hash)])
    assert codes(b_chain, m) == [C.OK]


def test_contingent_of_50_per_stable_block():
    ch = registered_chain([C.WHITE, C.BLACK])
    args = vote_args(ch, 0)
    m = ch.mine([ch.tx(0, "vote", *args) for _ in range(C.CONTINGENT + 1)])
    got = codes(ch, m)
    assert got[:C.CONTINGENT] == [C.OK] * C.CONTINGENT
    assert got[C.CONTINGENT] == C.REJECT_CONTINGENT
    m = ch.mine([ch.tx(0, "vote", *args)])               # still exhausted in a later block
    assert codes(ch, m) == [C.REJECT_CONTINGENT]
    assert ch.info(0).vote_count == C.CONTINGENT and not ch.info(0).is_byzantine
    # a new assignment refers to a new stable block: a fresh contingent
    m = ch.mine([ch.tx(0, "apply_rule", C.RULE_DMVD, 5000)])
    new = vote_args(ch, 0)
    assert new[2] != args[2]
    m = ch.mine([ch.tx(0, "vote", *new)])
    assert codes(ch, m) == [C.OK]


def test_wrong_colour_flags_byzantine_and_is_ignored():
    ch = registered_chain([C.WHITE, C.BLACK])
    m = ch.mine([ch.tx(0, "vote", *vote_args(ch, 0, colour=C.BLACK, quality=10_000))])
    assert codes(ch, m) == [C.REJECT_WRONG_COLOUR]
    info = ch.info(0)
    assert info.is_byzantine and info.vote_count == 0 and info.last_code == C.REJECT_WRONG_COLOUR
    assert ch.contract.decode_is_byzantine(ch.view(ch.contract.is_byzantine_calldata(ch.addresses[0])))
    # from then on every vote is ignored, even a correct one
    m = ch.mine([ch.tx(0, "vote", *vote_args(ch, 0)), ch.tx(1, "vote", *vote_args(ch, 1))])
    assert codes(ch, m) == [C.REJECT_BYZANTINE, C.OK]
    assert ch.info(0).vote_count == 0 and ch.counts() == (0, 1)
    n = m.block.header.block_number
    assert ch.contract.decode_one("votes_in_block", ch.view(ch.contract.calldata("votes_in_block", n))) == 1
    assert not ch.info(1).is_byzantine


def test_bad_input_rejected_without_flag():
    ch = registered_chain([C.WHITE])
    m = ch.mine([ch.tx(0, "vote", *vote_args(ch, 0, colour=3)),
                 ch.tx(0, "vote", *vote_args(ch, 0, quality=C.QUALITY_SCALE + 1)),
                 ch.tx(0, "apply_rule", 9, 5000),
                 ch.tx(1, "apply_rule", C.RULE_DMMD, 5000)])
    got = codes(ch, m)
    assert got[:2] == [C.REJECT_BAD_INPUT, C.REJECT_BAD_INPUT]
    assert got[2:] == [C.NO_COLOUR, C.NO_COLOUR]          # apply_rule returns the colour, 0 = rejected
    assert [e.args["code"] for e in ch.contract.decode_logs(m.receipts[2].logs)] == [C.REJECT_BAD_RULE]
    assert [e.args["code"] for e in ch.contract.decode_logs(m.receipts[3].logs)] == [C.REJECT_NOT_REGISTERED]
    assert not ch.info(0).is_byzantine and ch.assignment(0).opinion == C.WHITE
    assert not any(c.is_error for c in m.computations)   # nothing reverts


# ---------------------------------------------------------------- decision rules
def prepared(colours, votes):
    """Robots registered with ``colours``; ``votes`` = [(robot, quality)] all mined in one block S
    (each robot votes its assigned colour). Returns (chain, S, [(colour, quality)] in mining order);
    the head is left at S+5 so that the next block (and a view call) has stable block S."""
    ch = registered_chain(colours)
    m = ch.mine([ch.tx(i, "vote", *vote_args(ch, i, quality=q)) for i, q in votes])
    assert codes(ch, m) == [C.OK] * len(votes)
    s = m.block.header.block_number
    ch.mine_until(s + C.BLOCK_DELAY - 1)
    return ch, s, [(colours[i], q) for i, q in votes]


def mirror(ch, s, votes, i, rule, quality):
    return strobel_rule(rule, ch.assignment(i).opinion, quality, votes, ch.block_hash(s), ch.addresses[i])


def test_no_votes_in_stable_block_keeps_own():
    ch = registered_chain([C.WHITE, C.BLACK])
    for rule in (C.RULE_DMVD, C.RULE_DC, C.RULE_DMMD):
        assert ch.ask(0, rule, 5000) == C.WHITE and ch.ask(1, rule, 0) == C.BLACK
    assert ch.ask(0, 7, 5000) == C.NO_COLOUR              # unknown rule
    assert ch.ask(0, C.RULE_DC, C.QUALITY_SCALE + 1) == C.NO_COLOUR    # quality out of range
    assert ch.ask(2, C.RULE_DMMD, 5000) == C.NO_COLOUR    # robot 2 never registered


def test_unanimous_stable_block():
    # robots 1..4 black with quality 0.9, robot 0 white; all votes in block S are black
    colours = [C.WHITE, C.BLACK, C.BLACK, C.BLACK, C.BLACK]
    ch, s, votes = prepared(colours, [(1, 9000), (2, 9000), (3, 9000), (4, 9000)])
    assert ch.ask(0, C.RULE_DMVD, 5000) == C.BLACK
    assert ch.ask(0, C.RULE_DMMD, 5000) == C.BLACK       # 2 black samples beat own white
    assert ch.ask(0, C.RULE_DC, 8999) == C.BLACK         # current quality 0.8999 < 0.9
    assert ch.ask(0, C.RULE_DC, 9000) == C.WHITE         # equal quality: keeps own (white)


def test_dc_compares_current_quality_not_last_vote():
    # robot 0's last accepted vote (an earlier block) carried 0.95; the stable block S holds
    # only black votes of quality 0.9, so both draws give a black 0.9 vote
    colours = [C.WHITE, C.BLACK, C.BLACK]
    ch = registered_chain(colours)
    assert codes(ch, ch.mine([ch.tx(0, "vote", *vote_args(ch, 0, quality=9500))])) == [C.OK]
    m = ch.mine([ch.tx(1, "vote", *vote_args(ch, 1, quality=9000)),
                 ch.tx(2, "vote", *vote_args(ch, 2, quality=9000))])
    s = m.block.header.block_number
    ch.mine_until(s + C.BLOCK_DELAY - 1)
    assert ch.info(0).quality == 9500
    assert ch.ask(0, C.RULE_DC, 8999) == C.BLACK         # 0.9 beats the current 0.8999
    assert ch.ask(0, C.RULE_DC, 9000) == C.WHITE         # strictly greater needed
    m = ch.mine([ch.tx(0, "apply_rule", C.RULE_DC, 8999)])
    assert m.block.header.block_number == s + C.BLOCK_DELAY
    assert codes(ch, m) == [C.BLACK] and ch.assignment(0).opinion == C.BLACK


def test_rules_match_reference_over_mixed_votes():
    colours = [C.WHITE, C.BLACK, C.WHITE, C.BLACK, C.WHITE, C.BLACK, C.WHITE, C.BLACK]
    qs = [1000, 8000, 3000, 6000, 5000, 4000, 7000, 2000]
    now = [4500, 0, 9999, 6000, 10_000, 2500, 7001, 3000]     # each robot's current quality
    ch, s, votes = prepared(colours, list(enumerate(qs)))
    seen = set()
    for i in range(len(colours)):
        i1, i2, pick = strobel_draw(ch.block_hash(s), ch.addresses[i], len(votes))
        seen.add((votes[i1][0], votes[i2][0]))
        for rule in (C.RULE_DMVD, C.RULE_DC, C.RULE_DMMD):
            assert ch.ask(i, rule, now[i]) == mirror(ch, s, votes, i, rule, now[i]), (i, rule)
            assert ch.contract.decode_ask_for(
                ch.view(ch.contract.ask_for_calldata(ch.addresses[i], rule, now[i]))) == ch.ask(i, rule, now[i])
    assert len(seen) > 1                                  # the draw does vary between robots
    # the transactions mined in the next block (stable block S) assign what the views said
    preview = [ch.ask(i, C.RULE_DC, now[i]) for i in range(len(colours))]
    m = ch.mine([ch.tx(i, "apply_rule", C.RULE_DC, now[i]) for i in range(len(colours))])
    assert m.block.header.block_number == s + C.BLOCK_DELAY
    assert codes(ch, m) == preview
    assert [ch.assignment(i).opinion for i in range(len(colours))] == preview


def test_dmmd_majority_of_two_samples_plus_own():
    # hand-checked against the draw: the own colour breaks a 1-1 split, two equal samples win
    colours = [C.WHITE, C.BLACK, C.WHITE, C.BLACK, C.WHITE, C.BLACK, C.WHITE, C.BLACK]
    ch, s, votes = prepared(colours, [(i, 5000) for i in range(8)])
    for i in range(8):
        i1, i2, _ = strobel_draw(ch.block_hash(s), ch.addresses[i], len(votes))
        c1, c2 = votes[i1][0], votes[i2][0]
        expected = c1 if c1 == c2 else colours[i]
        assert ch.ask(i, C.RULE_DMMD, 5000) == expected


def test_apply_rule_records_assignment_matching_ask_and_enforces_it():
    colours = [C.WHITE, C.BLACK, C.BLACK, C.BLACK, C.BLACK]
    ch, s, votes = prepared(colours, [(1, 9000), (2, 9000), (3, 9000), (4, 9000)])
    preview = ch.ask(0, C.RULE_DMVD, 5000)                # view on head S+5 runs as block S+6
    m = ch.mine([ch.tx(0, "apply_rule", C.RULE_DMVD, 5000)])    # mined in S+6
    assert m.block.header.block_number == s + C.BLOCK_DELAY
    assert codes(ch, m) == [preview] == [C.BLACK]
    ev = ch.contract.decode_logs(m.receipts[0].logs)[0]
    assert ev.name == "OpinionAssigned" and ev.args["opinion"] == C.BLACK and ev.args["stable_block"] == s
    a = ch.assignment(0)
    assert (a.opinion, a.stable_block, a.stable_hash) == (C.BLACK, s, ch.block_hash(s))
    assert ch.contract.decode_one("assigned", ch.view(ch.contract.calldata("assigned", ch.addresses[0], s))) == C.BLACK
    # the robot must now vote black; voting its old white exposes it
    m = ch.mine([ch.tx(0, "vote", *vote_args(ch, 0, colour=C.BLACK))])
    assert codes(ch, m) == [C.OK]
    m = ch.mine([ch.tx(0, "vote", *vote_args(ch, 0, colour=C.WHITE))])
    assert codes(ch, m) == [C.REJECT_WRONG_COLOUR]
    assert ch.info(0).is_byzantine

"""Decision contract, mode native, on a real py-evm LondonVM chain."""
from eth_utils import to_checksum_address

from contract_chain_fixture import ContractChain
from poi_chain.contract import constants as C
from poi_chain.contract.client import native_pick, native_rule

RULES = (C.RULE_DMVD, C.RULE_DC, C.RULE_DMMD)


def codes(ch, mined):
    return [ch.contract.decode_code(o) for o in mined.outputs()]


def swarm(opinions, n_extra=1):
    """Chain where robot i published opinions[i] = (colour, quality), in index order."""
    ch = ContractChain("native", n_robots=len(opinions) + n_extra)
    m = ch.mine([ch.tx(i, "publish", c, q) for i, (c, q) in enumerate(opinions)])
    assert codes(ch, m) == [C.OK] * len(opinions)
    return ch


def reference(ch, opinions, i, rule):
    idx = i if i < len(opinions) else None
    return native_rule(rule, idx, opinions, ch.head.hash, ch.addresses[i])


def test_publish_and_counts():
    ch = ContractChain("native", n_robots=4)
    m = ch.mine([ch.tx(0, "publish", C.WHITE, 6000), ch.tx(1, "publish", C.BLACK, 7000),
                 ch.tx(2, "publish", C.BLACK, 1234)])
    assert codes(ch, m) == [C.OK] * 3
    ev = ch.contract.decode_logs(m.receipts[1].logs)
    assert ev[0].name == "Published"
    assert ev[0].args == {"robot": to_checksum_address(ch.addresses[1]), "code": C.OK,
                          "opinion": C.BLACK, "quality": 7000}
    assert ch.counts() == (1, 2)
    assert ch.contract.decode_one("white_count", ch.view(ch.contract.calldata("white_count"))) == 1
    assert ch.contract.decode_one("black_count", ch.view(ch.contract.calldata("black_count"))) == 2
    info = ch.info(2)
    assert tuple(info) == (C.BLACK, 1234, False, 1, C.OK)
    n = m.block.header.block_number
    assert ch.contract.decode_one("published_at", ch.view(ch.contract.calldata("published_at", ch.addresses[2]))) == n
    # republish: counters follow the current opinion, the robot is listed once
    m = ch.mine([ch.tx(2, "publish", C.WHITE, 9000), ch.tx(0, "publish", C.WHITE, 6500)])
    assert codes(ch, m) == [C.OK, C.OK]
    assert ch.counts() == (2, 1)
    assert ch.contract.decode_one("robot_count", ch.view(ch.contract.calldata("robot_count"))) == 3
    assert tuple(ch.info(2)) == (C.WHITE, 9000, False, 2, C.OK)
    assert ch.contract.decode_one("robots", ch.view(ch.contract.calldata("robots", 2))) == \
        to_checksum_address(ch.addresses[2])


def test_bad_input_does_not_revert():
    ch = swarm([(C.WHITE, 5000)])
    m = ch.mine([ch.tx(0, "publish", 0, 5000), ch.tx(0, "publish", C.BLACK, C.QUALITY_SCALE + 1),
                 ch.tx(1, "publish", 7, 1)])
    assert codes(ch, m) == [C.REJECT_BAD_INPUT] * 3
    assert not any(c.is_error for c in m.computations)
    assert ch.counts() == (1, 0)
    info = ch.info(0)
    assert (info.opinion, info.quality, info.vote_count, info.last_code) == (C.WHITE, 5000, 1, C.REJECT_BAD_INPUT)
    assert ch.contract.decode_one("robot_count", ch.view(ch.contract.calldata("robot_count"))) == 1


def test_dmmd_majority_of_all_current_opinions():
    opinions = [(C.WHITE, 1000), (C.WHITE, 1000), (C.WHITE, 1000), (C.BLACK, 9000), (C.BLACK, 9000)]
    ch = swarm(opinions)
    for i in range(len(opinions) + 1):                   # robot 5 never published
        assert ch.ask(i, C.RULE_DMMD) == C.WHITE
    ch.mine([ch.tx(0, "publish", C.BLACK, 1000)])    # 2 white, 3 black
    assert ch.ask(1, C.RULE_DMMD) == C.BLACK


def test_dmmd_tie_keeps_own():
    ch = swarm([(C.WHITE, 5000), (C.WHITE, 5000), (C.BLACK, 5000), (C.BLACK, 5000)])
    assert [ch.ask(i, C.RULE_DMMD) for i in range(4)] == [C.WHITE, C.WHITE, C.BLACK, C.BLACK]
    assert ch.ask(4, C.RULE_DMMD) == C.NO_COLOUR         # unpublished robot: own is none


def test_dmvd_and_dc_with_one_other_robot():
    ch = swarm([(C.WHITE, 4000), (C.BLACK, 8000)])
    assert ch.ask(0, C.RULE_DMVD) == C.BLACK and ch.ask(1, C.RULE_DMVD) == C.WHITE   # never itself
    assert ch.ask(0, C.RULE_DC) == C.BLACK                # 0.8 beats 0.4
    assert ch.ask(1, C.RULE_DC) == C.BLACK                # 0.4 does not beat 0.8
    ch.mine([ch.tx(1, "publish", C.BLACK, 4000)])         # equal quality: keep own
    assert ch.ask(0, C.RULE_DC) == C.WHITE and ch.ask(1, C.RULE_DC) == C.BLACK


def test_alone_keeps_own():
    ch = swarm([(C.BLACK, 3000)])
    assert [ch.ask(0, r) for r in RULES] == [C.BLACK] * 3
    assert ch.ask(0, 9) == C.NO_COLOUR
    ch2 = ContractChain("native", n_robots=1)
    ch2.mine()
    assert [ch2.ask(0, r) for r in RULES] == [C.NO_COLOUR] * 3


def test_pseudo_random_other_matches_reference():
    opinions = [(C.WHITE if i % 3 else C.BLACK, 1000 * (i + 1)) for i in range(9)]
    ch = swarm(opinions)
    picks = set()
    for _ in range(3):                                    # different heads -> different draws
        for i in range(len(opinions) + 1):
            idx = i if i < len(opinions) else None
            j = native_pick(ch.head.hash, ch.addresses[i], len(opinions), idx)
            assert j != idx
            picks.add(j)
            for rule in RULES:
                assert ch.ask(i, rule) == reference(ch, opinions, i, rule), (i, rule)
        ch.mine()
    assert len(picks) > 3


def test_view_and_transaction_see_the_same_draw():
    # a view on top of head H runs as block H+1 with blockhash(H): the same as a tx mined in H+1
    opinions = [(C.WHITE, 1000), (C.BLACK, 2000), (C.WHITE, 3000), (C.BLACK, 4000)]
    ch = swarm(opinions)
    preview = [ch.ask(i, C.RULE_DMVD) for i in range(4)]
    # ask_for as a transaction's call data: executes inside block H+1
    raws = []
    for i in range(4):
        addr = ch.addresses[i]
        raws.append(ch.contract.signed_tx(ch.contract.ask_for_calldata(addr, C.RULE_DMVD),
                                          nonce=ch.nonces[addr], chain_id=4242, private_key=ch.keys[i].to_bytes(),
                                          gas=100_000, max_fee_per_gas=50 * 10**9))
        ch.nonces[addr] += 1
    m = ch.mine(raws)
    assert [ch.contract.decode_ask_for(o) for o in m.outputs()] == preview

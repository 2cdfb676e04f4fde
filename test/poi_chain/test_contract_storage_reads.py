"""A robot reads its assignment and the registered count from the contract's storage instead
of executing the getters; both must give what the getters return, at every state.

The slots come from the compiler's storage layout (shipped in the artifact); a wrong slot,
key order or bit split reads zeros or another robot's word, and these comparisons fail.
"""
from __future__ import annotations

import pytest

from contract_chain_fixture import ContractChain
from poi_chain.contract import constants as C
from poi_chain.genesis import DECISION_CONTRACT_ADDRESS


def _reader(ch: ContractChain):
    state = ch.chain.get_vm().state  # the head's state

    def read(slot: int) -> int:
        return state.get_storage(DECISION_CONTRACT_ADDRESS, slot)
    return read


def _assert_reads_match_getters(ch: ContractChain) -> None:
    read = _reader(ch)
    for i, addr in enumerate(ch.addresses):
        by_getter = ch.contract.decode_assignment(ch.view(ch.contract.assignment_calldata(addr)))
        assert ch.contract.assignment_from_storage(read, addr) == by_getter, f"robot {i}"
    count = ch.contract.decode_one("robot_count", ch.view(ch.contract.calldata("robot_count")))
    assert ch.contract.robot_count_from_storage(read) == count


def test_storage_reads_equal_the_getters_through_registration_rules_and_votes():
    ch = ContractChain("strobel", n_robots=6)
    _assert_reads_match_getters(ch)  # nothing registered: zeros both ways
    colours = [C.WHITE, C.BLACK, C.WHITE, C.BLACK, C.BLACK]
    ch.mine([ch.tx(i, "register", c) for i, c in enumerate(colours)])  # robot 5 stays unregistered
    _assert_reads_match_getters(ch)
    seen = set()
    for step in range(14):
        txs = []
        for i in range(len(colours)):
            a = ch.contract.decode_assignment(ch.view(ch.contract.assignment_calldata(ch.addresses[i])))
            if step % 4 == 3:
                txs.append(ch.tx(i, "apply_rule", (C.RULE_DMVD, C.RULE_DC)[i % 2], 1000 * (i + 3)))
            else:
                txs.append(ch.tx(i, "vote", a.opinion, 1000 * (i + 3), a.stable_block, a.stable_hash))
        ch.mine(txs)
        _assert_reads_match_getters(ch)
        read = _reader(ch)
        seen.update(ch.contract.assignment_from_storage(read, a).stable_block for a in ch.addresses[:5])
    assert len(seen) >= 3, "rule calls moved the stable blocks: the comparison covered changing words"


def test_the_key_order_of_a_hashmap_slot_matters():
    """Vyper hashes slot ++ key (Solidity hashes key ++ slot): the other order reads an empty word."""
    from eth_utils import keccak

    ch = ContractChain("strobel", n_robots=2)
    ch.mine([ch.tx(0, "register", C.BLACK)])
    read = _reader(ch)
    robot = ch.addresses[0]
    assert ch.contract.assignment_from_storage(read, robot).opinion == C.BLACK
    base = ch.artifact.storage_slots["last_assignment"]
    solidity_order = int.from_bytes(keccak(robot.rjust(32, b"\0") + base.to_bytes(32, "big")), "big")
    assert read(solidity_order) == 0
    assert read(ch.contract.storage_slot("last_assignment", robot)) & 0xFF == C.BLACK


def test_unknown_storage_variable_is_named():
    ch = ContractChain("strobel", n_robots=1)
    with pytest.raises(KeyError, match="no storage variable 'nope'"):
        ch.contract.storage_slot("nope")


def test_the_artifact_carries_the_compilers_layout():
    ch = ContractChain("strobel", n_robots=1)
    slots = ch.artifact.storage_slots
    assert {"last_assignment", "last_assignment_hash", "robot_count"} <= set(slots)
    assert len(set(slots.values())) == len(slots), "one slot per variable"

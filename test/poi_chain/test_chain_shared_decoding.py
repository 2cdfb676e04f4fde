"""Robots in one process share decodings of the same bytes (poi_chain.chain.decode's memo tables):
what one robot refuses by its own limits or rules stays refused, whatever another took."""
import pytest

from poi_chain import errors as E
from poi_chain.chain import block_hash_of, decode as decoding, decode_block
from poi_chain.genesis import DECISION_CONTRACT_ADDRESS
from poi_chain.testing import COUNTER_RUNTIME, make_swarm, sign_tx


def _vote(s, i=0, nonce=0, chain_id=None):
    kw = {} if chain_id is None else {"chain_id": chain_id}
    return sign_tx(s.keys[i], nonce=nonce, to=DECISION_CONTRACT_ADDRESS, data=(5).to_bytes(32, "big"),
                   gas=100_000, **kw)


def test_a_transaction_another_robot_decoded_is_still_held_to_my_size_limit_and_chain_id():
    s = make_swarm("poi", 2, seed="shared-tx", contract_code=COUNTER_RUNTIME)
    big, small = s.chains[0], make_swarm("poi", 1, seed="shared-tx", contract_code=COUNTER_RUNTIME,
                                         chain_params={"max_tx_bytes": 60}).chains[0]
    raw = _vote(s)
    assert big.add_transaction(raw)
    hits = decoding._decode_tx.cache_info().hits
    assert s.chains[1].decode_transaction(raw) is big.decode_transaction(raw)  # one decoding, shared
    assert decoding._decode_tx.cache_info().hits == hits + 2
    with pytest.raises(E.TransactionTooLarge):
        small.add_transaction(raw)
    other = make_swarm("poi", 1, seed="shared-tx-other", chain_id=s.chains[0].chain_id + 1,
                       contract_code=COUNTER_RUNTIME).chains[0]
    with pytest.raises(E.BadChainIdTx):
        other.add_transaction(raw)


def test_bytes_that_do_not_decode_are_never_remembered():
    s = make_swarm("poi", 1, seed="shared-junk", contract_code=COUNTER_RUNTIME)
    memos = (decoding._decode_tx, decoding._block_hash_of_bytes, decoding._decode_block_bytes)
    sizes = [m.cache_info().currsize for m in memos]
    junk_tx = b"\x05" + bytes(40)
    for _ in range(2):
        with pytest.raises(E.MalformedTransaction):
            s.chains[0].add_transaction(junk_tx)
    junk_block = b"\xc3\xc1\x80\x80"  # a list whose header has one field
    for _ in range(2):
        with pytest.raises(E.MalformedRLP):
            block_hash_of(junk_block)
        with pytest.raises(E.MalformedRLP):
            decode_block(junk_block)
    assert [m.cache_info().currsize for m in memos] == sizes


def test_a_block_another_robot_decoded_is_still_held_to_my_size_limit():
    s = make_swarm("poi", 2, seed="shared-block", contract_code=COUNTER_RUNTIME)
    s.chains[0].add_transaction(_vote(s))
    raw, t = None, 0
    while raw is None:
        t += 1
        raw = s.chains[0].mine(t)
    assert decode_block(raw).hash == block_hash_of(raw) == s.chains[0].head_hash
    with pytest.raises(E.BlockTooLarge):
        decode_block(raw, max_bytes=len(raw) - 1)
    assert s.chains[1].import_block(raw, t).block_hash == s.chains[0].head_hash

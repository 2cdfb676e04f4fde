"""eth_getBlockByNumber serves the served head's ancestry even where the chain's number index
lacks an entry (a followed robot's head moved; the clean-clone runs of 0a1a307 and eaccb3b saw
``eth_getBlockByNumber(0x6): internal error`` there)."""
from eth.db.schema import SchemaV1

from experiment_manager.rpc.handlers import ChainMethods
from poi_chain.testing import forge_pow_block, import_all, make_swarm


def test_a_missing_number_entry_is_served_from_the_heads_ancestry():
    swarm = make_swarm("pow", 2, seed="rpc-numbers", engine_params={"difficulty": 2})
    chain = swarm.chains[0]
    raws, parent = [], chain.head
    for _ in range(4):
        raw = forge_pow_block(chain, parent, coinbase=swarm.addresses[1], difficulty=2)
        assert import_all(chain, [raw], now_s=parent.timestamp + 1) == 1
        parent = chain.head
        raws.append(raw)
    assert chain.height == 4
    want = [chain.canonical_hash(n) for n in range(5)]
    chain._db.delete(SchemaV1.make_block_number_to_hash_lookup_key(2))  # the gap a head move left
    assert chain.canonical_hash(2) is None
    get = ChainMethods(chain, "test").table()["eth_getBlockByNumber"]
    got = [get(hex(n), False) for n in range(5)]
    assert [bytes.fromhex(b["hash"][2:]) for b in got] == want
    assert all(got[n]["parentHash"] == got[n - 1]["hash"] for n in range(1, 5))

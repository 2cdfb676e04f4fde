"""Issue 9, what holds: a block sealed by a real miner of one engine is refused by the others,
and a PoW or PoA block re-stamped with the PoI difficulty still fails PoI's identity check.

Swarms of one seed share one genesis (the engine is not part of it), so every block's parent
is known to the receiver: the receiving engine's own rule rejects it, not an unknown parent.
"""
import pytest

from chain_assertions import rejects
from poi_chain.engines.poi import poi_difficulty
from poi_chain.testing import forge_poa_block, forge_pow_block, make_swarm

SEED = "cross-engine"
POW = {"difficulty": 16}


def swarm(engine):
    return make_swarm(engine, 3, seed=SEED, engine_params=POW if engine == "pow" else None)


def mined_block(engine):
    """The first block robot 0 of an ``engine`` swarm seals, and when."""
    chain = swarm(engine).chains[0]
    for t in range(1, 200):
        raw = chain.mine(t, budget=10**6) if engine == "pow" else chain.mine(t)
        if raw is not None:
            return raw, t
    raise AssertionError(f"{engine} robot sealed nothing")


@pytest.mark.security(finding="identity", attack="block a real miner of another engine sealed",
                      engine="{receiver}", outcome="rejected: rule `{rule}`")
@pytest.mark.parametrize("miner, receiver, rule", [
    ("pow", "poi", "wrong_difficulty"),
    ("poa", "poi", "wrong_difficulty"),
    ("poi", "pow", "bad_extra_data"),
    ("poa", "pow", "bad_extra_data"),
    ("poi", "poa", "bad_extra_data"),
    ("pow", "poa", "bad_extra_data"),
])
def test_block_of_another_engine_is_rejected(miner, receiver, rule):
    raw, t = mined_block(miner)
    x = swarm(receiver).chains[2]
    assert x.genesis_hash == swarm(miner).chains[0].genesis_hash
    head = x.head_hash
    rejects(x, raw, t, rule)
    assert x.head_hash == head and x.height == 0


@pytest.mark.security(finding="identity", attack="PoW or PoA block re-stamped with the PoI difficulty",
                      engine="poi", outcome="rejected: rule `bad_extra_data` (PoW), `no_certificate` (PoA)")
def test_foreign_block_with_poi_difficulty_still_fails_identity():
    s = swarm("poi")
    x = s.chains[2]
    ts = 10
    difficulty = poi_difficulty(ts, x.head.timestamp)
    # PoW needs no key: right difficulty, but no room for a certificate and a seal
    pow_block = forge_pow_block(x, x.head, coinbase=s.addresses[1], difficulty=difficulty,
                                timestamp=ts, solve=False)
    rejects(x, pow_block, ts, "bad_extra_data")
    # a PoA signer of this genesis is the same robot with the same key, sealing properly,
    # but a PoA block carries no certificate
    poa_block = forge_poa_block(x, x.head, key=s.keys[1], timestamp=ts, difficulty=difficulty)
    rejects(x, poa_block, ts, "no_certificate")
    assert x.height == 0

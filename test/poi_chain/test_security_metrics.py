"""Issue 9, finding 8: ``rejected_blocks`` counts validation failures only.

An honest swarm over a lossy line of radios defers many blocks (their parent has not arrived
yet) and rejects none; a real rejection shows up in ``rejected_blocks``, not among deferrals.
"""
import pytest

from gossip_radio import line, run
from poi_chain.chain import ChainStatus
from poi_chain.testing import forge_poi_block, key_from_seed


@pytest.mark.parametrize("engine", ["poi", "poa", "pow"])
@pytest.mark.security(
    finding="8",
    attack="none: honest lossy swarm (the baseline an attack must stand out from)",
    outcome="`rejected_blocks` = 0; deferrals counted apart in `deferred_blocks`",
)
def test_honest_swarm_rejects_nothing(engine):
    s, gs, _radio = run(engine, 5, line(5), 0.2, 60, seed=3, tx_every=4)
    statuses = [g.chain.status() for g in gs]
    assert len({g.chain.head_hash for g in gs}) == 1 and statuses[0].height >= 3
    assert [st.rejected_blocks for st in statuses] == [0] * 5, [st.rejected_by_rule for st in statuses]
    assert all(st.equivocations == 0 for st in statuses)
    # the scenario does exercise deferrals: blocks arrive before their parents
    assert sum(st.deferred_blocks for st in statuses) > 0
    assert {r for st in statuses for r in st.deferred_by_rule} <= {"unknown_parent", "future_timestamp"}


@pytest.mark.security(
    finding="8",
    attack="one forged block among honest deferrals",
    engine="poi",
    outcome="counted in `rejected_blocks` (+1), not in `deferred_blocks`",
)
def test_a_real_rejection_is_counted_apart_from_deferrals():
    s, gs, _radio = run("poi", 3, line(3), 0.2, 40, seed=4)
    x = gs[0].chain
    before = x.status()
    outsider = key_from_seed("metrics", "outsider")
    raw = forge_poi_block(x, x.head, key=outsider, certificate=s.certificates[s.addresses[1]],
                          timestamp=x.head.timestamp + 20)
    gs[0].on_packet(3, raw, x.head.timestamp + 20, sender=7)
    after = x.status()
    assert after.rejected_blocks == before.rejected_blocks + 1 == 1
    assert after.deferred_blocks == before.deferred_blocks


def test_status_fields():
    st = ChainStatus(height=0, head_hash="0x", forks_seen=0, reorgs=0, orphaned_blocks=0,
                     rejected_by_rule={"bad_seal": 2, "equivocation": 1}, mempool_size=0,
                     blocks_sealed_by_me=0, seal_cpu_s=0.0, verify_cpu_s=0.0,
                     deferred_by_rule={"unknown_parent": 5})
    assert st.rejected_blocks == 3 and st.deferred_blocks == 5

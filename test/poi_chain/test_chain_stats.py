"""``RobotChain.status()`` reports every counter of ``chain.stats`` (ChainStats), each under its
own name: a counter added to ChainStats but left out of the status, or wired to another field,
fails here."""
import dataclasses

from poi_chain.chain import ChainStats, ChainStatus
from poi_chain.testing import make_swarm

#: kept in ChainStats for callers that want the errors themselves; ChainStatus has the counts
NOT_IN_STATUS = {"lost_transactions"}


def test_status_reports_every_chain_counter_under_its_own_name():
    chain = make_swarm("poa", 1, seed="stats").chains[0]
    status_fields = {f.name for f in dataclasses.fields(ChainStatus)}
    counters = [f for f in dataclasses.fields(ChainStats) if f.name not in NOT_IN_STATUS]
    assert {f.name for f in counters} <= status_fields
    for i, f in enumerate(counters, start=1):  # a distinct value per counter
        value = getattr(chain.stats, f.name)
        if isinstance(value, dict):
            value[f"rule_{i}"] = i
        else:
            setattr(chain.stats, f.name, type(value)(i))
    status = chain.status()
    for i, f in enumerate(counters, start=1):
        got = getattr(status, f.name)
        assert got == ({f"rule_{i}": i} if isinstance(got, dict) else i), f.name


def test_counting_a_lost_transaction_keeps_its_error_and_its_rule():
    from poi_chain.errors import MempoolFull, StaleNonce

    stats = ChainStats()
    errors = [StaleNonce("superseded", tx_hash=b"\x01" * 32), MempoolFull("evicted", tx_hash=b"\x02" * 32),
              StaleNonce("superseded", tx_hash=b"\x03" * 32)]
    for exc in errors:
        stats.count_lost(exc)
    assert stats.txs_lost_by_rule == {"stale_nonce": 2, "mempool_full": 1}
    assert list(stats.lost_transactions) == errors

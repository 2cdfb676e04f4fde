"""Issue 9, finding 9: after a re-org nothing leaves the mempool silently.

Real re-orgs between PoI robots: a transaction of an orphaned block that cannot go back to
the pool (pool full, nonce taken on the new chain), one it pushes out, and a pooled one the
new head supersedes are each reported as a typed error in the import's result and counted
by rule in ``ChainStatus.txs_lost_by_rule``.  An honest re-org loses nothing.
"""
import pytest
import rlp
from eth.vm.forks.london.blocks import LondonBlock

from poi_chain import errors as E
from poi_chain.chain import RobotChain
from poi_chain.engines import make_engine
from poi_chain.testing import make_swarm, sign_tx

N = 4


def txs_of(raw):
    return rlp.decode(raw, sedes=LondonBlock).transactions


def mine_until(chain, t):
    raw = None
    while raw is None:
        t += 1
        raw = chain.mine(t)
    return raw, t


def competing_longer_chain(s, t0):
    """b seals an empty block 1 (later than a's), c extends it: a longer chain without a's
    transactions.  Returns (b1, c2, t)."""
    b, c = s.chains[1], s.chains[2]
    b1 = b.mine(t0)
    c.import_block(b1, t0)
    c2, t = mine_until(c, t0)
    return b1, c2, t


def pay(key, nonce, value, to):
    return sign_tx(key, nonce=nonce, to=to, value=value)


def sorted_senders(s):
    """Indices of robots 0..N-1 by address (the pool orders by sender)."""
    return sorted(range(N), key=lambda i: s.addresses[i])


def observer(s, **chain_kw):
    eng = make_engine("poi", key=s.keys[3], certificate=s.certificates[s.addresses[3]])
    return RobotChain(s.genesis, eng, **chain_kw)


@pytest.mark.security(
    finding="9",
    attack="re-org orphans transactions (pool full, nonce taken, superseded)",
    engine="poi",
    outcome="each loss reported typed (`mempool_full`, `stale_nonce`) and counted in `txs_lost_by_rule`",
)
def test_orphaned_tx_refused_by_a_full_pool_is_reported_and_counted():
    s = make_swarm("poi", N, seed="requeue-full")
    a = s.chains[0]
    lo, hi = sorted_senders(s)[0], sorted_senders(s)[-1]
    x = observer(s, mempool_max=1)
    orphan_tx = pay(s.keys[hi], 0, 7, s.addresses[0])     # sorts after everything
    a.add_transaction(orphan_tx)
    a1 = a.mine(10)
    assert len(txs_of(a1)) == 1
    x.import_block(a1, 10)
    waiting = x.add_transaction(pay(s.keys[lo], 0, 1, s.addresses[0]))   # pool now full
    b1, c2, t = competing_longer_chain(s, 11)
    x.import_block(b1, t)
    res = x.import_block(c2, t)
    assert res.reorg and res.old_canonical == (a.head_hash,)
    orphan_hash = txs_of(a1)[0].hash
    assert not x.has_transaction(orphan_hash) and x.has_transaction(waiting)
    assert [type(e) for e in res.lost_transactions] == [E.MempoolFull]
    lost = res.lost_transactions[0]
    assert lost.tx_hash == "0x" + orphan_hash.hex() and "orphaned" in lost.detail
    st = x.status()
    assert st.txs_lost_by_rule == {"mempool_full": 1}
    assert list(x.stats.lost_transactions) == [lost]


@pytest.mark.security(
    finding="9",
    attack="re-org orphans transactions (pool full, nonce taken, superseded)",
    engine="poi",
    outcome="each loss reported typed (`mempool_full`, `stale_nonce`) and counted in `txs_lost_by_rule`",
)
def test_requeued_tx_evicting_a_pooled_one_is_counted():
    s = make_swarm("poi", N, seed="requeue-evict")
    a = s.chains[0]
    lo, hi = sorted_senders(s)[0], sorted_senders(s)[-1]
    x = observer(s, mempool_max=1)
    a.add_transaction(pay(s.keys[lo], 0, 7, s.addresses[0]))   # sorts first
    a1 = a.mine(10)
    x.import_block(a1, 10)
    pushed_out = x.add_transaction(pay(s.keys[hi], 0, 1, s.addresses[0]))
    b1, c2, t = competing_longer_chain(s, 11)
    x.import_block(b1, t)
    res = x.import_block(c2, t)
    assert res.reorg
    assert x.has_transaction(txs_of(a1)[0].hash) and not x.has_transaction(pushed_out)
    (lost,) = res.lost_transactions
    assert isinstance(lost, E.MempoolFull) and lost.tx_hash == "0x" + pushed_out.hex()
    assert "evicted" in lost.detail
    assert x.status().txs_lost_by_rule == {"mempool_full": 1}


@pytest.mark.security(
    finding="9",
    attack="re-org orphans transactions (pool full, nonce taken, superseded)",
    engine="poi",
    outcome="each loss reported typed (`mempool_full`, `stale_nonce`) and counted in `txs_lost_by_rule`",
)
def test_orphaned_tx_whose_nonce_the_new_chain_took_is_counted():
    s = make_swarm("poi", N, seed="requeue-nonce")
    a, b, c = s.chains[0], s.chains[1], s.chains[2]
    x = observer(s)
    sender = s.keys[3]
    first, rival = pay(sender, 0, 7, s.addresses[0]), pay(sender, 0, 8, s.addresses[1])
    a.add_transaction(first)
    a1 = a.mine(10)
    x.import_block(a1, 10)
    b.add_transaction(rival)          # the same nonce, another transaction
    b1 = b.mine(11)
    assert len(txs_of(b1)) == 1
    c.import_block(b1, 11)
    c2, t = mine_until(c, 11)
    x.import_block(b1, t)
    res = x.import_block(c2, t)
    assert res.reorg
    (lost,) = res.lost_transactions
    assert isinstance(lost, E.StaleNonce) and lost.tx_hash == "0x" + txs_of(a1)[0].hash.hex()
    assert x.status().txs_lost_by_rule == {"stale_nonce": 1}
    assert x.status().mempool_size == 0


@pytest.mark.security(
    finding="9",
    attack="re-org orphans transactions (pool full, nonce taken, superseded)",
    engine="poi",
    outcome="each loss reported typed (`mempool_full`, `stale_nonce`) and counted in `txs_lost_by_rule`",
)
def test_pooled_tx_superseded_by_the_new_head_is_counted():
    s = make_swarm("poi", N, seed="requeue-superseded")
    b = s.chains[1]
    x = observer(s)
    sender = s.keys[2]
    mine = x.add_transaction(pay(sender, 0, 7, s.addresses[0]))
    b.add_transaction(pay(sender, 0, 9, s.addresses[1]))
    b1 = b.mine(10)
    res = x.import_block(b1, 10)
    assert res.head_changed and not res.reorg
    assert not x.has_transaction(mine)
    (lost,) = res.lost_transactions
    assert isinstance(lost, E.StaleNonce) and lost.tx_hash == "0x" + mine.hex()
    assert "superseded" in lost.detail
    assert x.status().txs_lost_by_rule == {"stale_nonce": 1}


@pytest.mark.security(finding="9", attack="none: honest re-org", engine="poi", outcome="no transaction lost")
def test_honest_reorg_loses_nothing():
    s = make_swarm("poi", N, seed="requeue-honest")
    a = s.chains[0]
    x = observer(s)
    tx = pay(s.keys[3], 0, 7, s.addresses[0])
    a.add_transaction(tx)
    x.add_transaction(tx)
    a1 = a.mine(10)
    x.import_block(a1, 10)
    b1, c2, t = competing_longer_chain(s, 11)
    x.import_block(b1, t)
    res = x.import_block(c2, t)
    assert res.reorg and res.lost_transactions == ()
    assert x.has_transaction(txs_of(a1)[0].hash)
    assert x.status().txs_lost_by_rule == {}

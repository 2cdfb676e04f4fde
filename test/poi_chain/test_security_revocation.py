"""Issue 9, finding 4: a revocation takes effect from the time carried in the signed list.

Built for real with RobotChains of one PoI swarm: robot 0 seals blocks, is revoked at a time
T in the middle of the run, and the list reaches the swarm late (the others built on robot
0's block stamped after T).  A robot that got every block first and the list afterwards, and a
robot that got the list first and syncs afterwards, end on the same head as the swarm; robot
0's blocks sealed before T stay in that chain.
"""
import pytest

from poi_chain.errors import BlockRejected, RevokedSender, UnknownParent
from poi_chain.revocation import RevocationList
from poi_chain.testing import make_swarm

SEED = "revocation-epoch"
N = 5


def _swarm():
    return make_swarm("poi", N, seed=SEED, engine_params={"n": N})


def deliver(chain, raws, now_s) -> None:
    """Import in the given order, retrying blocks whose parent arrives later; rejections are
    the chain's business (it counts them)."""
    pending = list(raws)
    progress = True
    while pending and progress:
        progress, rest = False, []
        for raw in pending:
            try:
                chain.import_block(raw, now_s)
                progress = True
            except UnknownParent:
                rest.append(raw)
            except BlockRejected:
                progress = True
        pending = rest


def run_swarm(chains, t_from, t_to, log, lists_at=None):
    """Every robot mines each second and every block reaches every robot at once."""
    for t in range(t_from, t_to):
        for data, when in (lists_at or {}).items():
            if when == t:
                for c in chains:
                    c.apply_revocation_list(data)
        for i, c in enumerate(chains):
            raw = c.mine(t)
            if raw is None:
                continue
            log.append(raw)
            for j, other in enumerate(chains):
                if j != i:
                    deliver(other, [raw], t)


def author_of(chain, block_hash):
    return chain.get_header(block_hash).coinbase


def canonical(chain):
    return [chain.canonical_hash(n) for n in range(1, chain.height + 1)]


@pytest.mark.security(
    finding="4",
    attack="revocation list arrives after the blocks (late list vs list first)",
    engine="poi",
    outcome="same head either way; blocks stamped before the list's time kept, from it rule `revoked_certificate`",
)
def test_late_sync_and_early_list_reach_the_same_head():
    swarm = _swarm()
    revoked = swarm.addresses[0]
    log = []
    run_swarm(swarm.chains, 1, 40, log)
    by_revoked = [c for c in canonical(swarm.chains[1]) if author_of(swarm.chains[1], c) == revoked]
    assert len(by_revoked) >= 2, "robot 0 must have sealed blocks before and after T"
    # T: the timestamp of robot 0's last canonical block, so it and its descendants go
    effective = swarm.chains[1].get_header(by_revoked[-1]).timestamp
    head_before = swarm.chains[1].head_hash
    data = RevocationList().revoke(revoked, 0, effective_s=effective).to_bytes(
        swarm.controller_key, swarm.genesis.chain_id)
    before_list = len(log)
    # the list reaches the swarm at t=40, after the blocks; then the swarm goes on
    run_swarm(swarm.chains, 40, 70, log, lists_at={data: 40})
    swarm_heads = {c.head_hash for c in swarm.chains[1:]}
    assert len(swarm_heads) == 1

    late_list = _swarm().chains[3]  # the blocks up to t=40 first, the list afterwards
    deliver(late_list, log[:before_list], 40)
    assert late_list.head_hash == head_before  # it followed robot 0's block stamped at T
    late_list.apply_revocation_list(data)

    early_list = _swarm().chains[4]  # the list first, then syncs
    early_list.apply_revocation_list(data)
    deliver(early_list, log[:before_list], 40)
    assert late_list.head_hash == early_list.head_hash != head_before

    deliver(late_list, log[before_list:], 70)
    deliver(early_list, log[before_list:], 70)
    assert late_list.head_hash == early_list.head_hash == next(iter(swarm_heads))
    assert head_before not in canonical(early_list)
    # robot 0's blocks sealed before T are still part of the agreed chain
    kept = [c for c in canonical(early_list) if author_of(early_list, c) == revoked]
    assert kept and all(early_list.get_header(c).timestamp < effective for c in kept)
    assert early_list.stats.rejected_by_rule.get("revoked_certificate", 0) >= 1
    assert late_list.stats.rejected_by_rule.get("revoked_certificate", 0) >= 1


@pytest.mark.security(
    finding="4",
    attack="revocation list arrives after the blocks (late list vs list first)",
    engine="poi",
    outcome="same head either way; blocks stamped before the list's time kept, from it rule `revoked_certificate`",
)
def test_revocation_does_not_reach_back_before_its_time():
    swarm = _swarm()
    a, x = swarm.chains[0], swarm.chains[4]
    raw = a.mine(10)
    data = RevocationList().revoke(swarm.addresses[0], 0, effective_s=11).to_bytes(
        swarm.controller_key, swarm.genesis.chain_id)
    x.apply_revocation_list(data)
    assert x.import_block(raw, 10).head_changed  # sealed at 10 < 11: still valid
    a.apply_revocation_list(data)
    assert a.mine(11) is None  # the revoked robot stops sealing from 11 on
    # a block stamped at the effective time is refused
    b = make_swarm("poi", N, seed=SEED, engine_params={"n": N}).chains[0]
    later = b.mine(11)
    try:
        x.import_block(later, 11)
    except BlockRejected as exc:
        assert exc.rule == "revoked_certificate"
    else:
        raise AssertionError("a block stamped at the revocation time was accepted")


@pytest.mark.security(
    finding="4",
    attack="revocation time moved back without re-signing",
    engine="poi",
    outcome="typed `RevocationError`; the list is not applied",
)
def test_effective_time_is_signed():
    import rlp

    swarm = _swarm()
    x = swarm.chains[4]
    data = RevocationList().revoke(swarm.addresses[0], 0, effective_s=50).to_bytes(
        swarm.controller_key, swarm.genesis.chain_id)
    fields = rlp.decode(data)
    fields[3][0][2] = (5).to_bytes(1, "big")  # move T back to 5 without re-signing
    from poi_chain.revocation import RevocationError

    try:
        x.apply_revocation_list(rlp.encode(fields))
    except RevocationError:
        pass
    else:
        raise AssertionError("a list with a changed effective time verified")
    assert x.revocations is None


def _mine_on(chain, parent_raws, t_from=1):
    """Import ``parent_raws`` into ``chain`` and seal the first block it may seal from t_from."""
    deliver(chain, parent_raws, 10**6)
    for t in range(t_from, t_from + 200):
        raw = chain.mine(t)
        if raw is not None:
            return raw, t
    raise AssertionError("no block sealed")


@pytest.mark.security(
    finding="4",
    attack="revocation list arrives after the blocks (late list vs list first)",
    engine="poi",
    outcome="same head either way; blocks stamped before the list's time kept, from it rule `revoked_certificate`",
)
def test_head_moves_to_a_stored_side_branch():
    a1, t1 = _mine_on(_swarm().chains[1], [])
    b, tb = _mine_on(_swarm().chains[0], [a1], t1 + 1)        # robot 0, to be revoked from tb
    d, td = _mine_on(_swarm().chains[3], [a1], tb + 1)        # a later sibling: loses to b
    c, _tc = _mine_on(_swarm().chains[2], [a1, b], tb + 1)     # extends b
    swarm = _swarm()
    data = RevocationList().revoke(swarm.addresses[0], 0, effective_s=tb).to_bytes(
        swarm.controller_key, swarm.genesis.chain_id)
    late, early = _swarm().chains[4], _swarm().chains[4]
    deliver(late, [a1, b, d, c], 10**6)
    c_hash = late.head_hash
    assert late.get_header(c_hash).parent_hash == late.get_header(late.canonical_hash(2)).hash
    late.apply_revocation_list(data)
    early.apply_revocation_list(data)
    deliver(early, [a1, b, d, c], 10**6)
    assert late.head_hash == early.head_hash
    assert late.head.coinbase == swarm.addresses[3] and late.height == 2  # d, the side branch
    assert late.canonical_hash(3) is None and late.stats.reorgs >= 1


@pytest.mark.security(
    finding="10",
    attack="robot revoked as a whole keeps sending votes",
    engine="poi",
    outcome="honest sealers leave its transactions out (the pool still takes them)",
)
def test_honest_sealers_leave_out_the_transactions_of_a_revoked_robot():
    from poi_chain.genesis import DECISION_CONTRACT_ADDRESS
    from poi_chain.testing import COUNTER_RUNTIME, sign_tx

    swarm = make_swarm("poi", N, seed=SEED + "-txs", engine_params={"n": N}, contract_code=COUNTER_RUNTIME)
    revoked, honest = swarm.addresses[0], swarm.addresses[1]
    data = RevocationList().revoke(revoked, 0, effective_s=0).to_bytes(swarm.controller_key, swarm.genesis.chain_id)
    for c in swarm.chains:
        assert c.apply_revocation_list(data)
    txs = {a: sign_tx(swarm.keys[i], nonce=0, to=DECISION_CONTRACT_ADDRESS, data=(i + 1).to_bytes(32, "big"),
                      gas=100_000) for i, a in ((0, revoked), (1, honest))}
    for c in swarm.chains:
        for raw_tx in txs.values():
            c.add_transaction(raw_tx)  # the pool still takes it: leaving it out is the sealer's job
    log = []
    run_swarm(swarm.chains[1:], 1, 30, log)
    chain = swarm.chains[1]
    included = {tx.sender for n in range(1, chain.height + 1)
                for tx in chain.get_block(chain.canonical_hash(n)).transactions}
    assert chain.height >= 3 and honest in included and revoked not in included


def _tx_swarm(exec_cache=None):
    from poi_chain.testing import COUNTER_RUNTIME

    return make_swarm("poi", N, seed=SEED + "-sender", engine_params={"n": N}, contract_code=COUNTER_RUNTIME,
                      exec_cache=exec_cache)


def _vote(swarm, i):
    from poi_chain.genesis import DECISION_CONTRACT_ADDRESS
    from poi_chain.testing import sign_tx

    return sign_tx(swarm.keys[i], nonce=0, to=DECISION_CONTRACT_ADDRESS, data=(i + 1).to_bytes(32, "big"),
                   gas=100_000)


@pytest.mark.security(
    finding="10",
    attack="colluding certified sealer includes the votes of a robot revoked as a whole",
    engine="poi",
    outcome=("rejected: rule `revoked_sender` for blocks stamped from the revocation time (earlier ones kept); a "
             "late list drops them and their descendants: same head either way"),
)
def test_a_block_with_an_ejected_robots_vote_is_invalid_from_its_revocation_time():
    from poi_chain.execcache import ExecutionCache

    shared = ExecutionCache()
    swarm = _tx_swarm(shared)
    ejected = swarm.addresses[0]
    colluder = swarm.chains[1]  # never applies the list: it includes robot 0's vote
    colluder.add_transaction(_vote(swarm, 0))
    raw, t = _mine_on(colluder, [])
    assert ejected in {tx.sender for tx in colluder.get_block(colluder.head_hash).transactions}
    child, _t2 = _mine_on(_tx_swarm().chains[2], [raw], t + 1)

    def signed(effective_s):
        return RevocationList().revoke(ejected, 0, effective_s=effective_s).to_bytes(
            swarm.controller_key, swarm.genesis.chain_id)

    early = _tx_swarm().chains[4]  # the list (effective at the block's stamp) first
    early.apply_revocation_list(signed(t))
    with pytest.raises(RevokedSender) as refused:
        early.import_block(raw, t)
    assert refused.value.rule == "revoked_sender" and refused.value.field == "transactions[0]"
    assert early.stats.rejected_by_rule == {"revoked_sender": 1} and early.height == 0
    beside = swarm.chains[4]  # shares the colluder's execution cache: the rule holds on a cache hit too
    beside.apply_revocation_list(signed(t))
    hits = shared.hits
    with pytest.raises(RevokedSender):
        beside.import_block(raw, t)
    assert shared.hits == hits + 1  # the block's execution was in the cache

    before = _tx_swarm().chains[4]  # revoked one second after the block: the vote stands
    before.apply_revocation_list(signed(t + 1))
    before.import_block(raw, t)
    before.import_block(child, 10**6)
    assert before.height == 2 and not before.stats.rejected_by_rule

    late = _tx_swarm().chains[3]  # the blocks first, the list afterwards
    late.import_block(raw, t)
    late.import_block(child, 10**6)
    assert late.height == 2
    assert late.apply_revocation_list(signed(t))
    assert late.head_hash == early.head_hash and late.height == 0
    assert late.stats.rejected_by_rule == {"revoked_sender": 1}  # the child goes as a descendant

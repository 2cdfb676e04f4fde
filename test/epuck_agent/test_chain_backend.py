"""The blockchain decision loop (epuck_agent.chain_backend) on real py-evm chains, no ROS.

Robots are real ChainBackends over real RobotChains (PoI, certificates from a controller key)
with the Strobel contract compiled from source; a fully connected "radio" hands every robot's
packets to every other robot one tick later. Expected values are written from the thesis's
loop (chapter 6 / appendix, after Strobel): vote the current opinion with its own quality
during dissemination, apply the rule at the end with the current quality, wait until that
call is mined, then adopt the contract's assignment.
"""
from __future__ import annotations

import random
from types import SimpleNamespace

import eth_abi

from epuck_agent.chain_backend import ChainBackend, ChainBackendConfig
from epuck_agent.decision import DISSEMINATION, EXPLORATION, PENDING, AgentState
from poi_chain.contract import DecisionContract, load_artifact
from poi_chain.gossip import Gossip
from poi_chain.testing import make_swarm

WHITE, BLACK = 0, 1
ARTIFACT = load_artifact("strobel")
CONTRACT = DecisionContract(ARTIFACT)
SELECTORS = {CONTRACT.calldata(name, *args)[:4]: name for name, args in (
    ("register", (1,)), ("vote", (1, 0, 0, b"\0" * 32)), ("apply_rule", (1, 0)))}


def state(rid, tick, phase, opinion, quality, phase_start=0, phase_end=1000, awaiting=False, byzantine=False):
    return AgentState(robot_id=rid, rule="dmvd", tick=tick, opinion=opinion, quality=quality, phase=phase,
                      byzantine=byzantine, byzantine_style=2 if byzantine else 0, phase_start_tick=phase_start,
                      phase_end_tick=phase_end, listen_start_tick=phase_start if phase == DISSEMINATION else None,
                      awaiting_decision=awaiting)


class Net:
    """n robots on one PoI genesis; step() delivers last tick's packets to everybody else."""

    def __init__(self, n=3, rule="dmvd", **cfg):
        self.swarm = make_swarm("poi", n, seed="backend", contract_code=ARTIFACT.runtime_bytecode)
        config = ChainBackendConfig(robots=n, **cfg)
        self.backends = [
            ChainBackend(config, rule, chain, Gossip(chain), CONTRACT, key.to_bytes(), addr, initial_opinion=i % 2)
            for i, (chain, key, addr) in enumerate(zip(self.swarm.chains, self.swarm.keys, self.swarm.addresses))]
        self.inbox = {i: [] for i in range(n)}
        self.tick = 0

    def step(self, states):
        """One tick; ``states[i]`` is robot i's AgentState for this tick."""
        out = {}
        for i, b in enumerate(self.backends):
            obs = SimpleNamespace(tick=self.tick, radio=self.inbox[i])
            out[i] = b.on_step(obs, states[i])
        self.inbox = {i: [SimpleNamespace(kind=p.kind, payload=p.payload, sender=j, stamp_tick=self.tick)
                          for j in out if j != i for p in out[j]] for i in out}
        self.tick += 1
        return out

    def run(self, ticks, state_of):
        for _ in range(ticks):
            self.step([state_of(i, self.tick) for i in range(len(self.backends))])


def my_calls(chain, address):
    """(function name, decoded args) of every transaction of ``address`` on the canonical chain, by nonce."""
    calls = []
    for number in range(1, chain.height + 1):
        block = chain.get_block(chain.canonical_hash(number))
        for tx in block.transactions:
            if tx.sender != address:
                continue
            name = SELECTORS[tx.data[:4]]
            types = {"register": ["uint8"], "vote": ["uint8", "uint256", "uint256", "bytes32"],
                     "apply_rule": ["uint8", "uint256"]}[name]
            calls.append((tx.nonce, name, eth_abi.decode(types, tx.data[4:])))
    return [c[1:] for c in sorted(calls)]


def exploring(i, tick):
    return state(i, tick, EXPLORATION, i % 2, 0.0)


def test_registration_mines_until_every_robot_is_registered():
    net = Net(3)
    net.run(80, exploring)  # nobody disseminates: only the registration phase seals
    for b in net.backends:
        count = CONTRACT.decode_one("robot_count", b._view(CONTRACT.calldata("robot_count")))
        assert count == 3
        assert b._registration_done
    heights = [b.chain.height for b in net.backends]
    net.run(40, exploring)  # registration over: explorers do not seal any more
    assert [b.chain.height for b in net.backends] == heights


def test_votes_carry_the_current_opinion_and_its_quality_then_the_rule_with_the_current_quality():
    net = Net(3, quality_steps=100, mine_window_s=0.0)
    net.run(80, exploring)
    # robot 1 (black) disseminates from tick 80 to 100 with quality 0.7349 for BLACK
    start, end = net.tick, net.tick + 20
    b1 = net.backends[1]
    b1.on_dissemination_start(state(1, start, DISSEMINATION, BLACK, 0.7349, start, end), start)

    def phase_of(i, tick):
        if i == 1:
            return state(1, tick, DISSEMINATION, BLACK, 0.7349, start, end)
        return state(i, tick, DISSEMINATION, i % 2, 0.5, start, end)  # the others seal too
    net.run(end - start, phase_of)
    assert b1.decide(state(1, end, DISSEMINATION, BLACK, 0.7349, start, end), end, random.Random(0)) is PENDING
    answer = PENDING
    while answer is PENDING and net.tick < end + 200:
        net.step([state(i, net.tick, DISSEMINATION, i % 2, 0.5 if i != 1 else 0.7349, start, end, awaiting=(i == 1))
                  for i in range(3)])
        answer = b1.decide(state(1, net.tick, DISSEMINATION, BLACK, 0.7349, start, end, awaiting=True),
                           net.tick, random.Random(0))
    assert answer in (WHITE, BLACK)
    calls = my_calls(b1.chain, b1.address)
    names = [c[0] for c in calls]
    assert names[0] == "register" and calls[0][1] == (2,)
    assert names[-1] == "apply_rule" and "apply_rule" not in names[:-1]
    votes = [c[1] for c in calls if c[0] == "vote"]
    assert len(votes) == 4  # ticks 80, 85, 90, 95: every 5 ticks of the 20-tick dissemination
    assert all(v[0] == 2 and v[1] == 7300 for v in votes)  # BLACK, quality truncated to 0.73
    assert calls[-1][1] == (1, 7300)  # DMVD, the current quality
    # the adopted colour is the one the contract assigned on the chain that mined the call
    assignment = CONTRACT.decode_assignment(b1._view(CONTRACT.assignment_calldata(b1.address)))
    assert answer == {1: WHITE, 2: BLACK}[assignment.opinion]


def test_sealing_only_in_the_last_window_of_dissemination():
    net = Net(3, mine_window_s=3.0)
    net.run(80, exploring)
    start, end = net.tick, net.tick + 100
    sealed_before = [b.chain.status().blocks_sealed_by_me for b in net.backends]

    def diss(i, tick):
        return state(i, tick, DISSEMINATION, i % 2, 0.5, start, end)
    net.run(70, diss)  # ticks start .. end-31: outside the 3 s window
    assert [b.chain.status().blocks_sealed_by_me for b in net.backends] == sealed_before
    net.run(30, diss)  # the last 30 ticks
    assert sum(b.chain.status().blocks_sealed_by_me for b in net.backends) > sum(sealed_before)


def test_explorers_drop_chain_traffic_when_configured():
    net = Net(2, gossip_while_exploring=False)
    net.run(80, exploring)  # registration phase: relays regardless
    assert all(b._registration_done for b in net.backends)
    b0 = net.backends[0]
    raw = CONTRACT.signed_tx(CONTRACT.register_calldata(1), nonce=b0._nonce(), chain_id=b0.config.chain_id,
                             private_key=b0.private_key, gas=250_000, max_fee_per_gas=b0.config.max_fee_per_gas,
                             max_priority_fee_per_gas=b0.config.max_priority_fee_per_gas)
    b0.gossip.publish_tx(raw, net.tick / 10)
    out = net.step([exploring(0, net.tick), exploring(1, net.tick)])
    assert out[0] == [] and out[1] == []
    assert not b0.wake_on_radio(exploring(0, net.tick))
    out = net.step([state(0, net.tick, DISSEMINATION, 0, 0.5), exploring(1, net.tick)])
    assert out[0], "a disseminating robot sends its queued transaction"
    mempool_before = len(net.backends[1].chain.mempool)
    net.step([state(0, net.tick, DISSEMINATION, 0, 0.5), exploring(1, net.tick)])
    assert len(net.backends[1].chain.mempool) == mempool_before  # robot 1 explores: it did not take it


def test_quality_on_chain_is_truncated_like_the_thesis_code():
    net = Net(1, quality_steps=100)
    b = net.backends[0]
    assert [b.on_chain_quality(q) for q in (0.0, 0.339, 0.999, 1.0, 1.7, -0.2)] == [0, 3300, 9900, 10000, 10000, 0]
    net = Net(1)
    assert net.backends[0].on_chain_quality(0.33339) == 3333


def test_a_dropped_own_transaction_is_put_back_so_no_nonce_gap_stalls_the_robot():
    net = Net(2, mine_window_s=3.0)
    net.run(80, exploring)
    b0 = net.backends[0]
    start, end = net.tick, net.tick + 200
    b0.on_dissemination_start(state(0, start, DISSEMINATION, WHITE, 0.6, start, end), start)
    net.step([state(0, net.tick, DISSEMINATION, WHITE, 0.6, start, end), exploring(1, net.tick)])
    net.step([state(0, net.tick, DISSEMINATION, WHITE, 0.6, start, end), exploring(1, net.tick)])
    mine = sorted((p.nonce, p.tx_hash) for p in b0.chain.mempool if p.sender == b0.address)
    assert len(mine) == 1  # the first vote, not mined yet (outside the sealing window)
    b0.chain.mempool.remove(mine[0][1])  # evicted, or lost in a re-org
    for _ in range(5):  # the next vote must not get a nonce behind a gap
        net.inbox[0] = []  # robot 1 would relay it back: the journal alone must close the gap
        net.step([state(0, net.tick, DISSEMINATION, WHITE, 0.6, start, end), exploring(1, net.tick)])
    nonces = sorted(p.nonce for p in b0.chain.mempool if p.sender == b0.address)
    state_nonce = b0.chain.nonce_of(b0.address)
    assert nonces == list(range(state_nonce, state_nonce + len(nonces))) and nonces[0] == mine[0][0]
    assert b0.stats.own_txs_restored == 1


def test_block_builder_puts_its_own_transactions_first_then_takes_senders_in_turn():
    from poi_chain.mempool import fair_order

    txs = [SimpleNamespace(sender=s, nonce=n) for s, n in
           [(b"\x01", 0), (b"\x01", 1), (b"\x01", 2), (b"\x02", 0), (b"\x02", 1), (b"\x09", 5), (b"\x09", 6)]]
    order = [(t.sender[0], t.nonce) for t in fair_order(txs, own=b"\x09")]
    assert order == [(9, 5), (9, 6), (1, 0), (2, 0), (1, 1), (2, 1), (1, 2)]


def test_a_restarted_robot_catches_up_before_it_seals_or_sends():
    """Robot 1's process restarts mid-run: same key, a bare genesis. Sealing there would put a
    second block of its key at a height its earlier life sealed (equivocation) and its first
    transaction would reuse a mined nonce; it listens until its chain has caught up instead."""
    net = Net(3)
    net.run(80, exploring)  # everybody registered
    for b in net.backends:
        b.on_dissemination_start(state(0, 80, DISSEMINATION, 0, 0.5, 80, 150), 80)
    net.run(70, lambda i, tick: state(i, tick, DISSEMINATION, i % 2, 0.5, 80, 150))  # votes sealed
    assert net.backends[0].chain.height > 2
    again = make_swarm("poi", 3, seed="backend", contract_code=ARTIFACT.runtime_bytecode)  # same keys, genesis
    chain = again.chains[1]
    assert chain.height == 0
    old = net.backends[1]
    fresh = ChainBackend(old.config, "dmvd", chain, Gossip(chain), CONTRACT, old.private_key, old.address,
                         initial_opinion=1)
    fresh.awaiting_sync = True
    net.backends[1] = fresh
    while fresh.awaiting_sync and net.tick < 500:  # head announcements every 10 s, then ancestors
        net.step([exploring(i, net.tick) for i in range(3)])
        assert chain.status().blocks_sealed_by_me == 0 and fresh.stats.txs_sent == 0
    assert not fresh.awaiting_sync and fresh.stats.sync_wait_ticks > 0
    assert chain.head_hash == net.backends[0].chain.head_hash
    # it goes on as a registered robot: no second registration, its next vote takes the next nonce
    net.run(20, lambda i, tick: state(i, tick, DISSEMINATION, i % 2, 0.5, 400, 1000))
    fresh.on_dissemination_start(state(1, net.tick, DISSEMINATION, BLACK, 0.6, net.tick, net.tick + 50), net.tick)
    net.run(60, lambda i, tick: state(i, tick, DISSEMINATION, i % 2, 0.6 if i == 1 else 0.5, 400, 1000))
    names = [c[0] for c in my_calls(net.backends[0].chain, old.address)]
    assert names.count("register") == 1 and "vote" in names
    for b in net.backends:
        assert b.chain.status().equivocations == 0


def _partition_then_merge(apart_ticks: int, robot0_from: int, merged_ticks: int):
    """Robot 0 votes on its own solo fork; robot 1's solo fork, started earlier, is longer and
    wins when they meet again. Returns (net, votes robot 0 had mined on its own fork)."""
    net = Net(2)  # seal through the whole dissemination
    net.run(80, exploring)
    assert all(b._registration_done for b in net.backends)
    start, end = net.tick, net.tick + 10 * (apart_ticks + merged_ticks)
    b0, b1 = net.backends
    b1.on_dissemination_start(state(1, start, DISSEMINATION, BLACK, 0.6, start, end), start)
    for k in range(apart_ticks):  # out of range of each other
        tick = net.tick
        if k == robot0_from:
            b0.on_dissemination_start(state(0, tick, DISSEMINATION, WHITE, 0.6, tick, end), tick)
        s0 = (state(0, tick, DISSEMINATION, WHITE, 0.6, start + robot0_from, end) if k >= robot0_from
              else exploring(0, tick))
        net.step([s0, state(1, tick, DISSEMINATION, BLACK, 0.6, start, end)])
        net.inbox = {0: [], 1: []}
    mined_solo = b0.chain.nonce_of(b0.address)
    assert b1.chain.height > b0.chain.height
    for _ in range(merged_ticks):  # back in range; robot 0 explores (no more votes), robot 1 seals
        net.step([exploring(0, net.tick), state(1, net.tick, DISSEMINATION, BLACK, 0.6, start, end)])
    return net, mined_solo


def test_a_deep_re_org_that_takes_back_more_than_a_nonce_window_of_my_votes_leaves_no_gap():
    """My chain's pool re-admits only a nonce window (64) of the votes a re-org un-mines; the
    journal must put back the rest, or every later transaction, the rule call too, waits for ever."""
    net, mined_solo = _partition_then_merge(1600, 900, 1000)
    b0, b1 = net.backends
    assert mined_solo > 64 + 1
    assert b0.chain.stats.reorgs >= 1 and b0.stats.own_txs_restored > 0
    sent = max(b0._own) + 1
    assert b0.chain.nonce_of(b0.address) == sent >= mined_solo  # every vote mined again, no gap
    assert b1.chain.nonce_of(b0.address) == sent


def test_a_merge_after_minutes_apart_takes_back_hundreds_of_votes_and_still_leaves_no_gap():
    """Seen in a 10-robot run: a merge un-mined 420 of one robot's transactions, more than the
    256 its journal then kept, and the robot waited for its rule call until max_time."""
    net, mined_solo = _partition_then_merge(5200, 2000, 2600)
    b0, b1 = net.backends
    assert mined_solo > 300
    sent = max(b0._own) + 1
    assert b0.chain.nonce_of(b0.address) == sent >= mined_solo
    assert b1.chain.nonce_of(b0.address) == sent


def test_the_contract_flags_a_robot_that_votes_against_its_assignment_and_nobody_else():
    net = Net(3, mine_window_s=0.0)
    net.run(80, exploring)  # registered: robot 0 white, 1 black, 2 white
    start, end = net.tick, net.tick + 40

    def phase_of(i, tick):  # robot 0 turned Byzantine: it votes black, its assignment is white
        if i == 0:
            return state(0, tick, DISSEMINATION, BLACK, 0.9, start, end, byzantine=True)
        return state(i, tick, DISSEMINATION, i % 2, 0.6, start, end)
    assert not any(b.flagged_byzantine(net.backends[0].address) for b in net.backends)
    for b in net.backends:
        b.on_dissemination_start(phase_of(net.backends.index(b), start), start)
    net.run(end - start, phase_of)
    for b in net.backends:
        assert [b.flagged_byzantine(x.address) for x in net.backends] == [True, False, False]

"""Attacker strategies (epuck_agent.attacks) on real py-evm RobotChains, no ROS.

Each test builds the attack for real: a selfish miner's withheld PoW fork, a PoI miner
without a controller certificate, the PoI signer limit switched off, a censoring coalition,
Sybil identities funded by one robot.
"""
from __future__ import annotations

from types import SimpleNamespace

import pytest
from eth_utils import keccak

from epuck_agent.attacks import (
    AttackConfigError,
    SelfCertifiedPoIEngine,
    SybilVoting,
    WithholdingGossip,
    make_attack,
    sybil_keys,
)
from epuck_agent.chain_backend import ChainBackend, ChainBackendConfig
from epuck_agent.decision import EXPLORATION, AgentState
from poi_chain.chain import RobotChain, block_hash_of
from poi_chain.contract import DecisionContract, load_artifact
from poi_chain.contract.client import certified_runtime
from poi_chain.contract.constants import REJECT_NOT_CERTIFIED
from poi_chain.errors import BlockRejected
from poi_chain.gossip import KIND_BLOCK, KIND_BLOCKS, Gossip, decode_blocks
from poi_chain.testing import controller_address, make_swarm, sign_tx


def _carried_blocks(packets):
    """Hashes of every block in a list of (kind, payload) packets."""
    out = set()
    for kind, payload in packets:
        if kind == KIND_BLOCK:
            out.add(block_hash_of(payload))
        elif kind == KIND_BLOCKS:
            out.update(block_hash_of(r) for r in decode_blocks(payload))
    return out


def _deliver(packets, gossip, now):
    for kind, payload in packets:
        gossip.on_packet(kind, payload, now, sender=0)


def _pow_attack_swarm(n=2):
    swarm = make_swarm("pow", n, seed="attack51", engine_params={"difficulty": 2})
    attacker = swarm.chains[0]
    gossip = WithholdingGossip(attacker)
    strategy = make_attack("selfish", attacker, gossip, coalition={swarm.addresses[0]})
    return swarm, attacker, gossip, strategy


def _seal(chain, now):
    raw = None
    while raw is None:
        raw = chain.mine(now, 256)
    return raw


@pytest.mark.security(
    finding="10",
    attack="51 %: selfish miner withholds a fork without honest votes, releases it when longer",
    engine="pow",
    outcome=("the withheld blocks never leave the attacker; the release re-orgs the honest robot (depth 1) and drops "
             "its vote"),
)
def test_a_withheld_fork_stays_off_the_radio_then_its_release_reorgs_the_honest_robot():
    swarm, attacker, gossip, strategy = _pow_attack_swarm()
    honest, honest_gossip = swarm.chains[1], Gossip(swarm.chains[1])
    vote = sign_tx(swarm.keys[1], nonce=0, to=swarm.addresses[0], value=1)  # an honest transaction
    honest_gossip.publish_tx(vote)
    _deliver(honest_gossip.outgoing(0), gossip, 0)
    assert keccak(vote) in attacker.mempool  # the attacker holds the honest vote...

    private = []
    sent = []
    for t in (1, 2):  # two private blocks, withheld
        raw = _seal(attacker, t)
        assert strategy.on_sealed(raw, t) is True
        private.append(block_hash_of(raw))
        sent += gossip.outgoing(t)
    sent += gossip.outgoing(20)  # a head announcement is due by now: it must not carry them
    assert not _carried_blocks(sent) & set(private)
    assert all(not attacker.get_block(h).transactions for h in private)  # ...and drops it

    h1 = _seal(honest, 3)  # the honest robot finds a block (with its vote): the public chain grows to 1
    honest_gossip.publish_block(h1)
    assert honest.get_block(block_hash_of(h1)).transactions
    _deliver(honest_gossip.outgoing(3), gossip, 3)
    strategy.on_step(None, None, 30)  # lead 2 - 1 = 1: release
    released = gossip.outgoing(30)
    assert set(private) <= _carried_blocks(released)
    _deliver(released, honest_gossip, 30)

    assert honest.head_hash == private[-1]
    assert honest.stats.reorgs == 1 and honest.stats.max_reorg_depth == 1
    assert honest.canonical_authors() == {swarm.addresses[0]: 2}
    assert strategy.releases == 1 and strategy.blocks_released == 2


def test_a_selfish_miner_abandons_its_fork_when_the_public_chain_is_longer():
    swarm, attacker, gossip, strategy = _pow_attack_swarm()
    honest, honest_gossip = swarm.chains[1], Gossip(swarm.chains[1])
    a1 = _seal(attacker, 1)
    strategy.on_sealed(a1, 1)
    for t in (2, 3):
        honest_gossip.publish_block(_seal(honest, t))
    _deliver(honest_gossip.outgoing(3), gossip, 3)  # both honest blocks arrive in one step
    strategy.on_step(None, None, 3)
    assert attacker.height == 2 and attacker.head_hash == honest.head_hash
    assert strategy.blocks_abandoned == 1 and strategy.releases == 0
    assert block_hash_of(a1) not in _carried_blocks(gossip.outgoing(40))


@pytest.mark.security(
    finding="10",
    attack="51 %: miner without a controller certificate seals with a self-issued one",
    engine="poi",
    outcome="every block rejected: rule `bad_certificate` (orphans too)",
)
def test_under_poi_an_uncertified_attackers_blocks_are_all_rejected():
    swarm = make_swarm("poi", 3, seed="nocert")
    forger = RobotChain(swarm.genesis, SelfCertifiedPoIEngine(swarm.keys[0], chain_id=swarm.genesis.chain_id, n=3))
    raws = []
    for t in (100, 200, 300):
        raws.append(forger.mine(t))
    assert all(raws) and forger.height == 3  # it does mine, on its own chain
    honest = swarm.chains[1]
    for i, raw in enumerate(raws):
        with pytest.raises(BlockRejected) as exc:
            honest.import_block(raw, 100 * (i + 1))
        assert exc.value.rule == "bad_certificate"  # orphans too are authenticated first
    assert honest.height == 0
    assert honest.stats.rejected_by_rule == {"bad_certificate": 3}


def _poi_pair(limit_on_miner):
    off = make_swarm("poi", 3, seed="signer-limit", engine_params={"signer_limit": False})
    on = make_swarm("poi", 3, seed="signer-limit")
    assert off.addresses == on.addresses
    chains = off.chains if not limit_on_miner else on.chains
    raws = []
    t = 0
    for author in (1, 2, 0):  # three signers take turns, all active (within active_window_s)
        t += 20
        for c in chains:
            for r in raws[len(raws) - 1:]:
                if not c.has_block(block_hash_of(r)):
                    c.import_block(r, t)
        raws.append(chains[author].mine(t))
    return off, on, raws, t


@pytest.mark.security(
    finding="10",
    attack="collusion: one signer seals twice running (signer limit on vs off)",
    engine="poi",
    outcome="limit on: rule `signer_limit`, the miner does not even build it; limit off: accepted",
)
def test_the_poi_signer_limit_can_be_switched_off():
    off, on, raws, t = _poi_pair(limit_on_miner=False)
    fourth = off.chains[0].mine(t + 20)  # robot 0 sealed the parent as well
    assert fourth is not None
    validator_on = on.chains[1]
    for i, r in enumerate(raws):
        validator_on.import_block(r, 20 * (i + 1))
    with pytest.raises(BlockRejected) as exc:
        validator_on.import_block(fourth, t + 20)
    assert exc.value.rule == "signer_limit"
    if not off.chains[1].has_block(block_hash_of(raws[-1])):
        off.chains[1].import_block(raws[-1], t)
    off.chains[1].import_block(fourth, t + 20)  # a validator with the limit off takes it
    assert off.chains[1].head_hash == block_hash_of(fourth)
    _off, on2, _raws, t2 = _poi_pair(limit_on_miner=True)
    assert on2.chains[0].mine(t2 + 20) is None  # with the limit on robot 0 may not seal twice running


def test_signer_limit_must_be_a_bool():
    from poi_chain.engines import make_engine

    with pytest.raises(ValueError, match="signer_limit"):
        make_engine("poi", signer_limit="no")


@pytest.mark.security(
    finding="10",
    attack="collusion: a cartel's blocks carry only its own transactions",
    engine="all",
    outcome="honest transactions wait in the pool until an honest robot seals",
)
def test_a_censoring_coalition_builds_blocks_with_its_own_transactions_only():
    swarm = make_swarm("pow", 3, seed="collude", engine_params={"difficulty": 2})
    cartel = swarm.chains[0]
    make_attack("collude", cartel, Gossip(cartel), coalition={swarm.addresses[0], swarm.addresses[2]})
    for k in swarm.keys:
        cartel.add_transaction(sign_tx(k, nonce=0, to=swarm.addresses[1], value=1))
    block = cartel.get_block(block_hash_of(_seal(cartel, 1)))
    assert sorted(tx.sender for tx in block.transactions) == sorted([swarm.addresses[0], swarm.addresses[2]])
    assert [p.sender for p in cartel.mempool] == [swarm.addresses[1]]  # the honest one waits, unmined


def test_make_attack_refuses_an_unknown_attack_and_a_selfish_miner_without_withholding():
    swarm = make_swarm("pow", 1, seed="bad")
    with pytest.raises(AttackConfigError, match="attack"):
        make_attack("eclipse", swarm.chains[0], Gossip(swarm.chains[0]), coalition=())
    with pytest.raises(AttackConfigError, match="gossip"):
        make_attack("selfish", swarm.chains[0], Gossip(swarm.chains[0]), coalition=())
    with pytest.raises(AttackConfigError, match="sybil_identities"):
        sybil_keys(b"k" * 32, 1000)


ARTIFACT = load_artifact("strobel")
CONTRACT = DecisionContract(ARTIFACT)


def _run_sybil_swarm(swarm, n: int, m: int):
    """n robots of ``swarm`` step 400 ticks over a full radio; robot 0 funds ``m`` Sybil identities."""
    config = ChainBackendConfig(robots=n, mine_always=True)
    backends = []
    for i, (chain, key, addr) in enumerate(zip(swarm.chains, swarm.keys, swarm.addresses)):
        attack = SybilVoting(sybil_keys(key.to_bytes(), m)) if i == 0 else None
        backends.append(ChainBackend(config, "dmvd", chain, Gossip(chain), CONTRACT, key.to_bytes(), addr,
                                     initial_opinion=i % 2, attack=attack))
    inbox = {i: [] for i in range(n)}
    for tick in range(400):
        out = {}
        for i, b in enumerate(backends):
            st = AgentState(robot_id=i, rule="dmvd", tick=tick, opinion=i % 2, quality=0.0, phase=EXPLORATION,
                            byzantine=False, byzantine_style=0, phase_start_tick=0, phase_end_tick=10_000,
                            listen_start_tick=None, awaiting_decision=False)
            out[i] = b.on_step(SimpleNamespace(tick=tick, radio=inbox[i]), st)
        inbox = {i: [SimpleNamespace(kind=p.kind, payload=p.payload, sender=j, stamp_tick=tick)
                     for j in out if j != i for p in out[j]] for i in out}
    return backends


def _registered(backend, addr) -> bool:
    return CONTRACT.decode_one("registered", backend._view(CONTRACT.calldata("registered", addr)))


@pytest.mark.security(
    finding="10",
    attack="Sybil: one robot funds fresh keys that register and vote",
    engine="pow",
    outcome="**not prevented**: keys are free; each fresh identity registers in the contract",
)
def test_sybil_identities_funded_by_one_robot_register_on_the_honest_chains_under_pow():
    """Without certificates (PoW, PoA: the contract's registration is open) fresh identities
    the attacker funds register and vote (the measured result of the sybil experiment)."""
    n, m = 3, 2
    swarm = make_swarm("pow", n, seed="sybil", contract_code=ARTIFACT.runtime_bytecode,
                       engine_params={"difficulty": 2})
    backends = _run_sybil_swarm(swarm, n, m)
    honest = backends[1]
    count = CONTRACT.decode_one("robot_count", honest._view(CONTRACT.calldata("robot_count")))
    assert count == n + m
    for key in backends[0].attack.identities:
        assert _registered(honest, key.public_key.to_canonical_address())


@pytest.mark.security(
    finding="10",
    attack="Sybil: one robot funds fresh keys that register and vote",
    engine="poi",
    outcome=("prevented: the contract admits a voter only with the controller's certificate for its own address; the "
             "identities' registrations carry the attacker's certificate and are refused (code 18)"),
)
def test_sybil_identities_cannot_register_under_poi_without_their_own_certificate():
    """Under PoI the contract's constructor holds the controller: each identity's
    register_certified carries the attacker's certificate, which names the attacker's address,
    so the signature does not recover to the controller for the identity and it never votes."""
    n, m = 3, 2
    swarm = make_swarm("poi", n, seed="sybil", contract_code=certified_runtime(controller_address("sybil")))
    backends = _run_sybil_swarm(swarm, n, m)
    attack = backends[0].attack
    selector = CONTRACT.register_certified_calldata(2, swarm.certificates[swarm.addresses[0]])[:4]
    for honest in backends[1:]:
        assert honest.registered_voters() == n
        for addr in swarm.addresses:
            assert _registered(honest, addr)  # the certified robots, the attacker included
        for key in attack.identities:
            addr = key.public_key.to_canonical_address()
            assert not _registered(honest, addr)
            assert honest.chain.balance_of(addr) > 0  # funded, so the refusal is the contract's
            # the registration was mined on this honest chain, and the contract refused it
            mined = _mined_calls(honest.chain, addr, selector)
            assert len(mined) == 1, f"expected one mined register_certified from the identity, got {len(mined)}"
            number, tx = mined[0]
            receipt = honest.chain.receipt_of(tx.hash)
            events = CONTRACT.decode_logs(receipt.logs)
            assert [(e.name, e.args["robot"].lower(), e.args["code"]) for e in events] == [
                ("OpinionAssigned", "0x" + addr.hex(), REJECT_NOT_CERTIFIED)]
            before, at = (_robot_count(honest.chain, honest.chain.canonical_hash(k)) for k in (number - 1, number))
            assert before == at  # the block with the refused registration admitted nobody


def _mined_calls(chain, sender: bytes, selector: bytes):
    """(block number, transaction) of every canonical transaction from ``sender`` calling
    the contract function ``selector``."""
    out = []
    for number in range(1, chain.height + 1):
        for tx in chain.get_block(chain.canonical_hash(number)).transactions:
            if tx.sender == sender and bytes(tx.to) == CONTRACT.address_bytes and tx.data[:4] == selector:
                out.append((number, tx))
    return out


def _robot_count(chain, at_hash) -> int:
    return CONTRACT.decode_one("robot_count", chain.view_call(
        CONTRACT.address_bytes, CONTRACT.calldata("robot_count"), at_hash=at_hash))


def test_a_coalition_larger_than_half_leaves_the_honest_robots_split_evenly():
    from epuck_agent.byzantine import assign_byzantine
    from experiment_manager.run.plan import initial_opinions

    opinions = initial_opinions(6)
    for k in (1, 2, 3, 4):
        chosen = assign_byzantine(opinions, k, 7, seed=3)
        honest = [op for rid, op in opinions.items() if rid not in chosen]
        assert len(chosen) == k
        assert abs(honest.count(0) - honest.count(1)) <= 1  # never an honest swarm agreeing at tick 0

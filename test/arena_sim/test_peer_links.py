"""The geth peer model (arena_sim.peer_links, World with ``peer_model: geth``, ChainBackend's side).

Expected behaviour is the thesis's published controller: in the mining window a robot adds as
geth peers the disseminating robots it hears, each change a background ``geth attach`` that
takes effect late; a link, once up, carries chain traffic whatever the range; exploring drops
every peer; a new link exchanges heads, and the one behind fetches what it lacks.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from arena_sim.config import ArenaConfig
from arena_sim.errors import ArenaConfigError, CommandError
from arena_sim.peer_links import (
    KIND_PEER_STATE,
    KIND_PEER_UP,
    LINK_KINDS,
    MAX_LINK_PACKETS_PER_TICK,
    LinkPacket,
    PeerLinks,
    PeerState,
)
from arena_sim.world import Command, World
from epuck_agent import messages
from epuck_agent.chain_backend import ChainBackend, ChainBackendConfig
from epuck_agent.decision import DISSEMINATION, EXPLORATION, AgentState
from poi_chain.contract import DecisionContract, load_artifact
from poi_chain.gossip import GOSSIP_KINDS, KIND_BLOCK, KIND_TX, Gossip
from poi_chain.testing import make_swarm

ON = PeerState(on=True, listen_from_tick=0)
OFF = PeerState()


def test_the_world_and_the_robots_agree_on_the_kinds():
    assert LINK_KINDS == frozenset(GOSSIP_KINDS)
    assert (messages.KIND_PEER_STATE, messages.KIND_PEER_UP) == (KIND_PEER_STATE, KIND_PEER_UP)
    assert KIND_PEER_STATE not in LINK_KINDS and KIND_PEER_UP not in LINK_KINDS


def test_a_link_comes_up_only_after_the_lag():
    links = PeerLinks(range(3), lag_ticks=10)
    for rid in range(3):
        links.set_state(rid, ON)
    in_range = {0: [1], 1: [0], 2: []}.get
    links.update_neighbours(0, in_range)
    for tick in range(10):
        assert links.complete_calls(tick) == []
        assert not links.is_linked(0, 1)
    assert links.complete_calls(10) == [(0, 1)]
    assert links.peers(0) == [1] and links.peers(2) == []


def test_only_disseminating_robots_are_heard_and_only_listeners_add():
    links = PeerLinks(range(3), lag_ticks=0)
    links.set_state(0, ON)
    links.set_state(1, PeerState(on=True, listen_from_tick=50))  # disseminating, window not open yet
    # robot 2 explores (its board shows 5): never added
    links.update_neighbours(0, lambda rid: [r for r in range(3) if r != rid])
    links.complete_calls(0)
    assert links.peers(0) == [1] and links.peers(2) == []
    assert links.stats.adds == 1  # robot 1 adds nobody before its window


def _world(n=2, lag_s=0.5, drop="explore", comm=0.1, poses=None):
    config = ArenaConfig(robot_count=n, comm_range_m=comm, peer_model="geth", peer_link_lag_s=lag_s,
                         peer_drop=drop, seed=3)
    poses = poses or {0: (0.9, 1.0, math.pi), 1: (1.0, 1.0, 0.0)}  # 10 cm apart, facing away
    return World(config, initial_poses=poses)


def _tick(world, outboxes=None, speed=0.0):
    """Step every due robot (all of them, every tick); returns what each observed."""
    seen = {}
    for rid in world.due_robots():
        seen[rid] = world.observation(rid).radio
        out = tuple(LinkPacket(rid, kind, payload, world.tick) for kind, payload in (outboxes or {}).get(rid, ()))
        world.apply(rid, Command(left=speed, right=speed, outbox=out))
    world.step_tick()
    return seen


def _state(on, listen_from=0):
    return (KIND_PEER_STATE, messages.encode_peer_state(on, listen_from))


def _distance(world):
    (x0, y0, _), (x1, y1, _) = world.arena.pose(0), world.arena.pose(1)
    return math.hypot(x1 - x0, y1 - y0)


def test_a_link_carries_blocks_beyond_radio_range():
    world = _world(lag_s=0.5, drop="explore")
    seen = _tick(world, {0: [_state(True)], 1: [_state(True)]})
    for _ in range(6):  # 0.5 s of lag: the link is up at tick 5
        seen = _tick(world)
    assert world.links.is_linked(0, 1)
    for _ in range(15):  # drive apart: 0.32 m/s between them
        _tick(world, speed=0.16)
    assert _distance(world) > world.config.comm_range_m * 3
    radio_sent = world.radio_stats().sent
    _tick(world, {0: [(KIND_BLOCK, b"block bytes")]})
    seen = _tick(world)
    assert [(p.sender, p.kind, bytes(p.payload)) for p in seen[1]] == [(0, KIND_BLOCK, b"block bytes")]
    assert world.radio_stats().sent == radio_sent  # not a radio packet


def test_the_link_up_notice_reaches_both_ends_once():
    world = _world(lag_s=0.2)
    _tick(world, {0: [_state(True)], 1: [_state(True)]})
    notices = {0: [], 1: []}
    for _ in range(10):
        for rid, packets in _tick(world).items():
            notices[rid] += [(p.sender, p.stamp_tick) for p in packets if p.kind == KIND_PEER_UP]
    assert notices == {0: [(1, 2)], 1: [(0, 2)]}  # one link: up once, however many hold it


def test_an_unheard_peer_is_dropped_after_the_lag():
    world = _world(lag_s=0.3, drop="unheard")
    _tick(world, {0: [_state(True)], 1: [_state(True)]})
    for _ in range(5):
        _tick(world)
    assert world.links.is_linked(0, 1)
    ticks = 0
    while world.links.is_linked(0, 1):
        _tick(world, speed=0.16)
        ticks += 1
        assert ticks < 50
    assert _distance(world) > world.config.comm_range_m  # gone only once out of range ...
    assert ticks > 3  # ... and a lag later


def test_links_drop_when_the_robot_explores():
    world = _world(lag_s=0.3, drop="explore")
    # robot 1 disseminates but never opens its window: only robot 0 holds the link
    _tick(world, {0: [_state(True)], 1: [_state(True, 10**6)]})
    for _ in range(5):
        _tick(world)
    assert world.links.is_linked(0, 1)
    off_at = world.tick
    _tick(world, {0: [_state(False)]})
    _tick(world)
    assert world.links.is_linked(0, 1)  # the removePeer call is still running
    _tick(world)
    assert not world.links.is_linked(0, 1) and world.tick == off_at + 3  # 0.3 s later
    _tick(world, {1: [(KIND_TX, b"tx")]})
    assert all(p.kind != KIND_TX for p in _tick(world)[0])
    assert world.links.stats.unlinked == 1


def test_a_flood_on_a_link_stays_bounded():
    world = _world(lag_s=0.1, drop="explore")
    _tick(world, {0: [_state(True)], 1: [_state(True)]})
    for _ in range(3):
        _tick(world)
    flood = [(KIND_BLOCK, bytes([i % 256]) * 40) for i in range(5000)]
    _tick(world, {0: flood})
    assert world.links.stats.flood_dropped == 5000 - MAX_LINK_PACKETS_PER_TICK
    received = _tick(world)[1]
    assert len(received) == MAX_LINK_PACKETS_PER_TICK <= world.config.max_inbox
    # what a link brings is checked as radio traffic is: junk is counted, never raised
    swarm = make_swarm("poi", 2, seed="flood")
    gossip = Gossip(swarm.chains[1])
    for p in received:
        assert gossip.on_packet(p.kind, p.payload, 1.0, sender=p.sender).startswith("rejected:")
    assert swarm.chains[1].height == 0 and gossip.orphan_count == 0


@pytest.mark.parametrize("payload", [b"", b"\x01", b"\x02" + bytes(8), b"\x00" + (5).to_bytes(8, "big"), "text"])
def test_a_bad_peer_state_is_refused_with_a_clear_error(payload):
    world = _world()
    world.due_robots()
    world.observation(0)
    with pytest.raises(CommandError, match="peer state|peer-state"):
        world.apply(0, Command(outbox=(LinkPacket(0, KIND_PEER_STATE, payload, 0),)))


def test_a_robot_cannot_forge_a_link_notice():
    world = _world()
    world.due_robots()
    world.observation(0)
    with pytest.raises(CommandError, match="from the world"):
        world.apply(0, Command(outbox=(LinkPacket(0, KIND_PEER_UP, b"", 0),)))


def test_with_the_radio_model_every_packet_is_radio():
    config = ArenaConfig(robot_count=2, comm_range_m=0.1, seed=3)
    world = World(config, initial_poses={0: (0.9, 1.0, math.pi), 1: (1.0, 1.0, 0.0)})
    assert world.links is None
    _tick(world, {0: [_state(True), (KIND_BLOCK, b"b")]})
    assert world.radio_stats().sent == 2
    assert [p.kind for p in _tick(world)[1]] == [KIND_PEER_STATE, KIND_BLOCK]


def test_bad_peer_settings_name_the_key():
    with pytest.raises(ArenaConfigError, match="peer_model"):
        ArenaConfig(peer_model="wifi")
    with pytest.raises(ArenaConfigError, match="peer_link_lag_s"):
        ArenaConfig(peer_link_lag_s=-1.0)
    with pytest.raises(ArenaConfigError, match="peer_drop"):
        ArenaConfig(peer_drop="never")
    with pytest.raises(ValueError, match="peer_model"):
        ChainBackendConfig(peer_model="wifi")


# -- the robot's side ------------------------------------------------------------------
CONTRACT = DecisionContract(load_artifact("native"))


def _agent_state(rid, tick, phase, start=0, end=1000, awaiting=False):
    return AgentState(robot_id=rid, rule="dmvd", tick=tick, opinion=0, quality=0.5, phase=phase, byzantine=False,
                      byzantine_style=0, phase_start_tick=start, phase_end_tick=end,
                      listen_start_tick=start if phase == DISSEMINATION else None, awaiting_decision=awaiting)


def _backends(n, peer_model="geth", mine_window_s=3.0):
    swarm = make_swarm("poi", n, seed="peers")
    config = ChainBackendConfig(contract_mode="native", robots=n, peer_model=peer_model, mine_window_s=mine_window_s)
    return swarm, [ChainBackend(config, "dmvd", chain, Gossip(chain), CONTRACT, key.to_bytes(), addr, 0)
                   for chain, key, addr in zip(swarm.chains, swarm.keys, swarm.addresses)]


def _peer_states(packets):
    return [bytes(p.payload) for p in packets if p.kind == KIND_PEER_STATE]


def test_the_robot_tells_the_world_its_window_and_its_exploring():
    _, (backend,) = _backends(1)
    dissemination = _agent_state(0, 100, DISSEMINATION, start=100, end=200)
    assert _peer_states(backend.on_dissemination_start(dissemination, 100)) == [
        messages.encode_peer_state(True, 170)]  # the last 3 s: ConnectAndListen
    assert _peer_states(backend.on_step(SimpleNamespace(tick=101, radio=[]), dissemination)) == []
    waiting = _agent_state(0, 201, DISSEMINATION, start=100, end=202, awaiting=True)
    assert _peer_states(backend.on_step(SimpleNamespace(tick=201, radio=[]), waiting)) == []  # listening still
    exploring = _agent_state(0, 205, EXPLORATION, start=205, end=400)
    assert _peer_states(backend.on_exploration_start(exploring, 205)) == [messages.encode_peer_state(False)]


def test_with_the_radio_model_the_robot_sends_no_peer_state():
    _, (backend,) = _backends(1, peer_model="radio")
    dissemination = _agent_state(0, 100, DISSEMINATION, start=100, end=200)
    assert backend.on_dissemination_start(dissemination, 100) == []
    assert backend.on_exploration_start(_agent_state(0, 205, EXPLORATION, start=205), 205) == []


def test_a_new_link_syncs_a_missing_chain_segment():
    swarm, (a, b, c) = _backends(3)
    t = 0
    while a.chain.height < 30:  # a and b seal in turn (the signer limit) while c is away
        t += 1
        for miner, other in ((a, b), (b, a)):
            raw = miner.chain.mine(t)
            if raw:
                other.chain.import_block(raw, t)
    assert c.chain.height == 0
    # the link a-c comes up: the world tells both ends
    inbox = {0: [SimpleNamespace(sender=2, kind=KIND_PEER_UP, payload=b"", stamp_tick=0)],
             2: [SimpleNamespace(sender=0, kind=KIND_PEER_UP, payload=b"", stamp_tick=0)]}
    exploring = {rid: _agent_state(rid, 0, EXPLORATION) for rid in (0, 2)}
    start = (t + 1) * 10  # ticks of 0.1 s after the last block's time
    for tick in range(start, start + 40):
        out = {rid: backend.on_step(SimpleNamespace(tick=tick, radio=inbox[rid]), exploring[rid])
               for rid, backend in ((0, a), (2, c))}
        inbox = {0: [SimpleNamespace(sender=2, kind=p.kind, payload=p.payload, stamp_tick=tick) for p in out[2]],
                 2: [SimpleNamespace(sender=0, kind=p.kind, payload=p.payload, stamp_tick=tick) for p in out[0]]}
        if c.chain.head_hash == a.chain.head_hash:
            break
    assert c.chain.head_hash == a.chain.head_hash and c.chain.height == 30
    assert a.stats.peer_links_up == c.stats.peer_links_up == 1
    assert c.gossip.orphan_count == 0


def test_a_link_notice_with_a_payload_is_ignored():
    _, (backend,) = _backends(1)
    notice = SimpleNamespace(sender=3, kind=KIND_PEER_UP, payload=b"\x01" * 100, stamp_tick=0)
    backend.on_step(SimpleNamespace(tick=1, radio=[notice]), _agent_state(0, 1, EXPLORATION))
    assert backend.stats.bad_peer_notices == 1 and backend.stats.peer_links_up == 0

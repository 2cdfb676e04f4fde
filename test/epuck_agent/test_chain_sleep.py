"""A chain robot that sleeps between its timers and packets runs exactly as one stepped every
tick of its dissemination: same packets sent at the same ticks, same chains, same decisions.

The swarm is the in-process one of ``bench/inprocess.py`` (arena World, Agents, ChainBackends
over poi_chain.testing chains, no ROS); "every tick" is the backend as it was before it could sleep:
``wants_every_tick`` for the whole of every phase that seals, votes or registers.
"""
import argparse
import hashlib
import pathlib
import sys

import pytest

from epuck_agent import behaviour
from epuck_agent.chain_backend import ChainBackend
from poi_chain.engines.pow import PoWEngine
from poi_chain.gossip import Gossip

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "bench"))
import inprocess  # the bench's in-process swarm


def _run(approach, rule, robots, sim_time, profile=None, pow_timing=None):
    args = argparse.Namespace(approach=approach, rule=rule, robots=robots, sim_time=sim_time,
                              seed=7, difficulty=0.52, profile=profile, engines="plan",
                              pow_work_scale=None, peer_model=None, pow_timing=pow_timing)
    world, agents, backends = inprocess.build(args)
    sent = []
    step = behaviour.Agent.step

    def recorded(agent, obs):
        cmd = step(agent, obs)
        sent.extend((obs.tick, agent.config.robot_id, p.kind, hashlib.sha256(p.payload).hexdigest())
                    for p in cmd.outbox)
        return cmd

    behaviour.Agent.step = recorded
    try:
        inprocess.run(world, agents, backends, int(sim_time * 10))
    finally:
        behaviour.Agent.step = step
    return (inprocess.trajectory_digest(world, agents, backends), sent,
            sum(a.steps for a in agents), [b.chain.height for b in backends])


def _every_tick(monkeypatch):
    monkeypatch.setattr(ChainBackend, "wants_every_tick", ChainBackend._every_tick_phase)
    monkeypatch.setattr(ChainBackend, "next_wake_tick", lambda self, state: None)


@pytest.mark.parametrize("approach,rule,profile,sim_time,pow_timing", [("poi", "dc", None, 30.0, None),
                                                                       ("poa", "dmvd", "thesis-code", 30.0, None),
                                                                       ("pow", "dc", None, 60.0, "searched"),
                                                                       ("pow", "dc", None, 60.0, "drawn")])
def test_sleeping_chain_robots_run_as_if_stepped_every_tick(monkeypatch, approach, rule, profile, sim_time,
                                                            pow_timing):
    digest, sent, steps, heights = _run(approach, rule, 12, sim_time, profile, pow_timing)
    with monkeypatch.context() as m:
        _every_tick(m)
        digest_every, sent_every, steps_every, _ = _run(approach, rule, 12, sim_time, profile, pow_timing)
    assert max(heights) >= 1 and len(sent) > 300  # the chains really grew and gossiped
    assert sent == sent_every  # every packet, at the same tick, from the same robot, in order
    assert digest == digest_every
    assert steps < 0.9 * steps_every  # and it sleeps


MUTATIONS = {  # a sleep that is not exact, and the swarm (and PoW timing) whose packets it changes
    "no head re-announcement timer": ("poi", None, Gossip, "next_announce_s", lambda self: None),
    "no round robin for the slept steps": ("poi", None, Gossip, "skip_quiet_steps", lambda self, count: None),
    "PoW: no nonces for the slept steps": ("pow", "searched", PoWEngine, "skip_seals",
                                           lambda self, h, calls, budget: None),
    "PoW drawn: no work spent in the slept steps": ("pow", "drawn", PoWEngine, "skip_spends",
                                                    lambda self, calls, budget: None),
}


@pytest.mark.parametrize("mutation", sorted(MUTATIONS))
def test_the_comparison_catches_a_sleep_that_is_not_exact(monkeypatch, mutation):
    """Each way of sleeping inexactly changes what goes on the air: the comparison above fails."""
    approach, pow_timing, cls, name, broken = MUTATIONS[mutation]
    with monkeypatch.context() as m:
        _every_tick(m)
        _, sent_every, _, _ = _run(approach, "dc", 12, 30.0, pow_timing=pow_timing)
    with monkeypatch.context() as m:
        m.setattr(cls, name, broken)
        _, sent, _, _ = _run(approach, "dc", 12, 30.0, pow_timing=pow_timing)
    assert sent != sent_every


@pytest.mark.parametrize("work_scale,budget,keccaks", [(1, 100, 250), (40, 50 * 40, 10_000), (40, 70, 3)])
def test_pow_look_ahead_seals_the_same_block_with_each_nonce_hashed_once(monkeypatch, work_scale, budget,
                                                                         keccaks):
    """Mining tick by tick, and mining with seals_needed / skip_seals in between (as a sleeping
    robot does), find the same nonce after the same counted keccaks; no nonce is hashed twice."""
    from poi_chain.engines import pow as pow_module
    from poi_chain.testing import make_swarm

    params = {"difficulty": 4096 * work_scale, "work_scale": work_scale, "hash_budget": budget}
    plain = make_swarm("pow", 2, seed="pow-ahead", engine_params=params).chains[0]
    sleepy = make_swarm("pow", 2, seed="pow-ahead", engine_params=params).chains[0]
    raw, calls = None, 0
    while raw is None:
        calls += 1
        raw = plain.mine(1)
    hashed = []
    search = pow_module._search_nonce

    def counted(mining_hash, start, count, target):
        hashed.extend(range(start, start + count))
        return search(mining_hash, start, count, target)

    monkeypatch.setattr(pow_module, "_search_nonce", counted)
    assert sleepy.mine(1) is None or calls == 1  # the first call builds the pending block
    done, sleeps = 1, 0
    raw2 = None
    while raw2 is None:
        n = sleepy.seals_needed(budget, 50, keccaks)
        assert n is not None and 1 <= n <= 51
        sleepy.skip_seals(n - 1, budget)
        sleeps += n > 1
        done += n
        raw2 = sleepy.mine(1)
    assert raw2 == raw and done == calls and calls > 3
    assert sleepy.engine.hashes_tried == plain.engine.hashes_tried
    assert len(hashed) == len(set(hashed))  # each nonce once: ahead, or by the call itself
    assert sleeps >= 1

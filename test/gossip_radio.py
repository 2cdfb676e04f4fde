"""Shared helpers of the gossip tests (test_chain_gossip, test_security_metrics): a simulated lossy,
range-limited broadcast radio between Gossip instances, topologies, and a swarm run over it (no ROS)."""
import random

from poi_chain.genesis import DECISION_CONTRACT_ADDRESS
from poi_chain.gossip import Gossip
from poi_chain.testing import COUNTER_RUNTIME, make_swarm, sign_tx


class Radio:
    """Broadcast to neighbours given by ``links``; each delivery lost with prob ``loss``."""

    def __init__(self, gossips, links, loss=0.0, seed=1):
        self.g = gossips
        self.links = links
        self.loss = loss
        self.rng = random.Random(seed)
        self.sent = 0

    def step(self, now_s):
        inbox = {i: [] for i in range(len(self.g))}
        for i in range(len(self.g)):
            for kind, payload in self.g[i].outgoing(now_s):
                assert len(payload) <= self.g[i].max_payload_bytes
                self.sent += 1
                for j in sorted(self.links[i]):
                    if self.rng.random() >= self.loss:
                        inbox[j].append((i, kind, payload))
        for j in range(len(self.g)):
            for _src, kind, payload in inbox[j]:
                self.g[j].on_packet(kind, payload, now_s)


def full(n):
    return {i: {j for j in range(n) if j != i} for i in range(n)}


def line(n):
    return {i: {j for j in (i - 1, i + 1) if 0 <= j < n} for i in range(n)}


def run(engine, n, links, loss, seconds, seed=1, tx_every=None, dt=0.5, **gossip_kw):
    params = {"difficulty": 4096, "hash_budget": 200} if engine == "pow" else {}
    s = make_swarm(engine, n, seed=f"gossip-{seed}", contract_code=COUNTER_RUNTIME, engine_params=params)
    gossip_kw.setdefault("head_announce_s", 3.0)
    gs = [Gossip(c, **gossip_kw) for c in s.chains]
    radio = Radio(gs, links, loss, seed)
    nonce = [0] * n
    steps = int(seconds / dt)
    for k in range(steps):
        now = k * dt
        if tx_every and k % tx_every == 0 and now < seconds - 20:
            i = (k // tx_every) % n
            raw = sign_tx(s.keys[i], nonce=nonce[i], to=DECISION_CONTRACT_ADDRESS,
                          data=(k + 1).to_bytes(32, "big"), gas=100_000)
            nonce[i] += 1
            gs[i].publish_tx(raw, now)
        if now < seconds - 20:  # stop mining for the last 20 s: let the network settle
            for g in gs:
                raw = g.chain.mine(now, budget=200)
                if raw is not None:
                    g.publish_block(raw)
        radio.step(now)
    return s, gs, radio

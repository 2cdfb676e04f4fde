"""Blockchain decision backend: votes as signed transactions, the opinion from the contract.

Each robot owns a :class:`poi_chain.chain.RobotChain` and a :class:`poi_chain.gossip.Gossip`;
transactions and blocks travel only over the range-filtered radio. No rclpy here: the ROS
glue (certificate request, status topics) lives in :mod:`epuck_agent.chain_adapter`.

Contract ``strobel`` (Strobel et al. 2018): the robot registers its initial opinion once,
asks the contract to apply its rule at the start of each dissemination (``apply_rule``),
votes the colour the contract assigned it — with the assignment's stable block number and
hash, so a vote from another fork is rejected — every ``vote_period_ticks`` while
disseminating (DMVD/DMMD; DC votes once), and at the end of dissemination adopts the
assignment recorded on its own chain. A Byzantine robot votes its fixed colour instead,
which the contract detects (wrong colour) and ignores from then on.

Contract ``native``: one ``publish(opinion, quality)`` per dissemination; at its end the
robot adopts the contract's rule outcome over the swarm-wide current opinions (a view call
on its head).

Sealing: while disseminating (Strobel) or always (``mine_always``).
"""
from __future__ import annotations

import random
from dataclasses import dataclass
from typing import List, Optional

from poi_chain.chain import RobotChain
from poi_chain.contract.client import DecisionContract
from poi_chain.errors import TransactionRejected
from poi_chain.gossip import Gossip

from .command import OutPacket
from .decision import DISSEMINATION, AgentState

# Contract colour encoding (0 = none) and rule numbers (Strobel's).
CONTRACT_COLOUR = {0: 1, 1: 2}  # agent WHITE=0 -> 1, BLACK=1 -> 2
AGENT_COLOUR = {1: 0, 2: 1}
CONTRACT_RULE = {"dmvd": 1, "dc": 2, "dmmd": 3}
QUALITY_SCALE = 10_000


@dataclass(frozen=True)
class ChainBackendConfig:
    contract_mode: str = "strobel"  # strobel | native
    chain_id: int = 1337
    ticks_per_second: int = 10
    vote_period_ticks: int = 5  # Strobel: DMVD/DMMD vote every 5 ticks while disseminating
    mine_always: bool = False  # False: seal only while disseminating (Strobel)
    hash_budget: int = 400  # PoW hashes per tick (the robot's mining power)
    max_fee_per_gas: int = 100 * 10**9
    max_priority_fee_per_gas: int = 10**9


class ChainBackend:
    """A :class:`epuck_agent.decision.DecisionBackend` over a per-robot chain."""

    def __init__(self, config: ChainBackendConfig, rule: str, chain: RobotChain, gossip: Gossip,
                 contract: DecisionContract, private_key: bytes, address: bytes, initial_opinion: int) -> None:
        self.config = config
        self.rule = rule
        self.chain = chain
        self.gossip = gossip
        self.contract = contract
        self.private_key = private_key
        self.address = address
        self.initial_opinion = initial_opinion
        self.txs_sent = 0
        self.tx_errors = 0
        self.sealed: List[bytes] = []  # raw blocks sealed since the adapter last looked
        self._registered = False
        self._next_vote_tick: Optional[int] = None
        self._assignment = None
        self._assignment_at: Optional[bytes] = None

    # -- helpers ---------------------------------------------------------------------
    def _now_s(self, tick: int) -> float:
        return tick / self.config.ticks_per_second

    def _nonce(self) -> int:
        # The state nonce plus my own transactions still waiting in my mempool.
        pending = sum(1 for ptx in self.chain.mempool if ptx.sender == self.address)
        return self.chain.nonce_of(self.address) + pending

    def _send(self, data: bytes, tick: int) -> None:
        raw = self.contract.signed_tx(
            data, nonce=self._nonce(), chain_id=self.config.chain_id, private_key=self.private_key,
            gas=250_000, max_fee_per_gas=self.config.max_fee_per_gas,
            max_priority_fee_per_gas=self.config.max_priority_fee_per_gas)
        try:
            self.gossip.publish_tx(raw, self._now_s(tick))
            self.txs_sent += 1
        except TransactionRejected:
            self.tx_errors += 1  # counted in the chain's tx_rejected_by_rule as well

    def _view(self, data: bytes) -> bytes:
        return self.chain.view_call(self.contract.address_bytes, data, sender=self.address)

    def _assigned_colour(self):
        """My assignment on my current head; a view call (~5 ms of EVM) only when the head moved."""
        head = self.chain.head_hash
        if self._assignment_at != head:
            self._assignment = self.contract.decode_assignment(
                self._view(self.contract.assignment_calldata(self.address)))
            self._assignment_at = head
        return self._assignment

    def _vote(self, state: AgentState, tick: int) -> None:
        assignment = self._assigned_colour()
        if assignment is None or assignment.opinion == 0:
            return  # registration not mined yet
        colour = CONTRACT_COLOUR[state.opinion] if state.byzantine else assignment.opinion
        quality = max(0, min(QUALITY_SCALE, int(round(state.quality * QUALITY_SCALE))))
        self._send(self.contract.vote_calldata(colour, quality, assignment.stable_block, assignment.stable_hash), tick)

    # -- DecisionBackend protocol ----------------------------------------------------
    def on_step(self, obs, agent_state: AgentState) -> List[OutPacket]:
        tick = int(obs.tick)
        now = self._now_s(tick)
        for packet in obs.radio:
            if packet.kind >= 2:  # chain traffic (opinion beacons are kind 1)
                self.gossip.on_packet(packet.kind, packet.payload, now)
        if not self._registered:
            self._registered = True
            if self.config.contract_mode == "strobel":
                self._send(self.contract.register_calldata(CONTRACT_COLOUR[self.initial_opinion]), tick)
        disseminating = agent_state.phase == DISSEMINATION
        if (self.config.contract_mode == "strobel" and disseminating and self._next_vote_tick is not None
                and tick >= self._next_vote_tick):
            self._vote(agent_state, tick)
            self._next_vote_tick = tick + self.config.vote_period_ticks if self.rule != "dc" else None
        if disseminating or self.config.mine_always:
            raw = self.chain.mine(now, self.config.hash_budget)
            if raw is not None:
                self.gossip.publish_block(raw)
                self.sealed.append(raw)
        return [OutPacket(kind, payload) for kind, payload in self.gossip.outgoing(now)]

    def on_dissemination_start(self, agent_state: AgentState, tick: int) -> List[OutPacket]:
        if self.config.contract_mode == "strobel":
            self._send(self.contract.apply_rule_calldata(CONTRACT_RULE[self.rule]), tick)
            self._next_vote_tick = tick + 1  # first vote on the next step, after the rule tx
        else:
            colour = CONTRACT_COLOUR[agent_state.opinion]
            quality = max(0, min(QUALITY_SCALE, int(round(agent_state.quality * QUALITY_SCALE))))
            self._send(self.contract.publish_calldata(colour, quality), tick)
        return []

    def decide(self, agent_state: AgentState, tick: int, rng: random.Random) -> Optional[int]:
        self._next_vote_tick = None
        if self.config.contract_mode == "strobel":
            assignment = self._assigned_colour()
            colour = assignment.opinion if assignment is not None else 0
        else:
            colour = self.contract.decode_ask(self._view(self.contract.ask_calldata(CONTRACT_RULE[self.rule])))
        return AGENT_COLOUR.get(colour)  # None (keep) while the contract has no answer

    def wants_every_tick(self, agent_state: AgentState) -> bool:
        # Sealing and gossip run per tick; an idle explorer only needs its radio.
        return agent_state.phase == DISSEMINATION or self.config.mine_always

    def wake_on_radio(self, agent_state: AgentState) -> bool:
        return True

"""Blockchain decision backend: votes as signed transactions, the opinion from the contract.

Each robot owns a :class:`poi_chain.chain.RobotChain` and a :class:`poi_chain.gossip.Gossip`;
transactions and blocks travel only over the range-filtered radio. No rclpy here: the ROS
glue (certificate request, status topics) lives in :mod:`epuck_agent.chain_adapter`.

Contract ``strobel`` -- the loop of Strobel et al. (2018) and of the thesis (6, appendix):

1. Registration: the robot registers its initial opinion at its first step (on a PoI chain
   with its certificate: ``registration_calldata``). Until every
   robot of the swarm is registered on its own chain (``robot_count == robots``), every robot
   seals and relays in every phase -- the thesis's auxiliary miner that mines "until all
   the robots are registered", played by the swarm itself (deterministic, radio only).
2. Dissemination: the robot votes its *current opinion* with the quality it measured for
   that opinion in the exploration that just ended, referencing its assignment's stable
   block (number, hash): once at the start, then every ``vote_period_ticks`` (DMVD, DMMD;
   DC votes once). Nothing is broadcast before the assignment exists (registration not
   mined yet).
3. Sealing: in the last ``mine_window_s`` seconds of dissemination (Strobel's code: the
   last 30 ticks; 0 = the whole dissemination) and while waiting for the decision, so that
   the votes and the rule call get into blocks before the robot acts on them.
4. Decision: at the end of dissemination the robot sends ``apply_rule(rule, quality)`` with
   its current quality and waits (``decide`` answers :data:`PENDING`) until that
   transaction is on its canonical chain; it then adopts the assignment recorded there. The
   robot keeps its own unmined transactions and puts back any that a re-org or an eviction
   dropped from its mempool (a nonce gap would stall it for ever); there is no time-out
   (moving on without the decision would leave the robot's opinion and its assignment apart,
   and its next votes would flag it Byzantine).
5. Radio: with ``gossip_while_exploring`` False an exploring robot neither takes nor sends
   chain traffic (Strobel's robots drop their peers while exploring); True relays always.
6. Peer model: with ``peer_model: geth`` the chain traffic goes over the world's geth links
   (:mod:`arena_sim.peer_links`), not the radio. The robot tells the world its side of the
   published controller's ``ConnectAndListen`` / ``UpdateNeighbors`` (a ``KIND_PEER_STATE``
   packet at each change: listening, and so adding the disseminating robots it hears, in the
   mining window and while waiting for its decision; off, every peer dropped, when it
   explores; always on until registration ends) and takes whatever its links bring, in any
   phase (a robot that explores may still be linked by a peer that has not dropped it yet).
   A link that comes up (``KIND_PEER_UP``) gets my head block and my pooled transactions, as
   geth's handshake and ``syncTransactions`` do; the peer asks for the ancestors it lacks.

A Byzantine robot votes its fixed colour, which the contract detects (wrong colour) and
ignores from then on. An honest robot whose assignment was moved by a re-org skips its votes
until its next rule call (``votes_skipped``). Qualities go on chain truncated to ``1/quality_steps`` (Strobel's
code: ``(uint)(quality * 100)``), in the contract's fixed point (0..10000).

Contract ``native``: one ``publish(opinion, quality)`` per dissemination; at its end the
robot adopts the contract's rule outcome over the swarm-wide current opinions (a view call
on its head).
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass
from typing import List, Optional

from eth.constants import ZERO_ADDRESS

from poi_chain.chain import RobotChain
from poi_chain.contract import constants as contract_constants
from poi_chain.contract.client import DecisionContract
from poi_chain.errors import NonceGap, TransactionRejected
from poi_chain.gossip import Gossip

from .command import OutPacket
from .config import BLACK, WHITE
from .decision import DISSEMINATION, PENDING, AgentState
from .messages import KIND_PEER_STATE, KIND_PEER_UP, encode_peer_state

# The contract keeps 0 for "no colour", so its colour numbers are not the agent's opinions.
CONTRACT_COLOUR = {WHITE: contract_constants.WHITE, BLACK: contract_constants.BLACK}
AGENT_COLOUR = {contract: agent for agent, contract in CONTRACT_COLOUR.items()}
CONTRACT_RULE = contract_constants.RULES
QUALITY_SCALE = contract_constants.QUALITY_SCALE
MAX_OWN_PENDING = 64  # my unmined transactions; beyond this a robot stops sending (bounded store)
#: my mined transactions kept for a re-org that un-mines them: two parts of a sparse swarm can
#: grow forks for minutes, and the merge takes back hundreds of my transactions at once (seen:
#: 420 in a 10-robot run); my chain's pool re-admits only a nonce window of them, and one lost
#: nonce blocks every later transaction, the rule call too, for ever. ~200 B each: <= ~1 MB.
OWN_KEPT_MINED = 4096
#: my pooled transactions are announced again this often (geth announces its pool to every new
#: peer): a neighbour met after a partition has never seen them, and only its blocks can mine
#: them; the lowest nonces first, in the relayed-transaction turn
OWN_RESEND_S = 10.0
OWN_RESEND_MAX = MAX_OWN_PENDING
#: how far a sealing PoW robot searches nonces ahead to sleep through the ticks that find none:
#: at most this many ticks, and this many new keccaks a step (~0.4 ms; wasted if a new head
#: comes first)
SEAL_AHEAD_TICKS = 50
SEAL_AHEAD_KECCAKS = 500
PEER_MODELS = ("radio", "geth")  # arena_sim.peer_links.PEER_MODELS


def _first_tick_when(due, estimate_s: float, ticks_per_second: float) -> int:
    """The first tick whose time (``tick / ticks_per_second``, as the steps compute it) makes
    ``due(now_s)`` true, for a ``due`` that stays true once true, found from about
    ``estimate_s``: the very comparison the step makes, so no rounding can move the wake."""
    t = max(0, math.floor(estimate_s * ticks_per_second) - 1)
    while not due(t / ticks_per_second):
        t += 1
    return t


def engine_settings(engine_name: str, p) -> dict:
    """The consensus engine's settings from a robot's ``chain_*`` parameters (and ``robots``);
    the robot's own key, certificate or coinbase are the caller's to add."""
    if engine_name == "poi":
        return {"n": int(p["robots"]), "min_gap_s": int(p["chain_block_period_s"]),
                "signer_limit": bool(p["chain_signer_limit"]), "offset_rule": str(p["chain_poi_offset_rule"])}
    if engine_name == "poa":
        return {"period_s": int(p["chain_block_period_s"])}
    if engine_name == "pow":
        # difficulty and every robot's hash budget scale by one factor: same chance per tick
        # robots of runs made before the key existed searched their solutions
        return {"difficulty": int(p["chain_pow_difficulty"]), "work_scale": int(p["chain_pow_work_scale"]),
                "timing": str(p.get("chain_pow_timing", "searched"))}
    return {}


@dataclass(frozen=True)
class ChainBackendConfig:
    contract_mode: str = "strobel"  # strobel | native
    chain_id: int = 1337
    robots: int = 10  # swarm size: registration ends when this many are registered
    ticks_per_second: int = 10
    vote_period_ticks: int = 5  # Strobel: DMVD/DMMD vote every 5 ticks while disseminating
    mine_always: bool = False  # seal in every phase
    mine_window_s: float = 0.0  # seal in the last N s of dissemination; 0 = whole dissemination
    gossip_while_exploring: bool = True  # False: explorers drop chain traffic (Strobel's code)
    quality_steps: int = QUALITY_SCALE  # on-chain quality resolution (Strobel's code: 100)
    hash_budget: int = 400  # PoW hashes per tick (the robot's mining power)
    peer_model: str = "radio"  # radio: chain traffic over the radio; geth: over the world's peer links
    max_fee_per_gas: int = 100 * 10**9
    max_priority_fee_per_gas: int = 10**9

    @classmethod
    def from_parameters(cls, p, *, ticks_per_second: int, chain_id: Optional[int] = None) -> "ChainBackendConfig":
        """From a robot's node parameters (a run plan's robot entry); ``chain_id`` overrides
        ``p["chain_id"]``."""
        return cls(
            contract_mode=p["contract"], chain_id=int(p["chain_id"] if chain_id is None else chain_id),
            robots=int(p["robots"]), ticks_per_second=int(ticks_per_second),
            vote_period_ticks=int(p["chain_vote_period_ticks"]), mine_always=bool(p["chain_mine_always"]),
            mine_window_s=float(p["chain_mine_window_s"]),
            gossip_while_exploring=bool(p["chain_gossip_while_exploring"]),
            quality_steps=int(p["chain_quality_steps"]), hash_budget=int(p["chain_hash_budget"]),
            peer_model=str(p.get("chain_peer_model", "radio")))

    def __post_init__(self) -> None:
        if self.contract_mode not in ("strobel", "native", "economy"):
            raise ValueError(f"contract_mode must be strobel, native or economy, got {self.contract_mode!r}")
        if not 1 <= self.quality_steps <= QUALITY_SCALE or QUALITY_SCALE % self.quality_steps:
            raise ValueError(f"quality_steps must divide {QUALITY_SCALE}, got {self.quality_steps!r}")
        if self.mine_window_s < 0:
            raise ValueError(f"mine_window_s must be >= 0, got {self.mine_window_s!r}")
        if self.peer_model not in PEER_MODELS:
            raise ValueError(f"peer_model must be one of {', '.join(PEER_MODELS)}, got {self.peer_model!r}")


@dataclass
class BackendStats:
    """What a chain robot's decision side counts (its chain's own counters: ChainStats)."""
    txs_sent: int = 0
    tx_errors: int = 0  # my transactions my own chain refused
    votes_sent: int = 0
    votes_skipped: int = 0  # honest votes not sent: my chain assigns me another colour (re-org)
    decision_wait_ticks: int = 0  # steps spent waiting for my rule call to be mined
    own_txs_restored: int = 0  # my dropped transactions put back into my mempool
    own_txs_unrestorable: int = 0
    own_txs_reannounced: int = 0
    txs_held_back: int = 0  # transactions not sent: MAX_OWN_PENDING of mine unmined
    sync_wait_ticks: int = 0  # a rejoining robot's steps before its chain caught up
    peer_links_up: int = 0  # geth peer model: links that came up (the world's notices)
    bad_peer_notices: int = 0  # link notices with a payload (the world sends none): ignored


class ChainBackend:
    """A :class:`epuck_agent.decision.DecisionBackend` over a per-robot chain."""

    #: opinions travel as votes on chain, not as radio beacons (they would only wake neighbours)
    uses_opinion_beacons = False
    #: an idle step is not a no-op: a disconnected explorer drops the packets the step takes,
    #: so the ticks it is stepped at change what it hears; it keeps being woken by all eight
    #: proximity sensors
    idle_steps_are_no_ops = False

    def __init__(self, config: ChainBackendConfig, rule: str, chain: RobotChain, gossip: Gossip,
                 contract: DecisionContract, private_key: bytes, address: bytes, initial_opinion: int,
                 attack=None) -> None:
        self.config = config
        self.rule = rule
        self.chain = chain
        self.gossip = gossip
        self.contract = contract
        self.private_key = private_key
        self.address = address
        self.initial_opinion = initial_opinion
        #: an attacker strategy of :mod:`epuck_agent.attacks` (None: an honest chain robot)
        self.attack = attack
        self._voted_at: Optional[int] = None
        self.stats = BackendStats()
        self._own: dict = {}  # nonce -> signed bytes of my unmined and recently mined transactions
        self._own_next = 0  # one past the highest nonce I signed
        self._last_resend_s: Optional[float] = None
        self.sealed: List[bytes] = []  # raw blocks sealed since the adapter last looked
        self._register_sent = False
        self._voters_certified: Optional[bool] = None  # the contract's controller is set (read once)
        self._registration_done = config.contract_mode != "strobel"
        self._next_vote_tick: Optional[int] = None
        self._rule_nonce: Optional[int] = None  # nonce of my apply_rule tx while waiting for it
        self._rule_quality = 0
        self._registration_checked_at: Optional[bytes] = None
        self._assignment = None
        self._assignment_at: Optional[bytes] = None
        self._window_ticks = int(round(config.mine_window_s * config.ticks_per_second))
        #: a robot restarted mid-run (the adapter's ``rejoin``) sends and seals nothing of its
        #: own until its chain has caught up from a neighbour's blocks: a block sealed on its
        #: bare genesis would be a second block at a height its earlier life sealed
        #: (equivocation), and a transaction signed there would reuse a nonce already mined
        self.awaiting_sync = False
        #: my last step changed nothing and left nothing to send: until a packet or one of my
        #: timers (:meth:`next_wake_tick`) the steps I would get every tick are no-ops
        self._quiet = False
        self._slept_every_tick = False  # next_wake_tick let me sleep through an every-tick phase
        self._seals_in: Optional[int] = None  # which of my next mine() calls seals (PoW)
        self._last_step_tick: Optional[int] = None
        self._geth = config.peer_model == "geth"
        self._peer_sent = (False, 0)  # the peer state the world has from me (it starts off)
        self._peer_joined = False  # a link came up: announce my transactions at this step

    # -- helpers ---------------------------------------------------------------------
    def _now_s(self, tick: int) -> float:
        return tick / self.config.ticks_per_second

    def _nonce(self) -> int:
        """Next nonce: after my own unmined transactions, never below my state nonce."""
        state = self.chain.nonce_of(self.address)
        return max(state, self._own_next)

    def _restore_own(self, now_s: float) -> None:
        """Keep my own unmined transactions in my mempool (geth's local-transaction journal).

        A re-org or an eviction can drop one of them; every later one then waits behind the
        gap for ever and the robot's rule call is never mined. Re-adding the signed bytes,
        in nonce order, closes the gap; mined ones are kept (``OWN_KEPT_MINED``) in case a
        re-org takes them back. ``_own`` is keyed by nonce in increasing insertion order."""
        if not self._own:
            return
        state = self.chain.nonce_of(self.address)
        while self._own and next(iter(self._own)) < state - OWN_KEPT_MINED:
            del self._own[next(iter(self._own))]
        if state >= self._own_next:
            return  # all mined
        pooled = {ptx.nonce for ptx in self.chain.mempool if ptx.sender == self.address}
        for nonce in range(state, self._own_next):
            if nonce not in pooled and nonce in self._own:
                try:
                    self.gossip.publish_tx(self._own[nonce], now_s)
                    self.stats.own_txs_restored += 1
                except NonceGap:
                    break  # beyond my chain's nonce window: the rest follow as these are mined
                except TransactionRejected:
                    self.stats.own_txs_unrestorable += 1

    def _resend_due(self, now_s: float) -> bool:
        return self._last_resend_s is None or not now_s - self._last_resend_s < OWN_RESEND_S

    def _reannounce_own(self, now_s: float) -> None:
        if not (self._resend_due(now_s) or self._peer_joined):
            return
        self._peer_joined = False
        self._last_resend_s = now_s
        pooled = sorted((ptx.nonce, ptx.tx_hash) for ptx in self.chain.mempool if ptx.sender == self.address)
        for nonce, _ in pooled[:OWN_RESEND_MAX]:
            raw = self._own.get(nonce)
            if raw is not None and self.gossip.reannounce_tx(raw):
                self.stats.own_txs_reannounced += 1

    def _unmined_own(self) -> int:
        return max(0, self._own_next - self.chain.nonce_of(self.address))

    def _send(self, data: bytes, tick: int, to="self", value: int = 0, gas: int = 250_000) -> Optional[int]:
        """Sign and publish a contract call (or, with ``to``, a transfer); returns its nonce
        (None if my chain refused it)."""
        self._quiet = False  # what I send goes out at my next step
        if self.awaiting_sync:
            return None  # my nonce is not known before my chain has caught up
        if self._unmined_own() >= MAX_OWN_PENDING:
            self.stats.txs_held_back += 1  # my chain is not mining my transactions: do not pile up more
            return None
        nonce = self._nonce()
        raw = self.contract.signed_tx(
            data, nonce=nonce, chain_id=self.config.chain_id, private_key=self.private_key,
            gas=gas, to=to, value=value, max_fee_per_gas=self.config.max_fee_per_gas,
            max_priority_fee_per_gas=self.config.max_priority_fee_per_gas)
        try:
            self.gossip.publish_tx(raw, self._now_s(tick))
        except TransactionRejected:
            self.stats.tx_errors += 1  # counted in the chain's tx_rejected_by_rule as well
            return None
        self.stats.txs_sent += 1
        self._own[nonce] = raw
        self._own_next = nonce + 1
        return nonce

    send_call = _send  # for the attacker strategies

    def vote_due(self, agent_state: AgentState, tick: int) -> bool:
        """Whether I sent (or tried to send) my own vote in this step."""
        return self._voted_at == tick

    def _caught_up(self) -> bool:
        """A rejoining robot's chain holds a neighbour's blocks and no orphan waits for an
        ancestor; then it carries on, registering only if its earlier life had not."""
        if self.chain.height == 0 or self.gossip.orphan_count:
            return False
        self.awaiting_sync = False
        if self.config.contract_mode == "strobel":
            assignment = self._assigned()
            self._register_sent = assignment is not None and assignment.opinion != 0
        return True

    def _view(self, data: bytes, *, as_me: bool = True) -> bytes:
        """A read of the contract at my head; ``as_me=False`` for getters that do not look at
        the caller (robots in one process then share one answer per head)."""
        sender = self.address if as_me else ZERO_ADDRESS
        return self.chain.view_call(self.contract.address_bytes, data, sender=sender)

    def flagged_byzantine(self, robot: bytes) -> bool:
        """Whether the contract at my head flags ``robot`` Byzantine (the native contract never does)."""
        return bool(self.contract.decode_is_byzantine(
            self._view(self.contract.is_byzantine_calldata(robot), as_me=False)))

    def on_chain_quality(self, quality: float) -> int:
        """Quality in the contract's fixed point, truncated to ``1/quality_steps``."""
        steps = self.config.quality_steps
        q = min(1.0, max(0.0, float(quality)))
        return int(q * steps) * (QUALITY_SCALE // steps)

    def _stored(self, slot: int) -> int:
        """A word of the decision contract's storage at my head."""
        return self.chain.storage_of(self.contract.address_bytes, slot)

    def _assigned(self):
        """My assignment on my current head: what the contract's ``assignment`` getter returns,
        read from its storage (an EVM call costs ~5 ms), again only when the head moved."""
        head = self.chain.head_hash
        if self._assignment_at != head:
            self._assignment = self.contract.assignment_from_storage(self._stored, self.address)
            self._assignment_at = head
        return self._assignment

    def registration_calldata(self, colour: int) -> bytes:
        """register(colour), or register_certified(colour, my certificate) when the contract on
        my chain admits voters by the controller's certificate (Proof of Identity). A sender
        other than me presenting my certificate (a Sybil identity) is refused by the contract."""
        if self._voters_certified is None:
            self._voters_certified = self.contract.decode_controller(
                self._view(self.contract.controller_calldata(), as_me=False)) is not None
        certificate = getattr(self.chain.engine, "certificate", None)
        if self._voters_certified and certificate is not None:
            return self.contract.register_certified_calldata(colour, certificate)
        return self.contract.register_calldata(colour)  # refused (18) on a certified chain

    def registered_voters(self) -> int:
        """Identities registered in the contract at my head (a Sybil's too, where it can);
        0 with the native contract, which has no registration."""
        if self.config.contract_mode != "strobel":
            return 0
        return self.contract.robot_count_from_storage(self._stored)

    def _check_registration(self) -> None:
        if self._registration_done:
            return
        head = self.chain.head_hash
        if self._registration_checked_at == head:
            return
        self._registration_checked_at = head
        self._registration_done = self.registered_voters() >= self.config.robots

    def _vote(self, state: AgentState, tick: int) -> None:
        assignment = self._assigned()
        if assignment is None or assignment.opinion == 0:
            return  # my registration is not on my chain yet: nothing to reference
        colour = CONTRACT_COLOUR[state.opinion]
        if colour != assignment.opinion and not state.byzantine:
            # a re-org moved my rule call: voting my opinion would flag me, voting the new
            # colour would carry a quality measured for another colour -- skip until my next rule
            self.stats.votes_skipped += 1
            return
        quality = self.on_chain_quality(state.quality)
        if self._send(self.contract.vote_calldata(colour, quality, assignment.stable_block,
                                                  assignment.stable_hash), tick) is not None:
            self.stats.votes_sent += 1

    def _sealing(self, state: AgentState) -> bool:
        if self.attack is not None and self.attack.mines_always:
            return True
        if self.config.mine_always or not self._registration_done:
            return True
        if state.phase != DISSEMINATION:
            return False
        if state.awaiting_decision or self._window_ticks == 0:
            return True
        return state.tick >= state.phase_end_tick - self._window_ticks

    def _connected(self, state: AgentState) -> bool:
        return (self._geth or self.config.gossip_while_exploring or state.phase == DISSEMINATION
                or self.config.mine_always or not self._registration_done)

    def _peer_state(self, state: AgentState) -> tuple:
        """(on, listening from tick): what the published controller does in this phase."""
        if (self.attack is not None and self.attack.mines_always) or self.config.mine_always \
                or not self._registration_done:
            return True, 0
        if state.phase != DISSEMINATION:
            return False, 0  # exploring: UpdateNeighbors({}) and my board shows 5
        if state.awaiting_decision or self._window_ticks == 0:
            return True, state.phase_start_tick
        return True, max(state.phase_start_tick, state.phase_end_tick - self._window_ticks)

    def _peer_packets(self, state: AgentState) -> List[OutPacket]:
        """My peer state for the world when it changed (geth peer model; else nothing)."""
        if not self._geth:
            return []
        on, start = self._peer_state(state)
        last_on, last_start = self._peer_sent
        tick = int(state.tick)
        if on == last_on and (start == last_start or (on and last_start <= tick and start <= tick)):
            return []  # the same, or listening already either way
        self._peer_sent = (on, start)
        return [OutPacket(KIND_PEER_STATE, encode_peer_state(on, start))]

    def _on_peer_up(self, packet) -> None:
        if len(packet.payload):
            self.stats.bad_peer_notices += 1
            return
        self.stats.peer_links_up += 1
        self.gossip.announce_head()
        self._peer_joined = True

    def _activity(self) -> tuple:
        """What a step that did something changes (a step that changes none of it was quiet)."""
        st = self.stats
        return self.chain.head_hash, st.txs_sent, st.own_txs_restored, st.own_txs_reannounced

    # -- DecisionBackend protocol ----------------------------------------------------
    def on_step(self, obs, agent_state: AgentState) -> List[OutPacket]:
        tick = int(obs.tick)
        now = self._now_s(tick)
        if self._slept_every_tick:  # the steps I slept through would have been connected no-ops
            skipped = tick - self._last_step_tick - 1
            self.gossip.skip_quiet_steps(skipped)
            if self._seals_in is not None:  # ... each sealing nothing (seals_needed said so)
                self.chain.skip_seals(skipped, self.config.hash_budget)
            self._slept_every_tick = False
        self._seals_in = None
        self._last_step_tick = tick
        self._quiet = False
        before = self._activity()
        connected = self._connected(agent_state)
        if connected:
            for packet in obs.radio:
                if self._geth and packet.kind == KIND_PEER_UP:
                    self._on_peer_up(packet)
                elif packet.kind >= 2:  # chain traffic (opinion beacons are kind 1)
                    self.gossip.on_packet(packet.kind, packet.payload, now, sender=packet.sender)
        if self.awaiting_sync and not self._caught_up():
            self.stats.sync_wait_ticks += 1  # listen, relay and request ancestors only
            return ([OutPacket(kind, payload) for kind, payload in self.gossip.outgoing(now)]
                    + self._peer_packets(agent_state))
        self._restore_own(now)
        if self.config.contract_mode == "strobel":
            if not self._register_sent:
                self._register_sent = True
                self._send(self.registration_calldata(CONTRACT_COLOUR[self.initial_opinion]), tick)
            self._check_registration()
            if (agent_state.phase == DISSEMINATION and not agent_state.awaiting_decision
                    and self._next_vote_tick is not None and tick >= self._next_vote_tick):
                self._vote(agent_state, tick)
                self._voted_at = tick
                self._next_vote_tick = tick + self.config.vote_period_ticks if self.rule != "dc" else None
        if self.attack is not None:
            self.attack.on_step(self, agent_state, tick)
        sealing = self._sealing(agent_state)
        raw = None
        if sealing:
            raw = self.chain.mine(now, self.config.hash_budget)
            if raw is not None:
                if self.attack is None or not self.attack.on_sealed(raw, now):  # a withheld block stays off the radio
                    self.gossip.publish_block(raw)
                self.sealed.append(raw)
        if not connected:
            return []  # my own transactions and blocks wait in my chain until I listen again
        self._reannounce_own(now)
        out = [OutPacket(kind, payload) for kind, payload in self.gossip.outgoing(now)]
        out += self._peer_packets(agent_state)
        unchanged = before == self._activity()
        self._quiet = (unchanged and not out and raw is None and self.attack is None
                       and self.gossip.quiet())
        if self._quiet and sealing and self.chain.slot_wait_s() is None:
            self._seals_in = self.chain.seals_needed(self.config.hash_budget, SEAL_AHEAD_TICKS,
                                                     SEAL_AHEAD_KECCAKS)
            self._quiet = self._seals_in is not None
        return out

    def on_dissemination_start(self, agent_state: AgentState, tick: int) -> List[OutPacket]:
        if self.config.contract_mode == "strobel":
            self._next_vote_tick = tick  # the first vote goes out in this very step
        else:
            colour = CONTRACT_COLOUR[agent_state.opinion]
            self._send(self.contract.publish_calldata(colour, self.on_chain_quality(agent_state.quality)), tick)
        return self._peer_packets(agent_state)

    def on_exploration_start(self, agent_state: AgentState, tick: int) -> List[OutPacket]:
        """I have my decision and explore: the controller drops every peer (geth peer model)."""
        return self._peer_packets(agent_state)

    def decide(self, agent_state: AgentState, tick: int, rng: random.Random):
        self._next_vote_tick = None
        if self.config.contract_mode != "strobel":
            colour = self.contract.decode_ask(self._view(self.contract.ask_calldata(CONTRACT_RULE[self.rule])))
            return AGENT_COLOUR.get(colour)  # None (keep) while the contract has no answer
        if self._rule_nonce is None:
            assignment = self._assigned()
            if assignment is None or assignment.opinion == 0:
                return None  # not registered on my chain yet: nothing to apply a rule to
            self._rule_quality = self.on_chain_quality(agent_state.quality)
            self._rule_nonce = self._send(self._rule_call(), tick)
            return None if self._rule_nonce is None else PENDING
        if self.chain.nonce_of(self.address) > self._rule_nonce:  # my rule call is on my canonical chain
            self._rule_nonce = None
            assignment = self._assigned()
            return AGENT_COLOUR.get(assignment.opinion if assignment is not None else 0)
        self.stats.decision_wait_ticks += 1
        return PENDING

    def _rule_call(self) -> bytes:
        return self.contract.apply_rule_calldata(CONTRACT_RULE[self.rule], self._rule_quality)

    def _every_tick_phase(self, agent_state: AgentState) -> bool:
        # Sealing and votes run per tick while disseminating; an idle explorer only needs its radio.
        return (agent_state.phase == DISSEMINATION or self.config.mine_always or not self._registration_done
                or (self.attack is not None and self.attack.mines_always))

    def wants_every_tick(self, agent_state: AgentState) -> bool:
        return self._every_tick_phase(agent_state) and not self._quiet

    def next_wake_tick(self, agent_state: AgentState) -> Optional[int]:
        """After a quiet step in an every-tick phase: the first tick at which a step would do
        something without a packet -- my next vote, the mining window opening, my slot on
        this head, re-announcing my transactions or the head. Until then (or a packet, or the
        agent's own phase and walk ticks) every step would be a no-op, so sleeping keeps the
        run identical. None outside such phases: the agent's own schedule stands."""
        if not (self._quiet and self._every_tick_phase(agent_state)):
            return None
        tick = int(agent_state.tick)
        tps = self.config.ticks_per_second
        due = []
        if (self.config.contract_mode == "strobel" and agent_state.phase == DISSEMINATION
                and not agent_state.awaiting_decision and self._next_vote_tick is not None):
            due.append(self._next_vote_tick)
        if self._sealing(agent_state):
            slot = self.chain.slot_wait_s()
            if slot is not None:
                due.append(_first_tick_when(lambda now: not now < slot, slot, tps))  # RobotChain.mine
            elif self._seals_in is not None:
                due.append(tick + self._seals_in)
            else:  # sealing began with this step's phase change: mine at the next
                return tick + 1
        elif agent_state.phase == DISSEMINATION and not agent_state.awaiting_decision:
            due.append(agent_state.phase_end_tick - self._window_ticks)  # my mining window opens
        # _last_resend_s is set by every connected step (_reannounce_own)
        due.append(_first_tick_when(self._resend_due, self._last_resend_s + OWN_RESEND_S, tps))
        announce = self.gossip.next_announce_s()
        if announce is not None:
            due.append(_first_tick_when(self.gossip.announce_due, announce, tps))
        self._slept_every_tick = True
        return max(tick + 1, min(due))

    def wake_on_radio(self, agent_state: AgentState) -> bool:
        return self._connected(agent_state)

"""ROS glue of the blockchain backend: keys, genesis, certificate, status topics.

The robot's key comes from a key file (``robot_key_file``, mode 0600, written by the runner
from the sweep's secret), the genesis accounts from ``robot_addresses`` and, for PoI, the
controller from ``controller_address``: configuration, never an unauthenticated answer on
the ROS graph.  At start a PoI robot asks the controller for a certificate, proving
possession of its own key; PoW and PoA robots need none. The robot says "I am up" to the
arena only once its chain is ready.  A malformed or forged revocation list on
``/swarm_controller/revocations`` is counted (``bad_revocation_lists``) and ignored.
"""
from __future__ import annotations

import time
from typing import Optional

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from poi_chain.chain import RobotChain
from poi_chain.contract.client import DecisionContract, swarm_genesis
from poi_chain.contract.economy import EconomyContract
from poi_chain.engines import make_engine
from poi_chain.genesis import DEFAULT_CHAIN_ID
from poi_chain.gossip import Gossip
from poi_chain.keys import address_of
from poi_interfaces.msg import ChainStatus, EquivocationEvidence, RevocationList, SealedBlock
from poi_interfaces.srv import Sign

from .attacks import SelfCertifiedPoIEngine, WithholdingGossip, attack_of_style, make_attack
from .chain_backend import ChainBackend, ChainBackendConfig, engine_settings
from .clocks import steady_clock
from .decision import AgentState
from .economy_backend import ECONOMY_PARAMETERS, EconomyDecisionBackend, EconomyEstimateBackend, economy_params
from .rng import STREAM_ESTIMATE, make_rng

STATUS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: the blocks a robot seals: kept for late subscribers (a chain-rpc --live follower that attaches
#: after the first blocks, a follower whose subscription matched late), the last SEALED_HISTORY
SEALED_HISTORY = 100
SEALED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=SEALED_HISTORY, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
CHAIN_PARAMETERS = {
    "contract": "strobel",
    "robots": 10,
    "chain_id": DEFAULT_CHAIN_ID,
    "chain_pow_difficulty": 400_000,
    "chain_pow_work_scale": 40,  # PoW difficulty and hash budgets divided by this (poi_chain.engines.pow)
    "chain_pow_timing": "drawn",  # searched | drawn: how a PoW miner finds its solution's tick (poi_chain.engines.pow)
    "chain_hash_budget": 400,
    "chain_block_period_s": 1,
    "chain_mine_always": False,
    "chain_vote_period_ticks": 5,
    "chain_mine_window_s": 30.0,
    "chain_gossip_while_exploring": True,
    "chain_quality_steps": 10_000,
    "chain_signer_limit": True,  # PoI: a signer seals at most one of floor(N/2)+1 blocks
    "chain_poi_offset_rule": "exact",  # PoI slot: exact | thesis_code (poi_chain.engines.poi.OFFSET_RULES)
    "chain_sybil_identities": 5,  # style-8 attackers: fresh identities voting with them
    "chain_peer_model": "radio",  # radio | geth: chain traffic over the arena's peer links (arena_sim.peer_links)
    **ECONOMY_PARAMETERS,  # the token economy (contract "economy"), Strobel's defaults
}


#: equivocation evidence for the swarm controller (see poi_chain.evidence)
EVIDENCE_TOPIC = "/swarm_controller/evidence"
EVIDENCE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)

MAX_ENROLL_ATTEMPTS = 64  # nonces robot-<id>-1 .. -64: bounded, whatever the controller answers
ENROLL_RETRY_S = 3.0  # wall seconds before an unanswered enrollment request is sent again
SIGN_GRACE_S = 0.5  # wall seconds between the sign service showing up and the first request
CLOCK_NOT_READY_RETRY_S = 0.5  # wall seconds before asking a controller that has no clock yet again


class IdentityConfigError(ValueError):
    """The robot's key file, the swarm's addresses or the controller address are missing or bad."""


def declare_identity(node) -> dict:
    """``robot_key_file`` (path), ``robot_addresses`` (0x strings, genesis order) and
    ``controller_address`` (0x string; PoI only) -> ``{"key", "addresses", "controller"}``."""
    from rclpy.exceptions import ParameterUninitializedException
    from rclpy.parameter import Parameter

    from swarm_controller.keystore import KeyFileError, load_key
    from swarm_controller.request import parse_address

    key_file = node.declare_parameter("robot_key_file", "").value
    controller = node.declare_parameter("controller_address", "").value
    node.declare_parameter("robot_addresses", Parameter.Type.STRING_ARRAY)
    try:
        addresses = list(node.get_parameter("robot_addresses").value or [])
    except ParameterUninitializedException:
        addresses = []
    if not key_file:
        raise IdentityConfigError("robot_key_file is not set: robot keys come from the sweep's "
                                  "secret (DIR/secret.key), never from the seed")
    try:
        key = load_key(key_file)
        return {"key": key, "addresses": tuple(parse_address(a) for a in addresses),
                "controller": parse_address(controller) if controller else None}
    except (KeyFileError, ValueError) as exc:
        raise IdentityConfigError(f"robot identity: {exc}") from None


class ChainAdapter:
    """DecisionBackend for the agent; delegates to :class:`ChainBackend` once the chain exists."""

    uses_opinion_beacons = ChainBackend.uses_opinion_beacons
    idle_steps_are_no_ops = ChainBackend.idle_steps_are_no_ops

    def __init__(self, node, agent_config, exec_cache=None) -> None:
        self.node = node
        self.agent_config = agent_config
        self.exec_cache = exec_cache
        self.p = {name: node.declare_parameter(name, default).value for name, default in CHAIN_PARAMETERS.items()}
        #: started again during a run (the runner sets it): catch up before sealing or sending
        self.rejoin = bool(node.declare_parameter("rejoin", False).value)
        #: the chain attack of this robot's Byzantine style (epuck_agent.attacks), and its coalition
        self.attack_name = attack_of_style(agent_config.byzantine_style) if agent_config.byzantine else "none"
        self.coalition_ids = _declare_int_array(node, "chain_coalition")
        self.engine_name = node.approach if hasattr(node, "approach") else node.get_parameter("approach").value
        identity = declare_identity(node)
        self.key = identity["key"]
        self.address = address_of(self.key)
        self.swarm_addresses = identity["addresses"]
        self.controller_address = identity["controller"]
        if self.address not in self.swarm_addresses:
            raise IdentityConfigError(f"robot_addresses does not list this robot's key 0x{self.address.hex()}")
        if self.engine_name == "poi" and self.controller_address is None:
            raise IdentityConfigError("controller_address is not set: a PoI genesis names its controller")
        #: revocation-list messages refused (malformed, forged, other chain)
        self.bad_revocation_lists = 0
        self._early_revocations: Optional[bytes] = None
        self.inner: Optional[ChainBackend] = None
        self.chain: Optional[RobotChain] = None
        self._last_status = None
        rid = agent_config.robot_id
        self.status_pub = node.create_publisher(ChainStatus, f"/epuck_{rid}/chain/status", STATUS_QOS)
        self.sealed_pub = node.create_publisher(SealedBlock, f"/epuck_{rid}/chain/sealed", SEALED_QOS)
        self.evidence_pub = node.create_publisher(EquivocationEvidence, EVIDENCE_TOPIC, EVIDENCE_QOS)
        if self.engine_name == "poi" and self.attack_name == "selfish_uncertified":
            self._build(controller=self.controller_address, certificate=None)  # no enrollment: no certificate
        elif self.engine_name == "poi":
            node.create_subscription(RevocationList, "/swarm_controller/revocations", self._on_revocations, LATCHED_QOS)
            self._sign_client = node.create_client(Sign, "/swarm_controller/sign")
            #: a rejoining robot's request carries the simulated time of the running arena
            #: (the controller refuses a stale timestamp): /clock, or the tick the arena waits
            #: for while it waits (then /clock stands still); at the start of a run that is 0
            self._clock_s: Optional[int] = None if self.rejoin else 0
            if self.rejoin:
                from rosgraph_msgs.msg import Clock

                node.create_subscription(Clock, "/clock", self._on_clock, 10)
            self._timer = node.create_timer(0.05, self._enroll_step, clock=steady_clock())
            self._enroll_state = "want_sign"
            self._sign_ready_at = None
            self._future = None
            self._sent_at = 0.0
            self._retry_at = 0.0
            self._attempt = 0
        else:
            self._build(controller=None, certificate=None)

    @property
    def ready(self) -> bool:
        return self.inner is not None

    # -- start-up ----------------------------------------------------------------------
    def _enroll_step(self) -> None:
        """Poll-driven enrollment: never blocks the executor (call_async + done checks).

        A service response sent before the server has matched the client's reader is lost
        (seen with 20 robots enrolling at once), so an unanswered request is sent again; the
        controller answers it with the certificate it already issued (same serial), so a
        lost answer changes nothing.  Sign is first sent a moment after the service shows up,
        which makes a lost answer rare.
        """
        from swarm_controller.request import make_sign_request

        now = time.monotonic()
        if self._future is not None and not self._future.done():
            if now - self._sent_at < ENROLL_RETRY_S:
                return
            self._future = None  # unanswered: ask again
            self._enroll_state = "want_sign"
        if self._enroll_state == "want_sign":
            if self.rejoin:
                seen = getattr(self.node, "latest_tick_seen", None)
                if seen is not None:
                    self._clock_s = max(self._clock_s or 0, seen // self.agent_config.ticks_per_second)
            if not self._sign_client.service_is_ready() or self._clock_s is None:
                return
            if self._sign_ready_at is None:
                self._sign_ready_at = now
            if now - self._sign_ready_at < SIGN_GRACE_S or now < self._retry_at:
                return
            self._attempt += 1
            req = make_sign_request(self.key, int(self.p["chain_id"]), timestamp=self._clock_s,
                                    nonce=f"robot-{self.agent_config.robot_id}-{self._attempt}", token="")
            self._future = self._sign_client.call_async(Sign.Request(**req.to_dict()))
            self._sent_at = now
            self._enroll_state = "sign_requested"
        elif self._enroll_state == "sign_requested":
            res = self._future.result()
            if not res.ok and res.error.startswith("replayed nonce") and self._attempt < MAX_ENROLL_ATTEMPTS:
                # an earlier life of this robot (restarted mid-run) used this nonce: count on
                self._future = None
                self._enroll_state = "want_sign"
                return
            if not res.ok and res.error.startswith("clock not ready") and self._attempt < MAX_ENROLL_ATTEMPTS:
                # a controller restarted mid-run that has not heard /clock yet: ask again soon
                self._future = None
                self._enroll_state = "want_sign"
                self._retry_at = now + CLOCK_NOT_READY_RETRY_S
                return
            self._timer.cancel()
            if not res.ok:
                self.node.get_logger().error(f"enrollment refused: {res.error}")
                raise RuntimeError(f"robot {self.agent_config.robot_id}: enrollment refused: {res.error}")
            self._build(controller=self.controller_address, certificate=bytes(res.certificate))
            early, self._early_revocations = self._early_revocations, None
            if early is not None:
                self._on_revocations(RevocationList(data=list(early)))
            self._enroll_state = "done"

    def _on_clock(self, msg) -> None:
        self._clock_s = max(self._clock_s or 0, int(msg.clock.sec))

    def _build(self, controller: Optional[bytes], certificate: Optional[bytes]) -> None:
        p = self.p
        robots = int(p["robots"])
        addresses = self.swarm_addresses
        if len(addresses) != robots:
            raise IdentityConfigError(f"robot_addresses lists {len(addresses)} robots, robots={robots}")
        economy = economy_params(p) if p["contract"] == "economy" else None
        genesis, artifact = swarm_genesis(self.engine_name, p["contract"], int(p["chain_id"]), addresses, controller,
                                          economy=economy)
        params = engine_settings(self.engine_name, p)
        if self.engine_name == "poi":
            params.update(key=self.key, certificate=certificate)
        elif self.engine_name == "poa":
            params.update(key=self.key, wiggle_seed=f"{self.agent_config.seed}/{self.agent_config.robot_id}".encode())
        elif self.engine_name == "pow":
            params.update(coinbase=self.address,
                          draw_seed=f"{self.agent_config.seed}/{self.agent_config.robot_id}/pow".encode())
        if self.engine_name == "poi" and self.attack_name == "selfish_uncertified":
            del params["certificate"]
            engine = SelfCertifiedPoIEngine(chain_id=int(p["chain_id"]), **params)
        else:
            engine = make_engine(self.engine_name, **params)
        self.chain = RobotChain(genesis, engine, name=f"epuck_{self.agent_config.robot_id}", exec_cache=self.exec_cache)
        config = ChainBackendConfig.from_parameters(p, ticks_per_second=self.agent_config.ticks_per_second)
        withholds = self.attack_name in ("selfish", "selfish_uncertified")
        gossip = WithholdingGossip(self.chain) if withholds else Gossip(self.chain)
        coalition = {self.address} | {addresses[i] for i in self.coalition_ids if 0 <= i < len(addresses)}
        attack = make_attack(self.attack_name, self.chain, gossip, coalition=coalition,
                             attacker_key=self.key.to_bytes(), sybil_identities=int(p["chain_sybil_identities"]))
        args = (config, self.agent_config.rule, self.chain, gossip)
        keys = (self.key.to_bytes(), self.address, self.agent_config.initial_opinion)
        if self.agent_config.task == "estimate":
            cfg = self.agent_config
            self.inner = EconomyEstimateBackend(
                *args, EconomyContract(artifact), *keys, attack=attack,
                byzantine_style=cfg.byzantine_style if cfg.byzantine else 0,
                byzantine_rng=make_rng(cfg.seed, cfg.robot_id, STREAM_ESTIMATE))
        elif p["contract"] == "economy":  # the decision task with a ticket per vote
            self.inner = EconomyDecisionBackend(*args, EconomyContract(artifact), *keys, attack=attack)
        else:
            self.inner = ChainBackend(*args, DecisionContract(artifact), *keys, attack=attack)
        self.inner.awaiting_sync = self.rejoin

    def _on_revocations(self, msg: RevocationList) -> None:
        """Topic bytes are hostile: a bad list is counted and logged, never raised."""
        from poi_chain.errors import ChainError
        from poi_chain.revocation import RevocationError

        if self.chain is None:
            self._early_revocations = bytes(msg.data)  # latched once: keep it for the chain
            return
        try:
            self.chain.apply_revocation_list(bytes(msg.data))
        except (RevocationError, ChainError, ValueError) as exc:
            self.bad_revocation_lists += 1
            self.node.get_logger().warning(f"revocation list refused ({self.bad_revocation_lists} so far): {exc}")

    # -- DecisionBackend protocol (delegation) ------------------------------------------
    def on_step(self, obs, agent_state: AgentState):
        out = self.inner.on_step(obs, agent_state)
        self._publish(int(obs.tick), final=False)
        return out

    def on_dissemination_start(self, agent_state: AgentState, tick: int):
        return self.inner.on_dissemination_start(agent_state, tick)

    def decide(self, agent_state: AgentState, tick: int, rng):
        return self.inner.decide(agent_state, tick, rng)

    def on_exploration_start(self, agent_state: AgentState, tick: int):
        return self.inner.on_exploration_start(agent_state, tick)

    def wants_every_tick(self, agent_state: AgentState) -> bool:
        return self.inner.wants_every_tick(agent_state)

    def next_wake_tick(self, agent_state: AgentState):
        return self.inner.next_wake_tick(agent_state)

    def wake_on_radio(self, agent_state: AgentState) -> bool:
        return self.inner.wake_on_radio(agent_state)

    def publish_final(self, tick: int) -> None:
        self._publish(tick, final=True)

    # the estimate task (EconomyEstimateBackend): what the node shows the arena
    @property
    def estimate(self):
        return getattr(self.inner, "estimate", None)

    @property
    def estimate_settled(self) -> bool:
        return bool(getattr(self.inner, "estimate_settled", False))

    # -- observers ---------------------------------------------------------------------
    def _publish(self, tick: int, final: bool) -> None:
        for raw in self.inner.sealed:
            self._publish_sealed(tick, raw)
        self.inner.sealed.clear()
        self._publish_evidence()
        key = self._status_key()
        if key == self._last_status and not final:
            return
        self._last_status = key
        s = self.chain.status()
        reasons = sorted(s.rejected_by_rule)
        by_robot, flagged, voters = [], [], 0
        if final:  # who sealed my canonical chain (robot ids in genesis order); walked once, at the end
            authors = self.chain.canonical_authors()
            by_robot = [int(authors.get(a, 0)) for a in self.swarm_addresses]
            flagged = [self.inner.flagged_byzantine(a) for a in self.swarm_addresses]
            voters = self.inner.registered_voters()
        self.status_pub.publish(ChainStatus(
            robot_id=self.agent_config.robot_id, tick=tick, engine=self.engine_name, height=s.height,
            head_hash=bytes.fromhex(s.head_hash.removeprefix("0x")), forks=s.forks_seen, reorgs=s.reorgs,
            orphaned_blocks=s.orphaned_blocks, rejected_blocks=s.rejected_blocks,
            reject_reasons=reasons, reject_counts=[s.rejected_by_rule[r] for r in reasons],
            deferred_blocks=s.deferred_blocks, equivocations=s.equivocations,
            blocks_sealed=s.blocks_sealed_by_me, txs_sent=self.inner.stats.txs_sent, mempool=s.mempool_size,
            seal_cpu_s=s.seal_cpu_s, verify_cpu_s=s.verify_cpu_s, final=final,
            max_reorg_depth=s.max_reorg_depth, canonical_blocks_by_robot=by_robot,
            flagged_byzantine_by_robot=flagged, registered_voters=voters))

    def _status_key(self) -> tuple:
        """What a new status message would differ in (a full status costs far more than this
        and is asked for at every step)."""
        head, st = self.chain.head, self.chain.stats
        return (head.block_number, head.hash, st.reorgs, sum(st.rejected_by_rule.values()),
                sum(st.deferred_by_rule.values()), self.inner.stats.txs_sent)

    def _publish_evidence(self) -> None:
        """Hand equivocation evidence the chain gathered to the controller (once each)."""
        for ev in self.chain.take_new_evidence():
            self.evidence_pub.publish(EquivocationEvidence(
                robot_id=self.agent_config.robot_id, number=ev.number, signer=ev.signer,
                header_a=ev.header_a, header_b=ev.header_b))

    def _publish_sealed(self, tick: int, raw: bytes) -> None:
        from poi_chain.chain import decode_block

        block = decode_block(raw)
        h = block.header
        self.sealed_pub.publish(SealedBlock(
            robot_id=self.agent_config.robot_id, tick=tick, engine=self.engine_name, number=h.block_number,
            block_hash=h.hash, parent_hash=h.parent_hash, timestamp=h.timestamp,
            tx_count=len(block.transactions), rlp=raw))


def _declare_int_array(node, name: str) -> list:
    """An integer-array parameter that may be unset (rclpy cannot infer the type of [])."""
    from rclpy.exceptions import ParameterUninitializedException
    from rclpy.parameter import Parameter

    node.declare_parameter(name, Parameter.Type.INTEGER_ARRAY)
    try:
        return [int(v) for v in (node.get_parameter(name).value or [])]
    except ParameterUninitializedException:
        return []


def make_chain_backend(node, agent_config, exec_cache=None) -> ChainAdapter:
    return ChainAdapter(node, agent_config, exec_cache=exec_cache)

"""ROS glue of the blockchain backend: keys, genesis, certificate, status topics.

At start a PoI robot asks the swarm controller for its public key (the genesis names the
controller) and then for a certificate, proving possession of its own key; PoW and PoA
robots need neither. The robot says "I am up" to the arena only once its chain is ready.
"""
from __future__ import annotations

import time
from typing import Optional

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from poi_chain.contract.build import load_artifact
from poi_chain.contract.client import DecisionContract
from poi_chain.chain import RobotChain
from poi_chain.engines import make_engine
from poi_chain.genesis import DEFAULT_CHAIN_ID, GenesisConfig, build_genesis
from poi_chain.gossip import Gossip
from poi_chain.testkit import address as address_of
from poi_chain.testkit import key_from_seed
from poi_interfaces.msg import ChainStatus, RevocationList, SealedBlock
from poi_interfaces.srv import GetPublicKey, Sign

from .chain_backend import ChainBackend, ChainBackendConfig
from .decision import AgentState
from .epuck_node import steady_clock

STATUS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
CHAIN_PARAMETERS = {
    "contract": "strobel",
    "robots": 10,
    "chain_id": DEFAULT_CHAIN_ID,
    "chain_pow_difficulty": 400_000,
    "chain_hash_budget": 400,
    "chain_block_period_s": 1,
    "chain_mine_always": False,
    "chain_vote_period_ticks": 5,
}


ENROLL_RETRY_S = 3.0  # wall seconds before an unanswered enrollment request is sent again
SIGN_GRACE_S = 0.5  # wall seconds between the sign service showing up and the first request


def robot_key(seed: int, robot_id: int):
    """Every robot's key follows from the run seed, so all robots agree on the genesis."""
    return key_from_seed(seed, "robot", robot_id)


class ChainAdapter:
    """DecisionBackend for the agent; delegates to :class:`ChainBackend` once the chain exists."""

    def __init__(self, node, agent_config, exec_cache=None) -> None:
        self.node = node
        self.agent_config = agent_config
        self.exec_cache = exec_cache
        self.p = {name: node.declare_parameter(name, default).value for name, default in CHAIN_PARAMETERS.items()}
        self.engine_name = node.approach if hasattr(node, "approach") else node.get_parameter("approach").value
        self.key = robot_key(agent_config.seed, agent_config.robot_id)
        self.address = address_of(self.key)
        self.inner: Optional[ChainBackend] = None
        self.chain: Optional[RobotChain] = None
        self._last_status = None
        rid = agent_config.robot_id
        self.status_pub = node.create_publisher(ChainStatus, f"/epuck_{rid}/chain/status", STATUS_QOS)
        self.sealed_pub = node.create_publisher(SealedBlock, f"/epuck_{rid}/chain/sealed", 100)
        if self.engine_name == "poi":
            node.create_subscription(RevocationList, "/swarm_controller/revocations", self._on_revocations, LATCHED_QOS)
            self._key_client = node.create_client(GetPublicKey, "/swarm_controller/get_public_key")
            self._sign_client = node.create_client(Sign, "/swarm_controller/sign")
            self._timer = node.create_timer(0.05, self._enroll_step, clock=steady_clock())
            self._enroll_state = "want_key"
            self._future = None
            self._controller = None
            self._sent_at = 0.0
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
        (seen with 20 robots enrolling at once), so an unanswered request is sent again.
        Sign is first sent a moment after the service shows up, which makes a lost answer,
        and so a second certificate (serial 2 instead of 1), rare.
        """
        from swarm_controller.request import make_sign_request

        now = time.monotonic()
        if self._future is not None and not self._future.done():
            if now - self._sent_at < ENROLL_RETRY_S:
                return
            self._future = None  # unanswered: ask again
            self._enroll_state = {"key_requested": "want_key", "sign_requested": "want_sign"}[self._enroll_state]
        if self._enroll_state == "want_key":
            if self._key_client.service_is_ready():
                self._future = self._key_client.call_async(GetPublicKey.Request())
                self._sent_at = now
                self._enroll_state = "key_requested"
        elif self._enroll_state == "key_requested":
            self._controller = bytes.fromhex(self._future.result().address[2:])
            self._future = None
            self._enroll_state = "want_sign"
            self._sign_ready_at = None
        elif self._enroll_state == "want_sign":
            if not self._sign_client.service_is_ready():
                return
            if self._sign_ready_at is None:
                self._sign_ready_at = now
            if now - self._sign_ready_at < SIGN_GRACE_S:
                return
            self._attempt += 1
            req = make_sign_request(self.key, int(self.p["chain_id"]), timestamp=0,
                                    nonce=f"robot-{self.agent_config.robot_id}-{self._attempt}", token="")
            self._future = self._sign_client.call_async(Sign.Request(**req.to_dict()))
            self._sent_at = now
            self._enroll_state = "sign_requested"
        elif self._enroll_state == "sign_requested":
            res = self._future.result()
            self._timer.cancel()
            if not res.ok:
                self.node.get_logger().error(f"enrollment refused: {res.error}")
                raise RuntimeError(f"robot {self.agent_config.robot_id}: enrollment refused: {res.error}")
            self._build(controller=self._controller, certificate=bytes(res.certificate))
            self._enroll_state = "done"

    def _build(self, controller: Optional[bytes], certificate: Optional[bytes]) -> None:
        p = self.p
        robots = int(p["robots"])
        addresses = tuple(address_of(robot_key(self.agent_config.seed, i)) for i in range(robots))
        artifact = load_artifact(p["contract"])
        genesis = build_genesis(GenesisConfig(
            chain_id=int(p["chain_id"]), accounts=addresses, signers=addresses, controller=controller,
            contract_code=artifact.runtime_bytecode))
        params = {}
        if self.engine_name == "poi":
            params = {"key": self.key, "certificate": certificate, "n": robots,
                      "min_gap_s": int(p["chain_block_period_s"])}
        elif self.engine_name == "poa":
            params = {"key": self.key, "period_s": int(p["chain_block_period_s"]),
                      "wiggle_seed": f"{self.agent_config.seed}/{self.agent_config.robot_id}".encode()}
        elif self.engine_name == "pow":
            params = {"coinbase": self.address, "difficulty": int(p["chain_pow_difficulty"])}
        engine = make_engine(self.engine_name, **params)
        self.chain = RobotChain(genesis, engine, name=f"epuck_{self.agent_config.robot_id}", exec_cache=self.exec_cache)
        config = ChainBackendConfig(
            contract_mode=p["contract"], chain_id=int(p["chain_id"]), ticks_per_second=self.agent_config.ticks_per_second,
            vote_period_ticks=int(p["chain_vote_period_ticks"]), mine_always=bool(p["chain_mine_always"]),
            hash_budget=int(p["chain_hash_budget"]))
        self.inner = ChainBackend(config, self.agent_config.rule, self.chain, Gossip(self.chain),
                                  DecisionContract(artifact), self.key.to_bytes(), self.address,
                                  self.agent_config.initial_opinion)

    def _on_revocations(self, msg: RevocationList) -> None:
        if self.chain is not None:
            self.chain.apply_revocation_list(bytes(msg.data))

    # -- DecisionBackend protocol (delegation) ------------------------------------------
    def on_step(self, obs, agent_state: AgentState):
        out = self.inner.on_step(obs, agent_state)
        self._publish(int(obs.tick), final=False)
        return out

    def on_dissemination_start(self, agent_state: AgentState, tick: int):
        return self.inner.on_dissemination_start(agent_state, tick)

    def decide(self, agent_state: AgentState, tick: int, rng):
        return self.inner.decide(agent_state, tick, rng)

    def wants_every_tick(self, agent_state: AgentState) -> bool:
        return self.inner.wants_every_tick(agent_state)

    def wake_on_radio(self, agent_state: AgentState) -> bool:
        return self.inner.wake_on_radio(agent_state)

    def publish_final(self, tick: int) -> None:
        self._publish(tick, final=True)

    # -- observers ---------------------------------------------------------------------
    def _publish(self, tick: int, final: bool) -> None:
        for raw in self.inner.sealed:
            self._publish_sealed(tick, raw)
        self.inner.sealed.clear()
        s = self.chain.status()
        key = (s.height, s.head_hash, s.reorgs, sum(s.rejected_by_rule.values()), self.inner.txs_sent)
        if key == self._last_status and not final:
            return
        self._last_status = key
        reasons = sorted(s.rejected_by_rule)
        self.status_pub.publish(ChainStatus(
            robot_id=self.agent_config.robot_id, tick=tick, engine=self.engine_name, height=s.height,
            head_hash=bytes.fromhex(s.head_hash.removeprefix("0x")), forks=s.forks_seen, reorgs=s.reorgs,
            orphaned_blocks=s.orphaned_blocks, rejected_blocks=sum(s.rejected_by_rule.values()),
            reject_reasons=reasons, reject_counts=[s.rejected_by_rule[r] for r in reasons],
            blocks_sealed=s.blocks_sealed_by_me, txs_sent=self.inner.txs_sent, mempool=s.mempool_size,
            seal_cpu_s=s.seal_cpu_s, verify_cpu_s=s.verify_cpu_s, final=final))

    def _publish_sealed(self, tick: int, raw: bytes) -> None:
        from poi_chain.chain import decode_block

        block = decode_block(raw)
        h = block.header
        self.sealed_pub.publish(SealedBlock(
            robot_id=self.agent_config.robot_id, tick=tick, engine=self.engine_name, number=h.block_number,
            block_hash=h.hash, parent_hash=h.parent_hash, timestamp=h.timestamp,
            tx_count=len(block.transactions), rlp=raw))


def make_chain_backend(node, agent_config, exec_cache=None) -> ChainAdapter:
    return ChainAdapter(node, agent_config, exec_cache=exec_cache)

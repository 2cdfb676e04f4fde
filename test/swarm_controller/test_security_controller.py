"""Issue 9, finding 6: the swarm controller and the robot's side of it, attacked for real.

(a) refused requests leave no state; (b) an eavesdropped token cannot be used with another
key; (c) the allow-list does not undo a per-serial revocation; (d) the robot's genesis names
the configured controller, whatever answers GetPublicKey on the graph; (e) a malformed or
forged message on /swarm_controller/revocations is counted and the robot goes on.
"""
import dataclasses
import os
import time

import pytest
from eth_keys import keys

from swarm_controller.controller import SwarmController
from swarm_controller.request import make_sign_request

CHAIN = 1337  # poi_chain.genesis.DEFAULT_CHAIN_ID: what the robot node uses by default
ROBOT = keys.PrivateKey(b"\x42" * 32)
ROBOT_ADDR = ROBOT.public_key.to_canonical_address()
EVE = keys.PrivateKey(b"\x66" * 32)


@pytest.fixture
def controller(tmp_path):
    return SwarmController(tmp_path / "state", tmp_path / "controller.key", CHAIN, 600,
                           allow_list=["0x" + ROBOT_ADDR.hex()], fsync=False)


@pytest.mark.security(
    finding="6",
    attack="(a) 50 signed requests from unknown keys",
    engine="controller",
    outcome="refused `not_on_allow_list`; nonce store unchanged",
)
def test_refused_requests_do_not_grow_the_nonce_cache(controller, tmp_path):
    nonce_file = tmp_path / "state" / "nonces.jsonl"
    size_before = nonce_file.stat().st_size if nonce_file.exists() else 0
    for i in range(50):  # unknown keys, fresh nonces, valid signatures
        stranger = keys.PrivateKey((i + 1000).to_bytes(32, "big"))
        res = controller.sign(make_sign_request(stranger, CHAIN, 100, f"n{i}"), 100)
        assert not res.ok and res.code == "not_on_allow_list"
    assert len(controller.nonces) == 0
    assert (nonce_file.stat().st_size if nonce_file.exists() else 0) == size_before
    # an approved request still burns its nonce: the same request again is a replay
    req = make_sign_request(ROBOT, CHAIN, 100, "mine")
    assert controller.sign(req, 100).ok
    again = controller.sign(req, 100)
    assert not again.ok and again.code == "replayed_nonce"
    assert len(controller.nonces) == 1


@pytest.mark.security(
    finding="6",
    attack="(b) eavesdropped enrollment token used with another key",
    engine="controller",
    outcome="refused `bad_token_proof`; the victim still enrolls with it",
)
def test_eavesdropped_token_is_useless_with_another_key(tmp_path):
    c = SwarmController(tmp_path / "state", tmp_path / "controller.key", CHAIN, 600, fsync=False)
    token = c.issue_token(uses=1)  # not bound to an address
    victim = make_sign_request(ROBOT, CHAIN, 100, "v1", token)
    assert token not in repr(victim)  # the token itself never travels
    # Eve saw the victim's request: she re-signs it with her key, keeping the token field
    eve = make_sign_request(EVE, CHAIN, 100, "e1")
    stolen = dataclasses.replace(eve, enrollment_token=victim.enrollment_token)
    res = c.sign(stolen, 100)
    # her signature did not cover the victim's token id: it recovers to nobody she is
    assert not res.ok and res.code == "address_mismatch", res
    # nor can she move the victim's token id into a request of hers signed over it
    tid = bytes.fromhex(victim.enrollment_token.split(":")[0])
    from swarm_controller.request import enrollment_digest, format_address

    digest = enrollment_digest(CHAIN, EVE.public_key.to_canonical_address(), 100, "e2", tid)
    forged = dataclasses.replace(
        eve, nonce="e2", signature=EVE.sign_msg_hash(digest).to_bytes(),
        enrollment_token=victim.enrollment_token)
    res = c.sign(forged, 100)
    assert not res.ok and res.code == "bad_token_proof", res
    assert forged.robot_address == format_address(EVE.public_key.to_canonical_address())
    # the token is still unused: the victim enrolls with it
    ok = c.sign(victim, 100)
    assert ok.ok and ok.serial == 1


@pytest.mark.security(
    finding="6",
    attack="(c) robot re-enrolls after a per-serial revocation",
    engine="controller",
    outcome="refused: `revoked_certificate`; only a token bound to the robot re-admits it",
)
def test_allow_list_does_not_undo_a_serial_revocation(controller):
    first = controller.sign(make_sign_request(ROBOT, CHAIN, 100, "a"), 100)
    assert first.ok
    controller.revoke(ROBOT_ADDR, first.serial, "equivocation", now_s=100)
    again = controller.sign(make_sign_request(ROBOT, CHAIN, 101, "b"), 101)
    assert not again.ok and again.code == "revoked_certificate", again
    assert len(controller.issued) == 1
    # an unbound token is not enough either; one bound to the robot is the operator's decision
    loose = controller.sign(make_sign_request(ROBOT, CHAIN, 101, "c", controller.issue_token()), 101)
    assert not loose.ok and loose.code == "revoked_certificate"
    bound = controller.issue_token(address=ROBOT_ADDR)
    ok = controller.sign(make_sign_request(ROBOT, CHAIN, 102, "d", bound), 102)
    assert ok.ok and ok.serial == 2


# ---- the robot node: real rclpy graph ------------------------------------------------------
@pytest.fixture
def graph():
    # here, not at module level: without ROS only this test skips, not the pure ones above
    rclpy = pytest.importorskip("rclpy")
    pytest.importorskip("poi_interfaces")
    from rclpy.executors import SingleThreadedExecutor

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "43")))
    executor = SingleThreadedExecutor(context=ctx)
    nodes = []
    yield ctx, executor, nodes
    executor.shutdown()
    for n in nodes:
        n.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _spin_until(executor, cond, timeout=30.0):
    deadline = time.monotonic() + timeout
    while not cond():
        executor.spin_once(timeout_sec=0.05)
        assert time.monotonic() < deadline, "timed out"


@pytest.mark.security(
    finding="6",
    attack="(d) a rogue controller answers GetPublicKey and Sign",
    engine="controller",
    outcome="robot keeps the configured controller; the rogue's signed list is refused",
)
@pytest.mark.security(
    finding="6",
    attack="(e) junk or forged messages on /swarm_controller/revocations",
    engine="controller",
    outcome="counted (`bad_revocation_lists`), the robot node goes on",
)
def test_robot_trusts_configured_controller_and_survives_bad_revocations(graph, tmp_path):
    from rclpy.parameter import Parameter

    from epuck_agent.epuck_node import EpuckNode
    from poi_chain.revocation import RevocationList
    from poi_interfaces.msg import RevocationList as RevocationListMsg
    from swarm_controller.controller_node import REVOCATIONS_QOS, build_node
    from swarm_controller.keystore import write_new_key

    ctx, executor, nodes = graph
    configured = keys.PrivateKey(b"\x07" * 32)  # the controller the run plan names
    configured_addr = configured.public_key.to_canonical_address()
    # the only "controller" on the graph is a rogue: it answers GetPublicKey and Sign
    rogue = build_node({"state_dir": str(tmp_path / "rogue"), "chain_id": CHAIN, "fsync": False,
                        "allow_list": ["0x" + ROBOT_ADDR.hex()], "use_sim_time": True}, context=ctx)
    nodes.append(rogue)
    assert rogue.controller.address != configured_addr
    write_new_key(tmp_path / "robot.key", ROBOT)
    overrides = [
        Parameter("approach", value="poi"), Parameter("robots", value=1),
        Parameter("robot_key_file", value=str(tmp_path / "robot.key")),
        Parameter("robot_addresses", Parameter.Type.STRING_ARRAY, ["0x" + ROBOT_ADDR.hex()]),
        Parameter("controller_address", value="0x" + configured_addr.hex()),
    ]
    robot = EpuckNode(robot_id=0, context=ctx, parameter_overrides=overrides)
    nodes.append(robot)
    junk_pub = rogue.create_publisher(RevocationListMsg, "/swarm_controller/revocations", REVOCATIONS_QOS)
    for n in nodes:
        executor.add_node(n)
    adapter = robot.backend
    _spin_until(executor, lambda: adapter.ready)
    assert adapter.chain.controller == configured_addr  # not the GetPublicKey answer
    assert adapter.chain.revocations is None  # the rogue's own signed list was refused

    before = adapter.bad_revocation_lists
    forged = RevocationList().revoke(ROBOT_ADDR, 0, effective_s=0).to_bytes(
        rogue.controller._key, CHAIN)
    for i, data in enumerate((b"\xc1\xc0" * 40, b"\xff" * 300, forged), start=1):
        junk_pub.publish(RevocationListMsg(version=1, data=list(data)))  # depth 1: one at a time
        _spin_until(executor, lambda: adapter.bad_revocation_lists >= before + i)
    assert adapter.chain.revocations is None
    # a genuine list from the configured controller still applies
    good = RevocationList().revoke(b"\x01" * 20, 0, effective_s=5).to_bytes(configured, CHAIN)
    junk_pub.publish(RevocationListMsg(version=1, data=list(good)))
    _spin_until(executor, lambda: adapter.chain.revocations is not None)
    assert adapter.bad_revocation_lists == before + 3

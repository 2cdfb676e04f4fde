"""The rclpy node end to end in one process."""
import os
import time

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(60 + os.getpid() % 40))

import rclpy
from eth_keys import keys
from rclpy.executors import SingleThreadedExecutor

from poi_chain.certificate import verify_certificate
from poi_chain.revocation import RevocationList
from poi_interfaces.msg import RevocationList as RevocationListMsg
from poi_interfaces.srv import GetPublicKey, Revoke, Sign
from swarm_controller.controller_node import REVOCATIONS_QOS, build_node
from swarm_controller.request import make_sign_request

CHAIN = 77
ROBOT = keys.PrivateKey(b"\x42" * 32)
ROBOT_ADDR = ROBOT.public_key.to_canonical_address()


@pytest.fixture
def graph(tmp_path):
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    node = build_node({"state_dir": str(tmp_path / "s"), "chain_id": CHAIN, "validity_s": 50,
                       "allow_list": ["0x" + ROBOT_ADDR.hex()], "admin_token": "sesame",
                       "fsync": False, "use_sim_time": True}, context=ctx)
    client = rclpy.create_node("test_client", context=ctx)
    executor.add_node(node)
    executor.add_node(client)
    yield node, client, executor
    executor.shutdown()
    client.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def call(executor, client, srv_type, name, request, timeout=10.0):
    cli = client.create_client(srv_type, name)
    deadline = time.monotonic() + timeout
    while not cli.service_is_ready():
        executor.spin_once(timeout_sec=0.05)
        assert time.monotonic() < deadline, f"{name} not available"
    fut = cli.call_async(request)
    while not fut.done():
        executor.spin_once(timeout_sec=0.05)
        assert time.monotonic() < deadline, f"{name} timed out"
    return fut.result()


def sign_request(**kw):
    data = make_sign_request(ROBOT, CHAIN, kw.pop("t", 0), kw.pop("nonce", "n1"), kw.pop("token", ""))
    req = Sign.Request()
    for k, v in data.to_dict().items():
        setattr(req, k, bytes(v) if k == "signature" else v)
    for k, v in kw.items():
        setattr(req, k, v)
    return req


def test_services_and_revocation_topic(graph):
    node, client, ex = graph
    got = []
    client.create_subscription(RevocationListMsg, "/swarm_controller/revocations",
                               got.append, REVOCATIONS_QOS)
    pk = call(ex, client, GetPublicKey, "/swarm_controller/get_public_key", GetPublicKey.Request())
    assert bytes(pk.public_key) == node.controller.public_key() and len(pk.public_key) == 64
    assert pk.address == node.controller.address_hex
    ctrl_addr = bytes.fromhex(pk.address[2:])

    ok = call(ex, client, Sign, "/swarm_controller/sign", sign_request())
    assert ok.ok and ok.error == "" and ok.serial == 1 and ok.expiry == 50
    assert ok.controller_address == pk.address
    assert verify_certificate(bytes(ok.certificate), ctrl_addr, CHAIN, 0).robot_address == ROBOT_ADDR

    again = call(ex, client, Sign, "/swarm_controller/sign", sign_request())
    assert not again.ok and again.error.startswith("replayed nonce")
    bad = call(ex, client, Sign, "/swarm_controller/sign", sign_request(nonce="n2", robot_address="0x12"))
    assert not bad.ok and bad.error.startswith("malformed request")

    deadline = time.monotonic() + 5
    while not got and time.monotonic() < deadline:  # transient local: late subscriber gets v0
        ex.spin_once(timeout_sec=0.05)
    assert got and got[-1].version == 0

    rv = Revoke.Request(robot_address="0x" + ROBOT_ADDR.hex(), serial=0, reason="test",
                        admin_token="wrong")
    res = call(ex, client, Revoke, "/swarm_controller/revoke", rv)
    assert not res.ok and "unauthorized" in res.error
    rv.admin_token = "sesame"
    res = call(ex, client, Revoke, "/swarm_controller/revoke", rv)
    assert res.ok and res.version == 1
    rl = RevocationList.from_bytes(bytes(res.revocation_list), ctrl_addr, CHAIN)
    assert rl.is_robot_revoked(ROBOT_ADDR)
    deadline = time.monotonic() + 5
    while got[-1].version != 1 and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    assert got[-1].version == 1 and bytes(got[-1].data) == bytes(res.revocation_list)

    refused = call(ex, client, Sign, "/swarm_controller/sign", sign_request(nonce="n3"))
    assert not refused.ok and refused.error.startswith("revoked robot")


def test_a_sim_time_controller_without_clock_says_not_ready_until_clock_arrives(graph):
    # a controller restarted mid-run answers before /clock reaches it: its clock still reads 0
    from builtin_interfaces.msg import Time as TimeMsg
    from rosgraph_msgs.msg import Clock

    node, client, ex = graph
    early = call(ex, client, Sign, "/swarm_controller/sign", sign_request(t=37, nonce="early"))
    assert not early.ok and early.error.startswith("clock not ready"), early.error
    clock_pub = client.create_publisher(Clock, "/clock", 10)
    deadline = time.monotonic() + 10
    while node.now_s() < 37:
        clock_pub.publish(Clock(clock=TimeMsg(sec=37)))
        ex.spin_once(timeout_sec=0.05)
        assert time.monotonic() < deadline, "the controller never heard /clock"
    ok = call(ex, client, Sign, "/swarm_controller/sign", sign_request(t=37, nonce="early"))
    assert ok.ok and ok.serial == 1 and ok.expiry == 37 + 50, ok.error

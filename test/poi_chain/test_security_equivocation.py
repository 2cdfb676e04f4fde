"""Issue 9, finding 5: equivocation is rejected, kept as evidence and ends in revocation.

The attack is real: a certified robot (PoI) or genesis signer (PoA) seals 20 different blocks
at one height with its own key; a PoW miner stuffs one height with blocks.
"""
import pytest
import rlp
from eth.vm.forks.london.blocks import LondonBlockHeader

from chain_assertions import rejects
from poi_chain.chain import RobotChain
from poi_chain.engines import make_engine
from poi_chain.evidence import InvalidEvidence, verify_poi_equivocation
from poi_chain.genesis import DEFAULT_CHAIN_ID, GenesisConfig, build_genesis
from poi_chain.testing import (
    address,
    forge_poa_block,
    forge_poi_block,
    forge_pow_block,
    key_from_seed,
    make_swarm,
)
from swarm_controller.controller import SwarmController
from swarm_controller.request import make_sign_request

#: a timestamp offset past every PoI/PoA slot rule, and a receiver clock just after the blocks
SLOT = 20
NOW = 40


def _sibling_blocks(engine, s, signer, count):
    """``count`` different blocks sealed by robot ``signer`` at height 1 (timestamps differ)."""
    x = s.chains[0]
    g = x.head
    key = s.keys[signer]
    if engine == "poi":
        cert = s.certificates[address(key)]
        return [forge_poi_block(x, g, key=key, certificate=cert, timestamp=g.timestamp + SLOT + i)
                for i in range(count)]
    return [forge_poa_block(x, g, key=key, timestamp=g.timestamp + SLOT + i) for i in range(count)]


@pytest.mark.parametrize("engine", ["poi", "poa"])
@pytest.mark.security(
    finding="5",
    attack="one author seals many blocks at one height",
    outcome="first stored, the other 19 rejected: rule `equivocation`; evidence kept once, counted in chain status",
)
def test_twenty_blocks_by_one_signer_at_one_height(engine):
    s = make_swarm(engine, 3, seed=f"equiv-{engine}")
    x = s.chains[0]
    raws = _sibling_blocks(engine, s, 2, 20)
    x.import_block(raws[0], NOW)
    for raw in raws[1:]:
        rejects(x, raw, NOW, "equivocation")
    st = x.status()
    assert st.equivocations == 19 and st.rejected_by_rule == {"equivocation": 19}
    assert st.equivocators == 1
    # side storage: only the first block at that height is stored
    assert [x.has_block(_hash(r)) for r in raws].count(True) == 1
    # evidence: the stored header and the first rejected one, both by the signer, at #1
    (ev,) = x.take_new_evidence()
    assert x.take_new_evidence() == []  # handed out once
    assert ev.signer == s.addresses[2] and ev.number == 1
    a = rlp.decode(ev.header_a, sedes=LondonBlockHeader)
    b = rlp.decode(ev.header_b, sedes=LondonBlockHeader)
    assert a.hash == _hash(raws[0]) and b.hash == _hash(raws[1])
    assert x.evidence[s.addresses[2]] == ev


def _hash(raw):
    from poi_chain.chain import block_hash_of

    return block_hash_of(raw)


@pytest.mark.parametrize("engine", ["poi", "poa"])
@pytest.mark.security(
    finding="5",
    attack="equivocating block sent as an orphan",
    outcome="rejected: rule `equivocation`, not parked as an orphan",
)
def test_equivocating_orphan_is_rejected_before_it_is_kept(engine):
    """The second block need not connect: an orphan at a height the signer already used is
    refused by the parent-free check, not parked in the orphan pool."""
    s = make_swarm(engine, 3, seed=f"equiv-orphan-{engine}")
    x = s.chains[0]
    raws = _sibling_blocks(engine, s, 1, 2)
    x.import_block(raws[0], NOW)
    g = x.get_header(x.genesis_hash)
    fake_parent = g.copy(timestamp=g.timestamp + 7)  # an unknown block at height 0
    key = s.keys[1]
    if engine == "poi":
        orphan = forge_poi_block(x, fake_parent, key=key, certificate=s.certificates[address(key)])
    else:
        orphan = forge_poa_block(x, fake_parent, key=key)
    rejects(x, orphan, NOW, "equivocation")
    assert x.status().deferred_by_rule == {}


def test_honest_miner_does_not_seal_twice_at_a_height():
    s = make_swarm("poi", 2, seed="equiv-miner")
    a = s.chains[0]
    raw = a.mine(10)
    assert raw is not None and a.sealed_at(1) and not a.sealed_at(2)


@pytest.mark.security(
    finding="5",
    attack="one author seals many blocks at one height",
    engine="pow",
    outcome="side blocks per height bounded: rule `too_many_siblings` (a coinbase names nobody)",
)
def test_pow_side_blocks_bounded_per_height():
    """PoW has no authenticated author, so a height can be stuffed with blocks under fresh
    coinbases; the number stored per height is bounded."""
    s = make_swarm("pow", 2, seed="equiv-pow", engine_params={"difficulty": 16},
                   chain_params={"max_blocks_per_height": 4})
    x = s.chains[0]
    g = x.head
    raws = [forge_pow_block(x, g, coinbase=s.addresses[i % 2], difficulty=16, timestamp=g.timestamp + SLOT + i)
            for i in range(6)]
    for raw in raws[:4]:
        x.import_block(raw, NOW)
    rejects(x, raws[4], NOW, "too_many_siblings")
    assert x.status().equivocations == 0  # a coinbase names nobody


# -------------------------------------------------------------------- controller: revocation
CHAIN = DEFAULT_CHAIN_ID


@pytest.fixture()
def enrolled(tmp_path):
    """A real controller, three robots enrolled through it, and a chain over its genesis."""
    ctrl = SwarmController(tmp_path / "state", tmp_path / "controller.key", CHAIN, 10**6,
                           open_enrollment=True, fsync=False)
    keys = [key_from_seed("equiv-ctrl", "robot", i) for i in range(3)]
    certs, chain = _enrol_with_chain(ctrl, keys, "n")
    return ctrl, keys, certs, chain


def _enrol_with_chain(ctrl, keys, nonce_tag):
    """Certificates from ``ctrl`` for ``keys`` and robot 0's chain over its genesis."""
    certs = {}
    for i, k in enumerate(keys):
        res = ctrl.sign(make_sign_request(k, CHAIN, 0, f"{nonce_tag}-{i}"), now_s=0)
        assert res.ok, res.error
        certs[address(k)] = res.certificate
    genesis = build_genesis(GenesisConfig(chain_id=CHAIN, accounts=tuple(address(k) for k in keys),
                                          signers=(), controller=ctrl.address))
    return certs, RobotChain(genesis, make_engine("poi", key=keys[0], certificate=certs[address(keys[0])]))


def _equivocate(chain, key, cert, count=2):
    g = chain.head
    return [forge_poi_block(chain, g, key=key, certificate=cert, timestamp=g.timestamp + SLOT + i)
            for i in range(count)]


@pytest.mark.security(
    finding="5",
    attack="equivocation evidence sent to the controller",
    engine="controller",
    outcome="signer revoked in a new signed revocation list; the same evidence again changes nothing",
)
def test_controller_revokes_the_equivocating_signer(enrolled):
    ctrl, keys, certs, x = enrolled
    cheat = keys[2]
    raws = _equivocate(x, cheat, certs[address(cheat)])
    x.import_block(raws[0], NOW)
    rejects(x, raws[1], NOW, "equivocation")
    (ev,) = x.take_new_evidence()
    before = ctrl.revocation_list.version
    res = ctrl.handle_equivocation(ev.header_a, ev.header_b, now_s=60)
    assert res.ok and res.changed and res.signer == address(cheat) and res.number == 1
    assert ctrl.revocation_list.version == before + 1
    assert ctrl.revocation_list.is_robot_revoked(address(cheat))
    assert not ctrl.revocation_list.is_robot_revoked(address(keys[1]))
    # the robots install the list the controller publishes
    assert x.apply_revocation_list(res.revocation_list)
    # the same evidence again changes nothing
    again = ctrl.handle_equivocation(ev.header_b, ev.header_a, now_s=61)
    assert again.ok and not again.changed and ctrl.revocation_list.version == before + 1


@pytest.mark.security(
    finding="5",
    attack="forged or junk equivocation evidence",
    engine="controller",
    outcome=("refused with its reason (`same_block`, `different_signers`, `different_heights`, `bad_certificate`, "
             "`wrong_author`, `malformed_header`); nobody revoked"),
)
def test_controller_refuses_evidence_that_proves_nothing(enrolled):
    ctrl, keys, certs, x = enrolled
    a_raws = _equivocate(x, keys[1], certs[address(keys[1])])
    b_raws = _equivocate(x, keys[2], certs[address(keys[2])])
    hdr = [_header(r) for r in a_raws + b_raws]
    outsider = key_from_seed("equiv-ctrl", "outsider")
    foreign = make_swarm("poi", 1, seed="other-controller")  # a certificate another controller signed
    o_raw = forge_poi_block(x, x.head, key=foreign.keys[0],
                            certificate=foreign.certificates[foreign.addresses[0]],
                            timestamp=x.head.timestamp + SLOT + 5)
    forged = forge_poi_block(x, x.head, key=outsider, certificate=certs[address(keys[1])],
                             timestamp=x.head.timestamp + SLOT + 6)  # copied certificate, other key
    later = forge_poi_block(x, _height_one(x), key=keys[1], certificate=certs[address(keys[1])])
    nested = b"\xc1" * 1500 + b"\xc0"
    cases = [
        (hdr[0], hdr[0], "same_block"),
        (hdr[0], hdr[2], "different_signers"),
        (hdr[0], _header(later), "different_heights"),
        (hdr[0], _header(o_raw), "bad_certificate"),
        (hdr[0], _header(forged), "wrong_author"),
        (hdr[0], nested, "malformed_header"),
        (hdr[0], b"\x00" * 4096, "malformed_header"),
        (hdr[0], hdr[1][:-1], "malformed_header"),
        (b"", hdr[1], "malformed_header"),
    ]
    for a, b, reason in cases:
        res = ctrl.handle_equivocation(a, b, now_s=70)
        assert not res.ok and res.reason == reason, (reason, res.error)
        assert reason in res.error
    assert ctrl.revocation_list.version == 0 and not ctrl.revocation_list.is_robot_revoked(address(keys[1]))
    with pytest.raises(InvalidEvidence):
        verify_poi_equivocation(hdr[0], hdr[0], ctrl.address, CHAIN)
    # genuine evidence still works afterwards
    assert ctrl.handle_equivocation(hdr[0], hdr[1], now_s=71).changed


def _header(raw):
    return rlp.encode(rlp.decode(raw)[0])


def _height_one(chain):
    """A header at height 1 (never imported), to build a block at height 2 on."""
    g = chain.head
    return g.copy(block_number=1, timestamp=g.timestamp + 1)


@pytest.mark.security(
    finding="5",
    attack="equivocation evidence published on the radio-side topic",
    engine="controller",
    outcome=("the controller node revokes the signer and republishes the signed list; junk evidence is counted, "
             "nothing revoked"),
)
def test_evidence_over_ros_ends_in_a_published_revocation(tmp_path):
    """Over a real rclpy graph: a robot publishes evidence on /swarm_controller/evidence, the
    controller node (controller_node.py) verifies it, revokes the signer and publishes the new
    list on /swarm_controller/revocations, which a robot's chain installs."""
    import os
    import time

    rclpy = pytest.importorskip("rclpy")
    from rclpy.executors import SingleThreadedExecutor

    from poi_chain.revocation import RevocationList
    from poi_interfaces.msg import EquivocationEvidence, RevocationList as RevocationListMsg
    from swarm_controller.controller_node import REVOCATIONS_QOS, build_node

    keys = [key_from_seed("equiv-ros", "robot", i) for i in range(3)]
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    executor = SingleThreadedExecutor(context=ctx)
    node = build_node({"state_dir": str(tmp_path / "s"), "chain_id": CHAIN, "validity_s": 10**6,
                       "allow_list": ["0x" + address(k).hex() for k in keys], "fsync": False,
                       "use_sim_time": True}, context=ctx)
    robot = rclpy.create_node("robot_side", context=ctx)
    executor.add_node(node)
    executor.add_node(robot)
    try:
        ctrl = node.controller
        certs, x = _enrol_with_chain(ctrl, keys, "ros")
        raws = _equivocate(x, keys[2], certs[address(keys[2])])
        x.import_block(raws[0], NOW)
        rejects(x, raws[1], NOW, "equivocation")
        (ev,) = x.take_new_evidence()

        lists = []
        robot.create_subscription(RevocationListMsg, "/swarm_controller/revocations",
                                  lambda m: lists.append(bytes(m.data)), REVOCATIONS_QOS)
        pub = robot.create_publisher(EquivocationEvidence, "/swarm_controller/evidence", 10)

        def spin_until(cond, timeout=20.0):
            deadline = time.monotonic() + timeout
            while not cond():
                executor.spin_once(timeout_sec=0.05)
                assert time.monotonic() < deadline, "timed out"

        spin_until(lambda: pub.get_subscription_count() > 0)
        junk = EquivocationEvidence(robot_id=0, header_a=b"\xc0" * 3, header_b=b"\xc1")
        pub.publish(junk)
        spin_until(lambda: node.evidence_counts["invalid"] == 1)
        assert not ctrl.revocation_list.is_robot_revoked(address(keys[2]))
        pub.publish(EquivocationEvidence(robot_id=0, header_a=ev.header_a, header_b=ev.header_b))

        def published_revocation():
            return [d for d in lists if RevocationList.from_bytes(d, ctrl.address, CHAIN)
                    .is_robot_revoked(address(keys[2]))]
        spin_until(lambda: node.evidence_counts["accepted"] == 1 and published_revocation())
        assert not ctrl.revocation_list.is_robot_revoked(address(keys[1]))
        assert x.apply_revocation_list(published_revocation()[0])  # the robot installs the published list
        assert x.revocations.is_robot_revoked(address(keys[2]))
    finally:
        executor.shutdown()
        robot.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)

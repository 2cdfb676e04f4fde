"""chain-rpc --live: following a running robot's chain from the swarm's sealed blocks.

The follower (experiment_manager.rpc.follow) is tested on real PoW chains without ROS: blocks
out of order, bad RLP, a forged block, a flood of unknown-parent blocks, the head pinned to the
robot's report. The live server is tested on a real run: a PoI sweep run (process isolation:
robot nodes with parameter services) with ``chain-rpc --live`` attached in a subprocess; web3.py
sees the block number grow, and after the run every served block hash equals the bag's
canonical chain of that robot (read from the bag's messages, not by the code under test).
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time

import pytest
import rlp

from experiment_manager.rpc.follow import EarlyBlocks, LiveFollower
from poi_chain.chain import RobotChain
from poi_chain.engines import make_engine
from poi_chain.testing import make_swarm
from src_env import src_env

DOMAIN = 67
SECRET = "1ive".encode().hex() * 8  # 32 bytes: the run's keys are fixed


def _seal(chain, now):
    raw = None
    while raw is None:
        raw = chain.mine(now, 256)
    chain.import_block(raw, now_s=now)
    return raw


def _pow_chain(n_blocks: int, seed: str = "follow", miner: int = 0, swarm=None):
    swarm = swarm or make_swarm("pow", 2, seed=seed, engine_params={"difficulty": 2})
    raws = [_seal(swarm.chains[miner], 100 + i) for i in range(n_blocks)]
    return swarm, raws


def _follower(swarm, max_pending: int = 16) -> LiveFollower:
    return LiveFollower(RobotChain(swarm.genesis, make_engine("pow", difficulty=2), name="follower"),
                        max_pending=max_pending)


def _hash(raw: bytes) -> bytes:
    from poi_chain.chain import decode_block

    return decode_block(raw).header.hash


def test_blocks_in_reverse_order_wait_for_their_parents_then_all_import():
    swarm, raws = _pow_chain(6)
    f = _follower(swarm)
    outcomes = [f.offer(r) for r in reversed(raws)]
    assert outcomes == ["pending"] * 5 + ["imported"]
    assert f.chain.height == 6 and f.chain.head_hash == swarm.chains[0].head_hash
    assert (f.counts.imported, f.counts.pending, f.counts.pending_dropped) == (6, 0, 0)
    assert f.offer(raws[2]) == "known" and f.counts.known == 1


@pytest.mark.security(
    finding="chain-rpc --live topics",
    attack="bad RLP, a truncated block, a block with a forged state root on a sealed topic",
    engine="pow",
    outcome="each refused and counted by kind; the follower keeps importing the honest chain",
)
def test_bad_rlp_and_a_forged_block_are_counted_and_never_raise():
    swarm, raws = _pow_chain(3)
    f = _follower(swarm)
    assert f.offer(b"") == "bad_rlp"
    assert f.offer(b"\xff" * 40) == "bad_rlp"
    assert f.offer(raws[0][:-7]) == "bad_rlp"
    assert f.offer(rlp.encode([b"x" * 3, [], []])) == "bad_rlp"  # a list, not a header
    header, txs, uncles = rlp.decode(raws[0])
    header[3] = b"\x11" * 32  # state root: the seal no longer matches (PoW hash changes)
    assert f.offer(rlp.encode([header, txs, uncles])) == "refused"
    assert f.counts.bad_rlp == 4 and f.counts.refused == 1 and sum(f.counts.refused_by_rule.values()) >= 1
    assert [f.offer(r) for r in raws] == ["imported"] * 3 and f.chain.height == 3


@pytest.mark.security(
    finding="chain-rpc --live topics",
    attack="a flood of valid blocks whose parent never arrives (a withheld branch)",
    engine="pow",
    outcome="the buffer holds at most max_pending, the oldest evicted and counted; the honest block still imports",
)
def test_a_flood_of_unknown_parent_blocks_stays_bounded():
    swarm, raws = _pow_chain(40)
    f = _follower(swarm, max_pending=8)
    for r in raws[1:]:  # block 1 withheld: 39 orphans for an 8-block buffer
        assert f.offer(r) == "pending"
    assert f.counts.pending == 8 and f.counts.pending_dropped == 31
    assert len(f._pending) == 8 and sum(len(v) for v in f._waiting_on.values()) == 8
    assert f.offer(raws[0]) == "imported"
    assert f.chain.height == 1  # blocks 2..32 were evicted: 33..40 still wait for 32
    assert f.counts.pending == 8


@pytest.mark.security(
    finding="chain-rpc --live topics",
    attack="a flood of big messages on the sealed topics before the follower knows the genesis",
    engine="all",
    outcome="at most max_blocks and max_bytes are kept, the newest; the rest are counted as dropped",
)
def test_blocks_heard_before_the_genesis_are_bounded_by_count_and_bytes():
    early = EarlyBlocks(max_blocks=4, max_bytes=500)
    for i in range(10):
        early.add(bytes([i]) * 100)
    assert len(early) == 4 and early.dropped == 6
    early.add(b"\xee" * 450)  # the bytes bound: one big block leaves room for nothing else
    assert early.drain() == [b"\xee" * 450] and early.dropped == 10 and len(early) == 0
    early.add(b"x")
    assert early.drain() == [b"x"]


def test_the_served_head_is_the_one_the_robot_reported_across_a_fork():
    swarm = make_swarm("pow", 2, seed="fork", engine_params={"difficulty": 2})
    a = [_seal(swarm.chains[0], 100), _seal(swarm.chains[0], 101)]
    b = [_seal(swarm.chains[1], 100)]  # robot 1 mined its own block 1
    f = _follower(swarm)
    assert f.report_head(1, _hash(b[0])) is False  # not here yet: fork choice meanwhile
    for r in a:
        f.offer(r)
    assert f.chain.head_hash == _hash(a[1])
    f.offer(b[0])  # robot 1's block arrives: the served head is robot 1's view, lower or not
    assert f.chain.head_hash == _hash(b[0]) and f.chain.height == 1 and f.synced
    assert f.chain.canonical_hash(1) == _hash(b[0]) and f.chain.canonical_hash(2) is None
    assert f.report_head(2, _hash(a[1])) and f.chain.head_hash == _hash(a[1])
    assert f.chain.canonical_hash(1) == _hash(a[0]) and f.counts.head_pins == 2
    assert f.report_head(0, b"short") is False and f.chain.head_hash == _hash(a[1])


def test_pin_head_moves_to_an_ancestor_and_refuses_an_unknown_block():
    swarm, raws = _pow_chain(3)
    chain = swarm.chains[0]
    assert chain.pin_head(b"\x00" * 32) is False and chain.height == 3
    assert chain.pin_head(_hash(raws[0])) is True
    assert chain.height == 1 and chain.canonical_hash(2) is None
    assert chain.pin_head(_hash(raws[2])) and chain.height == 3 and chain.canonical_hash(2) == _hash(raws[1])


# -- a real run ------------------------------------------------------------------------------
def _env() -> dict:
    return src_env(DOMAIN)  # src/ on the path, loopback discovery


def _wait(condition, deadline_s: float, what: str, procs=()):
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        for p in procs:
            assert p.poll() is None, f"{what}: {p.args[:4]} exited {p.returncode} first"
        time.sleep(0.3)
    raise AssertionError(f"{what}: not within {deadline_s} s")


def _port_of(live: subprocess.Popen) -> int:
    """The port ``chain-rpc --live`` printed, once the genesis is known and the port bound."""
    for line in live.stdout:
        m = re.search(r"serving http://127\.0\.0\.1:(\d+)", line)
        if m:
            return int(m.group(1))
    raise AssertionError(f"chain-rpc --live exited {live.wait()}: {live.stderr.read()[-3000:]}")


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


#: one PoI run in process isolation on this test's domain; prints robot ROBOT's final chain status
RUN_SCRIPT = """
import json, pathlib, sys
from experiment_manager.run.plan import plan_run
from experiment_manager.run.runner import run_isolated
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.load import load_sweep
run = expand_grid(load_sweep(None, {"repetitions": 1, "record": False, "seed": 31, "robots": 6,
                                    "approach": "poi", "max_time": 60}))[0]
outcome = run_isolated(plan_run(run, secret=bytes.fromhex(sys.argv[1])), int(sys.argv[2]), pathlib.Path(sys.argv[3]))
fig = outcome.chains[int(sys.argv[4])]
print("FINAL " + json.dumps({"height": fig.height, "head_hash": fig.head_hash}), flush=True)
"""


def _web3_of(live: subprocess.Popen):
    """A web3.py client of the live server, once it printed its port."""
    from web3 import HTTPProvider, Web3
    from web3.middleware import ExtraDataToPOAMiddleware

    w3 = Web3(HTTPProvider(f"http://127.0.0.1:{_port_of(live)}", request_kwargs={"timeout": 10}))
    w3.middleware_onion.inject(ExtraDataToPOAMiddleware, layer=0)  # PoI seals live in extraData
    return w3


def _final_status(run: subprocess.Popen) -> dict:
    """The robot's final chain status the run script printed, once the run ended."""
    run_out, _ = run.communicate(timeout=400)
    assert run.returncode == 0, run_out[-3000:]
    final = json.loads(run_out.split("FINAL ", 1)[1])
    assert final["height"] >= 3
    return final


def _wait_synced(w3, final: dict, live: subprocess.Popen) -> None:
    seen = {}

    def synced():
        seen["height"], seen["hash"] = w3.eth.block_number, bytes(w3.eth.get_block("latest")["hash"]).hex()
        return seen["height"] == final["height"] and seen["hash"] == final["head_hash"].removeprefix("0x")
    # 60 s: the follower imports (and checks) every block it missed, on a machine busy with other tests
    try:
        _wait(synced, 60, "the served head reaches the robot's final head", procs=(live,))
    except AssertionError as exc:
        raise AssertionError(f"{exc}; served {seen}, the robot's final head {final}") from None


def test_live_follower_of_a_running_poi_run_serves_the_robots_chain(tmp_path):
    robot = 2
    live = subprocess.Popen([sys.executable, "-m", "experiment_manager.rpc.cli", "--live", "--robot", str(robot),
                             "--port", "0", "--wait", "120"], env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    run = subprocess.Popen([sys.executable, "-c", RUN_SCRIPT, SECRET, str(DOMAIN), str(tmp_path / "run"), str(robot)],
                           env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        w3 = _web3_of(live)
        seen = [w3.eth.block_number]
        _wait(lambda: seen.append(w3.eth.block_number) or seen[-1] >= seen[0] + 2, 240,
              "the live block number grows", procs=(live, run))
        final = _final_status(run)
        _wait_synced(w3, final, live)
        # every block of the served chain links to the one below it, down to the genesis
        blocks = [w3.eth.get_block(n) for n in range(final["height"] + 1)]
        assert all(blocks[n]["parentHash"] == blocks[n - 1]["hash"] for n in range(1, len(blocks)))
        assert [b["number"] for b in blocks] == list(range(final["height"] + 1))
        assert "live follower of robot 2" in w3.client_version
    finally:
        for p in (run, live):
            _stop(p)
    assert live.returncode in (0, -signal.SIGINT), live.stderr.read()[-3000:]


#: the same run composed in one process (the default isolation: no parameter services), paced at
#: twice real time (60 wall s for 120 simulated s), so a follower that attaches seconds after the start
#: finds the robots still running, with blocks already sealed
COMPOSED_RUN_SCRIPT = RUN_SCRIPT.replace("run_isolated", "run_composed").replace(
    '"max_time": 60', '"max_time": 120, "arena": {"pace": 2.0}')
assert "run_composed" in COMPOSED_RUN_SCRIPT and '"pace": 2.0' in COMPOSED_RUN_SCRIPT


def test_live_follower_attached_late_to_a_composed_run_syncs_from_the_sealed_history(tmp_path):
    """A composed run's robots have no parameter services: ``--live --run RUN_DIR`` reads the
    genesis from the params.yaml the runner writes before the nodes start. The follower starts
    only seconds after the robots (their registration blocks are sealed by then): the sealed
    topics' transient-local history hands it those blocks, so it still reaches the final head."""
    robot, run_dir = 1, tmp_path / "run"
    run = subprocess.Popen([sys.executable, "-c", COMPOSED_RUN_SCRIPT, SECRET, str(DOMAIN), str(run_dir),
                            str(robot)], env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    live = None
    try:
        _wait(lambda: (run_dir / "params.yaml").is_file(), 120, "the run writes its params.yaml", procs=(run,))
        time.sleep(8)  # ~16 simulated s: the robots register and seal meanwhile, nobody subscribed to their blocks
        assert run.poll() is None, "the run ended before the follower attached: lengthen COMPOSED_RUN_SCRIPT"
        live = subprocess.Popen([sys.executable, "-m", "experiment_manager.rpc.cli", "--live", "--run", str(run_dir),
                                 "--robot", str(robot), "--port", "0", "--wait", "10"], env=_env(),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        w3 = _web3_of(live)
        _wait_synced(w3, _final_status(run), live)
        assert w3.eth.get_block(1)["number"] == 1  # the chain below the attach is served, not only its top
    finally:
        for p in (run, live):
            if p is not None:
                _stop(p)
    assert live.returncode in (0, -signal.SIGINT), live.stderr.read()[-3000:]


def test_live_run_directory_without_parameters_says_what_is_missing(tmp_path):
    (tmp_path / "params.yaml").write_text("epuck_0: {ros__parameters: {robots: 2}}\n")
    proc = subprocess.run([sys.executable, "-m", "experiment_manager.rpc.cli", "--live", "--run", str(tmp_path),
                           "--robot", "4", "--wait", "1"], env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "has no parameters for robot 4 (epuck_4)" in proc.stderr


class _FakeRobot:
    """A PoW "robot 5" on the graph: its parameters (a parameter service) and its topics, fed
    by the test (the blocks are mined on the genesis those parameters describe)."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        from epuck_agent.chain_adapter import SEALED_QOS, STATUS_QOS
        from poi_chain.contract.client import swarm_genesis
        from poi_chain.testing import address, key_from_seed
        from poi_interfaces.msg import ChainStatus, SealedBlock

        addrs = [address(key_from_seed("fake", i)) for i in range(2)]
        params = {"approach": "pow", "contract": "strobel", "robots": 2, "chain_id": 1337,
                  "robot_addresses": ["0x" + a.hex() for a in addrs], "controller_address": "",
                  "chain_pow_difficulty": 2, "chain_pow_work_scale": 1, "chain_block_period_s": 1,
                  "chain_signer_limit": True, "chain_poi_offset_rule": "exact"}  # all a robot declares
        genesis, _ = swarm_genesis("pow", "strobel", 1337, addrs, None)
        self.miner = RobotChain(genesis, make_engine("pow", coinbase=addrs[0], difficulty=2), name="miner")
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=DOMAIN)
        self.node = rclpy.create_node("epuck_5", context=self.context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()], automatically_declare_parameters_from_overrides=True)
        self.sealed = self.node.create_publisher(SealedBlock, "/epuck_1/chain/sealed", SEALED_QOS)
        self.status = self.node.create_publisher(ChainStatus, "/epuck_5/chain/status", STATUS_QOS)
        self.SealedBlock, self.ChainStatus = SealedBlock, ChainStatus
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)  # answers the parameter request
        self.thread.start()

    def _spin(self):
        from rclpy.executors import ExternalShutdownException

        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass


    def publish_block(self, raw: bytes):
        self.sealed.publish(self.SealedBlock(robot_id=1, rlp=raw))

    def publish_head(self):
        self.status.publish(self.ChainStatus(robot_id=5, height=self.miner.height, head_hash=self.miner.head_hash))

    def close(self):
        import rclpy

        self.executor.shutdown()
        self.thread.join(timeout=5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.mark.security(
    finding="chain-rpc --live topics",
    attack="junk, truncated and forged blocks, then the honest blocks in reverse order, on a sealed topic",
    engine="pow",
    outcome="the live server keeps serving; it reaches the honest head the robot reported, block by block",
)
def test_live_server_survives_hostile_sealed_messages_and_reaches_the_reported_head():
    from web3 import HTTPProvider, Web3

    robot = _FakeRobot()
    raws = [_seal(robot.miner, 100 + i) for i in range(5)]
    live = subprocess.Popen([sys.executable, "-m", "experiment_manager.rpc.cli", "--live", "--robot", "5",
                             "--port", "0", "--wait", "60"], env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        port = _port_of(live)
        w3 = Web3(HTTPProvider(f"http://127.0.0.1:{port}", request_kwargs={"timeout": 10}))
        _wait(lambda: robot.sealed.get_subscription_count() > 0, 30, "the follower subscribes",
              procs=(live,))
        header, txs, uncles = rlp.decode(raws[0])
        header[3] = b"\x11" * 32
        for junk in (b"", b"\xff" * 300, raws[0][:-9], rlp.encode([header, txs, uncles]), os.urandom(4096)):
            robot.publish_block(junk)
        for raw in reversed(raws):
            robot.publish_block(raw)
        robot.publish_head()

        def at_head():
            return w3.eth.block_number == 5 and bytes(w3.eth.get_block("latest")["hash"]) == robot.miner.head_hash
        _wait(at_head, 30, "the served head reaches the reported head", procs=(live,))
        assert [bytes(w3.eth.get_block(n)["hash"]) for n in range(1, 6)] == [_hash(r) for r in raws]
        assert live.poll() is None
    finally:
        _stop(live)
        robot.close()
    assert live.returncode in (0, -signal.SIGINT)


def test_live_without_a_running_robot_says_what_is_missing():
    proc = subprocess.run([sys.executable, "-m", "experiment_manager.rpc.cli", "--live", "--robot", "97",
                           "--port", "0", "--wait", "2"], env=_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "no parameter service /epuck_97/get_parameters within 2 s" in proc.stderr
    assert "--isolation process" in proc.stderr

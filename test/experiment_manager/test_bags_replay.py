"""replay republishes a recorded run that a subscriber receives over real DDS."""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from bags_helpers import consensus_scenario, ros_env, write_scenario
from experiment_manager.bags import io as bagio
from experiment_manager.bags.replay import replay
from poi_interfaces.msg import ChainStatus, RobotState, RunEnd

ROOT = Path(__file__).resolve().parents[2]
TL = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL)
VOL = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)


class Listener:
    def __init__(self, context):
        from rclpy.node import Node

        self.node = Node("listener", context=context)
        self.states, self.clocks, self.ends, self.chain = [], [], [], []
        self.node.create_subscription(RobotState, "/epuck_3/state", self.states.append, TL)
        self.node.create_subscription(Clock, "/clock", self.clocks.append, VOL)
        self.node.create_subscription(RunEnd, "/arena/run_end", self.ends.append, TL)
        self.node.create_subscription(ChainStatus, "/epuck_1/chain/status", self.chain.append, TL)


def _recorded_states(bag):
    from rclpy.serialization import deserialize_message

    with bagio.open_reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/epuck_3/state"]
        return [deserialize_message(raw, RobotState) for _, _, raw in reader.messages(conns)]


def test_replay_reaches_a_subscriber_paced_by_sim_time(tmp_path):
    from rclpy.executors import SingleThreadedExecutor

    ros_env(163)
    sc = consensus_scenario(robots=4, approach="poa")
    bag = write_scenario(tmp_path / "run", sc)
    sub_ctx, pub_ctx = rclpy.Context(), rclpy.Context()
    rclpy.init(context=sub_ctx, domain_id=163)
    rclpy.init(context=pub_ctx, domain_id=163)
    listener = Listener(sub_ctx)
    executor = SingleThreadedExecutor(context=sub_ctx)
    executor.add_node(listener.node)
    result = {}
    rate = 5.0  # 5.8 sim s -> ~1.2 wall s

    def play():
        result["stats"] = replay(bag, rate=rate, context=pub_ctx, wait_for_subscribers_s=20.0)

    thread = threading.Thread(target=play, daemon=True)
    try:
        thread.start()
        deadline = time.monotonic() + 60
        while thread.is_alive() or time.monotonic() < deadline and not listener.ends:
            executor.spin_once(timeout_sec=0.05)
            assert time.monotonic() < deadline, "replay did not finish"
        for _ in range(40):  # collect what is still in flight
            executor.spin_once(timeout_sec=0.02)
    finally:
        executor.shutdown()
        listener.node.destroy_node()
        rclpy.try_shutdown(context=sub_ctx)
        rclpy.try_shutdown(context=pub_ctx)
    stats = result["stats"]
    assert stats.per_topic["/clock"] == sc.end_tick + 1
    assert stats.wall_s >= (sc.end_tick / 10) / rate * 0.9  # paced, not as fast as possible
    assert stats.sim_span_s == pytest.approx(sc.end_tick / 10)
    assert listener.states == _recorded_states(bag)  # same messages, same order
    assert [s.final for s in listener.states][-1] is True
    assert len(listener.ends) == 1 and listener.ends[0].tick == sc.end_tick
    assert listener.ends[0].consensus and listener.ends[0].reason == "consensus"
    assert listener.chain and listener.chain[-1].final and listener.chain[-1].height == 11
    ticks = [c.clock.sec * 10 + c.clock.nanosec // 100_000_000 for c in listener.clocks]
    assert ticks == sorted(ticks) and len(ticks) >= 0.9 * (sc.end_tick + 1)


def test_replay_cli_runs(tmp_path):
    sc = consensus_scenario(robots=2)
    bag = write_scenario(tmp_path / "run", sc)
    env = dict(os.environ, ROS_DOMAIN_ID="164", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR="/tmp/roslog",
               AMENT_PREFIX_PATH=os.environ.get("AMENT_PREFIX_PATH") or sys.prefix,
               PYTHONPATH=os.pathsep.join(str(p) for p in sorted((ROOT / "src").iterdir())
                                          if (p / "setup.py").exists()))
    proc = subprocess.run([sys.executable, "-m", "experiment_manager.cli.replay", str(bag),
                           "--rate", "50", "--wait", "0"],
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert f"{sc.end_tick / 10:.1f} sim s" in proc.stdout
    proc = subprocess.run([sys.executable, "-m", "experiment_manager.cli.replay", str(bag),
                           "--rate", "0"], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "--rate must be > 0" in proc.stderr


def test_replay_loop_stops_on_request(tmp_path):
    ros_env(166)
    sc = consensus_scenario(robots=2)
    bag = write_scenario(tmp_path / "run", sc)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=166)
    stop = threading.Event()
    seen = []

    def on_message(topic, stamp):
        if topic == "/arena/run_end":
            seen.append(stamp)
            if len(seen) == 3:
                stop.set()

    try:
        stats = replay(bag, rate=1000.0, loop=True, context=ctx, stop=stop, on_message=on_message)
    finally:
        rclpy.try_shutdown(context=ctx)
    assert len(seen) == 3 and stats.loops >= 3

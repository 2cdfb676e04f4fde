"""Republish a recorded run on its original topics, paced by its simulated time.

Every message goes out as its recorded CDR bytes (``Publisher.publish(bytes)`` publishes
serialized data in rclpy 7) on a publisher of the real message type, so ``ros2 topic echo``,
Foxglove or any node see the run as it happened. ``/clock`` is republished as recorded (or,
for a bag without it, generated at every recorded timestamp), paced at ``rate`` times the
recorded sim rate: one simulated second takes ``1 / rate`` wall seconds. QoS follows the
run's publishers: the run end, states and chain status are transient local, so a late
subscriber still gets them.
"""
from __future__ import annotations

import dataclasses
import importlib
import threading
import time
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence

from experiment_manager.bags import io as bagio
from experiment_manager.bags.io import BagError

__all__ = ["replay", "ReplayStats", "message_class"]


@dataclasses.dataclass
class ReplayStats:
    published: int = 0
    per_topic: Dict[str, int] = dataclasses.field(default_factory=dict)
    loops: int = 0
    skipped_topics: List[str] = dataclasses.field(default_factory=list)
    sim_span_s: float = 0.0
    wall_s: float = 0.0


def message_class(msgtype: str):
    """The Python class of ``pkg/msg/Name`` in this ROS environment (None if not importable)."""
    try:
        pkg, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
        return None


def _qos(topic: str):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if topic in ("/arena/run_end", bagio.CONFIG_TOPIC, bagio.OUTCOME_TOPIC):
        depth, durability = 1, DurabilityPolicy.TRANSIENT_LOCAL
    elif topic.endswith("/state") or topic.endswith("/chain/status"):
        depth, durability = 100, DurabilityPolicy.TRANSIENT_LOCAL
    else:
        depth, durability = 100, DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)


def replay(bag: "str | Path", *, rate: float = 1.0, loop: bool = False, context: Any = None,
           topics: Optional[Sequence[str]] = None, stop: Optional[threading.Event] = None,
           wait_for_subscribers_s: float = 0.0, node_name: str = "bag_replay",
           on_message: Optional[Callable[[str, int], None]] = None,
           log: Callable[[str], None] = lambda s: None) -> ReplayStats:
    """Republish ``bag``; returns when it ends (or, with ``loop``, when ``stop`` is set).

    ``context``: an initialised rclpy context (default: the global one, which must be
    initialised). ``topics``: only these (``/clock`` is always kept). ``wait_for_subscribers_s``:
    wait up to this long for a first subscriber before starting.
    """
    if not rate > 0.0:
        raise ValueError(f"rate must be > 0, got {rate}")
    from rclpy.node import Node

    stop = stop or threading.Event()
    stats = ReplayStats()
    with bagio.open_reader(bag) as reader:
        conns = list(reader.connections)
        if not conns:
            raise BagError(bag, "bag holds no topics")
        wanted = [c for c in conns if topics is None or c.topic in topics or c.topic == "/clock"]
        if not wanted:
            raise BagError(bag, "none of the requested topics is in the bag: " + ", ".join(topics or ()))
        kwargs = {"context": context} if context is not None else {}
        node = Node(node_name, **kwargs)
        try:
            pubs: Dict[str, Any] = {}
            for c in wanted:
                cls = message_class(c.msgtype)
                if cls is None:
                    stats.skipped_topics.append(c.topic)
                    log(f"replay: skipping {c.topic}: message type {c.msgtype} is not available here")
                    continue
                if c.topic not in pubs:
                    pubs[c.topic] = node.create_publisher(cls, c.topic, _qos(c.topic))
            if not pubs:
                raise BagError(bag, "no topic of the bag has a message type available in this ROS "
                                    "environment: " + ", ".join(sorted({c.msgtype for c in wanted})))
            clock_pub = None
            if "/clock" not in pubs:
                from rosgraph_msgs.msg import Clock

                clock_pub = node.create_publisher(Clock, "/clock", _qos("/clock"))
            usable = [c for c in wanted if c.topic in pubs]
            if wait_for_subscribers_s > 0:
                deadline = time.monotonic() + wait_for_subscribers_s
                while time.monotonic() < deadline and not stop.is_set():
                    if any(p.get_subscription_count() > 0 for p in pubs.values()):
                        break
                    time.sleep(0.01)
            start_wall = time.monotonic()
            while not stop.is_set():
                _one_pass(reader, usable, pubs, clock_pub, rate, stop, stats, on_message)
                stats.loops += 1
                if not loop:
                    break
            stats.wall_s = time.monotonic() - start_wall
        finally:
            node.destroy_node()
    return stats


def _one_pass(reader, conns, pubs, clock_pub, rate, stop, stats, on_message) -> None:
    t0_wall = time.monotonic()
    t0_sim: Optional[int] = None
    last_clock: Optional[int] = None
    for conn, stamp, raw in reader.messages(connections=conns):
        if stop.is_set():
            return
        if t0_sim is None:
            t0_sim = stamp
        target = t0_wall + (stamp - t0_sim) / 1e9 / rate
        while True:
            delay = target - time.monotonic()
            if delay <= 0 or stop.is_set():
                break
            stop.wait(min(delay, 0.1))
        if clock_pub is not None and stamp != last_clock:
            from builtin_interfaces.msg import Time
            from rosgraph_msgs.msg import Clock

            clock_pub.publish(Clock(clock=Time(sec=stamp // 1_000_000_000,
                                               nanosec=stamp % 1_000_000_000)))
            last_clock = stamp
        pubs[conn.topic].publish(bytes(raw))
        stats.published += 1
        stats.per_topic[conn.topic] = stats.per_topic.get(conn.topic, 0) + 1
        stats.sim_span_s = max(stats.sim_span_s, (stamp - t0_sim) / 1e9)
        if on_message is not None:
            on_message(conn.topic, stamp)

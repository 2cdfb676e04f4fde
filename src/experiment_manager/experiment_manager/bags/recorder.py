"""Record a run to a rosbag2 bag (MCAP by default, sqlite3 on request) without rosbag2.

What a run bag holds:

* ``/run/config`` (std_msgs/String, YAML, sim time 0, the first message): the RunSpec, the
  node plan and the recorder settings. The same YAML is in ``metadata.yaml`` (``custom_data``
  key ``poi_run_config``, also inside the MCAP file's rosbag2 metadata record) and in
  ``run_config.yaml`` beside the storage file.
* the observer topics of the run (:func:`experiment_manager.bags.io.run_topics`): ``/clock``,
  ``/arena/poses``, ``/arena/radio``, ``/epuck_<i>/state``, for blockchain runs
  ``/epuck_<i>/chain/status`` and ``/epuck_<i>/chain/sealed``, and ``/arena/run_end``. The
  lockstep topics are not recorded.
* ``/run/outcome`` (std_msgs/String, YAML, the last message), written by :meth:`close` from
  the runner's :class:`~experiment_manager.run.outcome.RunOutcome`, for cross-checks.

Timestamps are simulated time. Every recorded type carries its own time (/clock its value,
our messages their ``tick``), and that is the bag timestamp; a message without one gets the
latest /clock value. DDS may deliver topics in different orders, so messages pass a small
reorder buffer (``reorder_window_s`` of sim time) and are written sorted by
(sim time, topic rank, arrival order within the topic): the bag's content does not depend on
delivery order. Raw CDR bytes are re-encoded canonically by default (same message, without
the publisher's uninitialised trailing padding), so two recordings of one run are identical.
Memory stays bounded: messages go to storage as they leave the buffer (MCAP chunks of 1 MiB).
"""
from __future__ import annotations

import dataclasses
import heapq
import logging
import os
import shutil
import threading
import weakref
from functools import partial
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import yaml

from experiment_manager.bags import io as bagio
from experiment_manager.bags.io import (
    CLOCK_TYPE,
    CONFIG_FILE,
    CONFIG_KEY,
    CONFIG_TOPIC,
    OUTCOME_TOPIC,
    STRING_TYPE,
    BagError,
)
from experiment_manager.run.plan import BLOCKCHAIN_APPROACHES

__all__ = [
    "BagWriter",
    "RecorderNode",
    "RunRecorder",
    "make_recorder_factory",
    "run_config_dict",
    "outcome_dict",
    "STORAGES",
    "CONFIG_FORMAT",
]

log = logging.getLogger(__name__)

STORAGES = ("mcap", "sqlite3")
#: MCAP chunk compression: "zstd" (rosbags' CompressionMode.STORAGE; every MCAP reader, rosbags'
#: included, decompresses it transparently) or "none". sqlite3 bags are never compressed.
COMPRESSIONS = ("none", "zstd")
DEFAULT_COMPRESSION = "zstd"  # bench/bags.py: costs well under 5 % of a run's CPU
CONFIG_FORMAT = "poi-run-config/1"
OUTCOME_FORMAT = "poi-run-outcome/1"
_SQLITE_COMMIT_EVERY = 5000


# --------------------------------------------------------------------------------------------
# YAML of the config and the outcome
# --------------------------------------------------------------------------------------------
def _plain(value: Any) -> Any:
    """Tuples -> lists, dataclasses -> dicts, recursively (safe_dump-able)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _plain(dataclasses.asdict(value))
    if isinstance(value, Mapping):
        return {(k if isinstance(k, (str, int, float, bool)) else str(k)): _plain(v)
                for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def run_config_dict(run: Any, plan: Any, *, storage: str = "mcap",
                    record_clock: bool = True) -> Dict[str, Any]:
    """Everything analysis needs to rebuild a run's result row from its bag alone."""
    robot_ids = [int(r["robot_id"]) for r in plan.robots]
    with_chain = bool(plan.robots) and plan.robots[0].get("approach") in BLOCKCHAIN_APPROACHES
    arena = dict(plan.arena)
    tps = int(arena.get("tick_hz") or bagio.DEFAULT_TICKS_PER_SECOND)
    return {
        "format": CONFIG_FORMAT,
        "run_id": plan.run_id,
        "run": _plain(run.to_dict() if hasattr(run, "to_dict") else run),
        "plan": {
            "arena": _plain(arena),
            "robots": _plain(list(plan.robots)),
            "controller": _plain(plan.controller),
            "majority": int(plan.majority),
            "byzantine_ids": [int(b) for b in plan.byzantine_ids],
        },
        "robot_ids": robot_ids,
        "with_chain": with_chain,
        "ticks_per_second": tps,
        "recorder": {"storage": storage, "record_clock": bool(record_clock),
                     "timestamps": "sim time from each message's tick (/clock value for /clock)"},
    }


def outcome_dict(outcome: Any) -> Dict[str, Any]:
    data = _plain(outcome)
    if isinstance(data, dict):
        data = dict(data, format=OUTCOME_FORMAT)
        if isinstance(data.get("chains"), dict):
            data["chains"] = {int(k): v for k, v in data["chains"].items()}
    return data


def _dump(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=True, default_flow_style=False, allow_unicode=True)


# --------------------------------------------------------------------------------------------
# QoS the recorder requests and the bag advertises
# --------------------------------------------------------------------------------------------
def _qos_kind(topic: str) -> Tuple[bool, int]:
    """(transient_local, depth) of a recorded topic (matches the publishers of the run)."""
    if topic == "/arena/run_end" or topic in (CONFIG_TOPIC, OUTCOME_TOPIC):
        return True, 1
    if topic.endswith("/state") or topic.endswith("/chain/status"):
        return True, 100
    return False, 1000


def _bag_qos(topic: str):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    latched, depth = _qos_kind(topic)
    zero = QosTime(0, 0)
    return [Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE,
                QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
                zero, zero, QosLiveliness.AUTOMATIC, zero, False)]


# --------------------------------------------------------------------------------------------
# The writer (no ROS): reorder buffer + rosbags Writer
# --------------------------------------------------------------------------------------------
def _prepare_dir(bag_dir: Path, overwrite: bool) -> None:
    if not bag_dir.exists():
        bag_dir.parent.mkdir(parents=True, exist_ok=True)
        return
    if not overwrite:
        raise BagError(bag_dir, "exists already (pass overwrite=True to replace it)")
    if bag_dir.is_dir():
        entries = list(bag_dir.iterdir())
        ours = all(e.name in ("metadata.yaml", CONFIG_FILE) or e.suffix in (".mcap", ".db3")
                   or e.name.endswith((".db3-journal", ".db3-wal", ".db3-shm", ".tmp"))
                   for e in entries)
        if not ours:
            raise BagError(bag_dir, "exists and holds files that are not a bag's; not removing it")
        shutil.rmtree(bag_dir)
    else:
        raise BagError(bag_dir, "exists and is not a directory")


class BagWriter:
    """A rosbag2 bag being written: topics, a sim-time reorder buffer, config and outcome.

    Thread-safe (one lock). ``write(topic, raw)`` takes the raw CDR bytes as received.
    """

    def __init__(self, bag_dir: "os.PathLike[str] | str", *, config: Optional[Mapping] = None,
                 storage: str = "mcap", ticks_per_second: int = bagio.DEFAULT_TICKS_PER_SECOND,
                 reorder_window_s: float = 30.0, canonical: bool = True,
                 overwrite: bool = False, compression: str = "none") -> None:
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        if storage not in STORAGES:
            raise ValueError(f"storage must be one of {', '.join(STORAGES)}, got {storage!r}")
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}")
        self.compression = compression if storage == "mcap" else "none"
        self.bag_dir = Path(bag_dir)
        self.storage = storage
        self.tps = int(ticks_per_second)
        self.window_ns = int(float(reorder_window_s) * 1e9)
        self.canonical = canonical
        self.typestore = bagio.make_typestore()
        self._lock = threading.RLock()
        self._heap: List[Tuple[int, tuple, int, str, bytes]] = []
        self._seq = 0
        self._high_ns = 0
        self._clock_ns = 0
        self._last_written_ns = 0
        self._connections: Dict[str, Any] = {}
        self._types: Dict[str, str] = {}
        self.counts: Dict[str, int] = {}
        self.late_messages = 0
        self.undecodable = 0
        self.dropped_after_close = 0
        self._since_commit = 0
        self.closed = False
        self.config_text = _dump(_plain(config)) if config is not None else None

        _prepare_dir(self.bag_dir, overwrite)
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self._writer = Writer(self.bag_dir, version=9, storage_plugin=plugin)
        if self.compression == "zstd":  # zstd-compressed MCAP chunks, not a compressed file
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        if self.config_text is not None:
            self._writer.set_custom_data(CONFIG_KEY, self.config_text)
        self._writer.open()
        if self.config_text is not None:
            (self.bag_dir / CONFIG_FILE).write_text(self.config_text, encoding="utf-8")
            self.add_topic(CONFIG_TOPIC, STRING_TYPE)
            self.write(CONFIG_TOPIC, bagio.string_cdr(self.config_text), stamp_ns=0)

    # -- topics --------------------------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str) -> None:
        with self._lock:
            if topic in self._connections:
                if self._types[topic] != msgtype:
                    raise ValueError(f"topic {topic} already recorded as {self._types[topic]}")
                return
            if msgtype not in self.typestore.fielddefs:
                raise BagError(self.bag_dir, f"message type {msgtype} of topic {topic} is unknown "
                                             "(no definition to store in the bag)")
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self.typestore, offered_qos_profiles=_bag_qos(topic))
            self._types[topic] = msgtype
            self.counts[topic] = 0

    @property
    def topics(self) -> Dict[str, str]:
        return dict(self._types)

    # -- messages ------------------------------------------------------------------------
    def _canonical(self, msgtype: str, raw: bytes) -> bytes:
        if msgtype == CLOCK_TYPE and len(raw) >= 12:
            return bytes(raw[:12])  # header + int32 sec + uint32 nanosec, no padding
        try:
            return bytes(self.typestore.serialize_cdr(
                self.typestore.deserialize_cdr(raw, msgtype), msgtype))
        except Exception:  # noqa: BLE001 - keep what arrived, count it
            self.undecodable += 1
            return bytes(raw)

    def write(self, topic: str, raw: bytes, stamp_ns: Optional[int] = None) -> None:
        """Queue one message; ``stamp_ns`` defaults to the sim time the message carries."""
        with self._lock:
            if self.closed:
                self.dropped_after_close += 1
                return
            msgtype = self._types.get(topic)
            if msgtype is None:
                raise KeyError(f"topic {topic} was not added to the bag")
            raw = bytes(raw)
            if stamp_ns is None:
                stamp_ns = bagio.stamp_from_raw(msgtype, raw, self.tps)
                if stamp_ns is None:
                    stamp_ns = self._clock_ns
            if msgtype == CLOCK_TYPE:
                self._clock_ns = max(self._clock_ns, stamp_ns)
            data = self._canonical(msgtype, raw) if self.canonical else raw
            heapq.heappush(self._heap, (int(stamp_ns), bagio.topic_rank(topic), self._seq, topic,
                                        data))
            self._seq += 1
            if stamp_ns > self._high_ns:
                self._high_ns = stamp_ns
                self._flush_until(self._high_ns - self.window_ns)

    def _flush_until(self, limit_ns: Optional[int]) -> None:
        heap = self._heap
        while heap and (limit_ns is None or heap[0][0] <= limit_ns):
            stamp, _, _, topic, data = heapq.heappop(heap)
            if stamp < self._last_written_ns:
                self.late_messages += 1
            else:
                self._last_written_ns = stamp
            self._writer.write(self._connections[topic], stamp, data)
            self.counts[topic] += 1
            self._since_commit += 1
        if self._since_commit >= _SQLITE_COMMIT_EVERY:
            self._since_commit = 0
            conn = getattr(getattr(self._writer, "storage", None), "conn", None)
            if conn is not None:  # sqlite3: make progress durable (rosbags commits only at close)
                conn.commit()

    def flush(self) -> None:
        """Write everything buffered (call when no earlier message can still arrive)."""
        with self._lock:
            if not self.closed:
                self._flush_until(None)

    @property
    def end_ns(self) -> int:
        return max(self._high_ns, self._last_written_ns)

    @property
    def message_count(self) -> int:
        return sum(self.counts.values()) + len(self._heap)

    def close(self, outcome: Any = None) -> None:
        """Flush, write ``/run/outcome`` (when given) last, close the storage and metadata."""
        with self._lock:
            if self.closed:
                return
            self._flush_until(None)
            if outcome is not None:
                data = outcome_dict(outcome)
                end_ns = self.end_ns
                tick = data.get("end_tick") if isinstance(data, dict) else None
                if isinstance(tick, int):
                    end_ns = max(end_ns, bagio.tick_to_ns(tick, self.tps))
                self.add_topic(OUTCOME_TOPIC, STRING_TYPE)
                text = _dump(data)
                self._writer.write(self._connections[OUTCOME_TOPIC], end_ns, bagio.string_cdr(text))
                self.counts[OUTCOME_TOPIC] += 1
            self.closed = True
            self._writer.close()

    def abort(self) -> None:
        """Close without an outcome (used when the recorder is dropped unclosed)."""
        try:
            self.close(None)
        except Exception:  # noqa: BLE001
            log.exception("closing bag %s failed", self.bag_dir)

    def stats(self) -> Dict[str, Any]:
        return {"bag": str(self.bag_dir), "storage": self.storage, "compression": self.compression,
                "messages": self.message_count,
                "per_topic": dict(self.counts), "late_messages": self.late_messages,
                "undecodable": self.undecodable, "dropped_after_close": self.dropped_after_close}


# --------------------------------------------------------------------------------------------
# The ROS node
# --------------------------------------------------------------------------------------------
def _import_msg_class(msgtype: str):
    import importlib

    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def rclpy_qos(topic: str):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    latched, depth = _qos_kind(topic)
    # Transient local only where every publisher offers it (a transient-local reader does not
    # match a volatile writer); large depth so a busy executor never loses a sample.
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(depth, 100),
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


try:
    from rclpy.node import Node as _Node
except ImportError:  # pragma: no cover - analysis without ROS still imports this module
    _Node = object  # type: ignore


class RecorderNode(_Node):  # type: ignore[misc, valid-type]
    """Subscribes (raw) to a run's observer topics and hands the bytes to a :class:`BagWriter`.

    Works in any executor (the composed run's, a supervisor's, its own). Messages the
    executor had not dispatched yet when the run loop stopped are taken in :meth:`drain`,
    which :meth:`destroy_node` calls, so the last messages of a run (final states, RunEnd)
    are never lost to event ordering.
    """

    def __init__(self, writer: BagWriter, robot_ids: Iterable[int], with_chain: bool, *,
                 record_clock: bool = True, extra_topics: Sequence[Tuple[str, str]] = (),
                 node_name: str = "run_recorder", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.writer = writer
        self._subs = []
        self._destroyed = False
        self.drained_messages = 0  # taken by drain(), not dispatched by an executor
        topics = bagio.run_topics(robot_ids, with_chain, record_clock) + list(extra_topics)
        for topic, msgtype in topics:
            writer.add_topic(topic, msgtype)
            sub = self.create_subscription(_import_msg_class(msgtype), topic,
                                           partial(self._on_raw, topic), rclpy_qos(topic),
                                           raw=True)
            self._subs.append((topic, sub))

    def _on_raw(self, topic: str, raw: bytes) -> None:
        self.writer.write(topic, raw)

    def drain(self) -> int:
        """Take every message still waiting in the subscriptions' queues; returns how many."""
        if self._destroyed:
            return 0
        taken = 0
        for topic, sub in self._subs:
            while True:
                try:
                    with sub.handle:
                        info = sub.handle.take_message(sub.msg_type, sub.raw)
                except Exception:  # noqa: BLE001 - destroyed handle or context: nothing left
                    break
                if info is None:
                    break
                self.writer.write(topic, info[0])
                taken += 1
        self.drained_messages += taken
        return taken

    def destroy_node(self) -> None:
        if not self._destroyed:
            try:
                self.drain()
            except Exception:  # noqa: BLE001
                log.exception("draining the recorder failed")
            self._destroyed = True
        super().destroy_node()


# --------------------------------------------------------------------------------------------
# What the sweep uses
# --------------------------------------------------------------------------------------------
class RunRecorder:
    """One run's recording: creates the :class:`RecorderNode` on demand, closes the bag.

    ``extra_nodes(context)`` (for ``run_composed(..., extra_nodes=...)``) opens the bag and
    returns ``[RecorderNode]`` in that context; :meth:`close` drains what is left, writes
    ``/run/outcome`` and closes the bag. Close is idempotent; a recorder dropped without close
    still finalises its bag (without outcome) when garbage collected or at exit.
    """

    def __init__(self, bag_dir: "os.PathLike[str] | str", config: Mapping[str, Any], *,
                 storage: str = "mcap", record_clock: bool = True,
                 reorder_window_s: float = 30.0, overwrite: bool = True, compression: str = "none") -> None:
        if storage not in STORAGES:
            raise ValueError(f"storage must be one of {', '.join(STORAGES)}, got {storage!r}")
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}")
        self.compression = compression
        self.bag_dir = Path(bag_dir)
        self.config = dict(config)
        self.storage = storage
        self.record_clock = record_clock
        self.reorder_window_s = reorder_window_s
        self.overwrite = overwrite
        self.writer: Optional[BagWriter] = None
        self.node: Optional[RecorderNode] = None
        self._finalizer = None
        self.attempts = 0  # recordings discarded because the run was retried

    def open(self) -> BagWriter:
        if self.writer is None:
            self.writer = BagWriter(self.bag_dir, config=self.config, storage=self.storage,
                                    ticks_per_second=int(self.config.get("ticks_per_second") or 10),
                                    reorder_window_s=self.reorder_window_s,
                                    overwrite=self.overwrite or self.attempts > 0,
                                    compression=self.compression)
            self._finalizer = weakref.finalize(self, BagWriter.abort, self.writer)
        return self.writer

    def create_node(self, context: Any = None, **kwargs: Any) -> RecorderNode:
        """The recorder node in ``context`` (opens the bag).

        Called again (the sweep retries a failed run from scratch), it discards the previous
        attempt's recording and starts a fresh bag, so the bag holds exactly the run that
        produced the outcome.
        """
        if self.writer is not None:
            self._discard()
        writer = self.open()
        if context is not None:
            kwargs["context"] = context
        self.node = RecorderNode(writer, self.config["robot_ids"], bool(self.config["with_chain"]),
                                 record_clock=self.record_clock, **kwargs)
        return self.node

    def _discard(self) -> None:
        old, self.writer, self.node = self.writer, None, None
        if self._finalizer is not None:
            self._finalizer.detach()
            self._finalizer = None
        try:
            old.close(None)
        except Exception:  # noqa: BLE001 - it is thrown away anyway
            log.exception("closing the abandoned bag %s failed", self.bag_dir)
        self.attempts += 1
        log.info("recorder: discarding the recording of a failed attempt in %s", self.bag_dir)

    def extra_nodes(self, context: Any = None) -> List[Any]:
        return [self.create_node(context)]

    def close(self, outcome: Any = None) -> Optional[Path]:
        """Drain the node if it is still alive, write the outcome, close the bag."""
        if self.writer is None:
            return None
        if self.node is not None:
            try:
                self.node.drain()
            except Exception:  # noqa: BLE001
                log.exception("draining the recorder failed")
        self.writer.close(outcome)
        if self._finalizer is not None:
            self._finalizer.detach()
        return self.bag_dir

    @property
    def stats(self) -> Dict[str, Any]:
        return self.writer.stats() if self.writer is not None else {}


def make_recorder_factory(run: Any, plan: Any, bag_dir: "os.PathLike[str] | str", *,
                          storage: Optional[str] = None, record_clock: bool = True,
                          compression: Optional[str] = None,
                          ) -> Tuple[RunRecorder, Callable[[Any], List[Any]]]:
    """``(recorder, extra_nodes)`` for one run, as ``sweep.worker.execute_run`` expects.

    ``storage`` defaults to ``$POI_BAG_STORAGE`` or ``mcap``; ``compression`` (MCAP chunks) to
    ``$POI_BAG_COMPRESSION`` or :data:`DEFAULT_COMPRESSION`. An existing bag at ``bag_dir``
    (from an interrupted attempt) is replaced, like the run's state directory.
    """
    storage = storage or os.environ.get("POI_BAG_STORAGE") or "mcap"
    compression = compression or os.environ.get("POI_BAG_COMPRESSION") or DEFAULT_COMPRESSION
    config = run_config_dict(run, plan, storage=storage, record_clock=record_clock)
    recorder = RunRecorder(bag_dir, config, storage=storage, record_clock=record_clock, compression=compression)
    return recorder, recorder.extra_nodes

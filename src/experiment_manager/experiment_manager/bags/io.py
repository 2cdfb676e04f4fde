"""Shared bag helpers: the typestore with our types, topic names, timestamps, opening bags.

Bags are rosbag2 (format version 9) written and read with ``rosbags`` (no rosbag2 needed):
MCAP by default, sqlite3 on request. The project's own message types are registered from the
``.msg`` files the running ROS environment was built from (``share/poi_interfaces/msg`` on
``AMENT_PREFIX_PATH``; the source tree ``msg/msg`` only as a fallback), so a bag carries the
definitions of exactly the bytes it holds and ``AnyReader`` decodes it with no registration.

No rclpy import here: analysis and tests run without ROS.
"""
from __future__ import annotations

import contextlib
import functools
import os
import struct
import sys
from pathlib import Path
from typing import Any, Dict, Iterable, Iterator, List, Optional, Tuple

__all__ = [
    "BagError",
    "POI_PACKAGE",
    "CLOCK_TYPE",
    "STRING_TYPE",
    "CONFIG_TOPIC",
    "OUTCOME_TOPIC",
    "CONFIG_KEY",
    "CONFIG_FILE",
    "DEFAULT_TICKS_PER_SECOND",
    "msg_type",
    "find_msg_dir",
    "poi_types",
    "make_typestore",
    "run_topics",
    "topic_rank",
    "state_topic",
    "chain_status_topic",
    "sealed_topic",
    "robot_of_topic",
    "tick_to_ns",
    "ns_to_tick",
    "stamp_from_raw",
    "string_cdr",
    "find_bags",
    "is_bag",
    "storage_files",
    "open_reader",
    "bag_size_per_sim_minute",
]

POI_PACKAGE = "poi_interfaces"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
STRING_TYPE = "std_msgs/msg/String"
CONFIG_TOPIC = "/run/config"
OUTCOME_TOPIC = "/run/outcome"
CONFIG_KEY = "poi_run_config"  # key in metadata.yaml custom_data
CONFIG_FILE = "run_config.yaml"  # written beside the storage file in the bag directory
DEFAULT_TICKS_PER_SECOND = 10
STORAGE_SUFFIXES = (".mcap", ".db3")


class BagError(Exception):
    """A bag cannot be used: the message names the file and what is missing or wrong."""

    def __init__(self, path: "os.PathLike[str] | str", problem: str) -> None:
        self.path = os.fspath(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


def msg_type(name: str) -> str:
    """``RobotState`` -> ``poi_interfaces/msg/RobotState``."""
    return f"{POI_PACKAGE}/msg/{name}"


# --------------------------------------------------------------------------------------------
# Types
# --------------------------------------------------------------------------------------------
def _candidate_msg_dirs() -> List[Path]:
    dirs: List[Path] = []
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / "share" / POI_PACKAGE / "msg")
    dirs.append(Path(sys.prefix) / "share" / POI_PACKAGE / "msg")
    # src/experiment_manager/experiment_manager/bags/io.py -> <repo>/msg/msg
    dirs.append(Path(__file__).resolve().parents[3] / "msg" / "msg")
    return dirs


def find_msg_dir() -> Path:
    """The directory holding poi_interfaces' ``.msg`` files (installed share first)."""
    for d in _candidate_msg_dirs():
        if d.is_dir() and any(d.glob("*.msg")):
            return d
    raise FileNotFoundError(
        "poi_interfaces .msg files not found (looked in "
        + ", ".join(str(d) for d in _candidate_msg_dirs()) + ")")


@functools.lru_cache(maxsize=None)
def _poi_types_cached(msg_dir: str) -> Tuple[Tuple[str, Any], ...]:
    from rosbags.typesys import get_types_from_msg

    types: Dict[str, Any] = {}
    for path in sorted(Path(msg_dir).glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(encoding="utf-8"), msg_type(path.stem)))
    return tuple(types.items())


def poi_types(msg_dir: "os.PathLike[str] | str | None" = None) -> Dict[str, Any]:
    """rosbags type definitions of every poi_interfaces message."""
    return dict(_poi_types_cached(os.fspath(msg_dir or find_msg_dir())))


@functools.lru_cache(maxsize=None)
def _typestore_cached(msg_dir: str):
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(dict(_poi_types_cached(msg_dir)))
    return store


def make_typestore(msg_dir: "os.PathLike[str] | str | None" = None):
    """A Jazzy typestore with the poi_interfaces types registered (cached per msg dir)."""
    return _typestore_cached(os.fspath(msg_dir or find_msg_dir()))


# --------------------------------------------------------------------------------------------
# Topics
# --------------------------------------------------------------------------------------------
def state_topic(rid: int) -> str:
    return f"/epuck_{rid}/state"


def chain_status_topic(rid: int) -> str:
    return f"/epuck_{rid}/chain/status"


def sealed_topic(rid: int) -> str:
    return f"/epuck_{rid}/chain/sealed"


def robot_of_topic(topic: str) -> Optional[int]:
    """``/epuck_3/state`` -> 3 (None for non-robot topics)."""
    if not topic.startswith("/epuck_"):
        return None
    head = topic[len("/epuck_"):].split("/", 1)[0]
    return int(head) if head.isdigit() else None


def run_topics(robot_ids: Iterable[int], with_chain: bool,
               record_clock: bool = True) -> List[Tuple[str, str]]:
    """(topic, type) of everything a run recording holds, in canonical order.

    The lockstep topics (/epuck_<i>/sense, /arena/commands) are deliberately absent.
    """
    out: List[Tuple[str, str]] = []
    if record_clock:
        out.append(("/clock", CLOCK_TYPE))
    out += [("/arena/poses", msg_type("Poses")), ("/arena/radio", msg_type("RadioSummary"))]
    ids = sorted(int(r) for r in robot_ids)
    out += [(state_topic(r), msg_type("RobotState")) for r in ids]
    if with_chain:
        out += [(chain_status_topic(r), msg_type("ChainStatus")) for r in ids]
        out += [(sealed_topic(r), msg_type("SealedBlock")) for r in ids]
    out.append(("/arena/run_end", msg_type("RunEnd")))
    return out


def topic_rank(topic: str) -> Tuple[int, int, str]:
    """Sort key among messages of one timestamp: config, clock, arena observers, robots, end."""
    fixed = {CONFIG_TOPIC: 0, "/clock": 1, "/arena/poses": 2, "/arena/radio": 3,
             "/arena/run_end": 8, OUTCOME_TOPIC: 9}
    if topic in fixed:
        return (fixed[topic], 0, topic)
    rid = robot_of_topic(topic)
    if rid is not None:
        kind = 4 if topic.endswith("/state") else 5 if topic.endswith("/chain/status") else 6
        return (kind, rid, topic)
    return (7, 0, topic)


# --------------------------------------------------------------------------------------------
# Timestamps: deterministic sim time, from the message's own tick
# --------------------------------------------------------------------------------------------
def tick_to_ns(tick: int, ticks_per_second: int = DEFAULT_TICKS_PER_SECOND) -> int:
    """Sim time of a tick in ns, computed exactly as the arena stamps /clock."""
    tps = int(ticks_per_second)
    return (tick // tps) * 1_000_000_000 + (tick % tps) * (1_000_000_000 // tps)


def ns_to_tick(ns: int, ticks_per_second: int = DEFAULT_TICKS_PER_SECOND) -> int:
    tps = int(ticks_per_second)
    sec, rest = divmod(int(ns), 1_000_000_000)
    return sec * tps + rest // (1_000_000_000 // tps)


# Offset of the uint64 ``tick`` field inside the CDR payload (after the 4-byte encapsulation
# header; XCDR1 aligns to the field size relative to the payload start).
_TICK_OFFSET = {
    msg_type("RobotState"): 8,  # uint32 id, pad, uint64 tick
    msg_type("ChainStatus"): 8,  # uint32 robot_id, pad, uint64 tick
    msg_type("SealedBlock"): 8,  # uint32 robot_id, pad, uint64 tick
    msg_type("Poses"): 0,
    msg_type("RadioSummary"): 0,
    msg_type("RunEnd"): 0,
}


def stamp_from_raw(msgtype: str, raw: bytes,
                   ticks_per_second: int = DEFAULT_TICKS_PER_SECOND) -> Optional[int]:
    """The sim time (ns) a message carries itself, read from its CDR bytes; None if it has none.

    /clock gives its own time; our messages give their ``tick``. Reading a few bytes keeps the
    recorder cheap; a test checks it against rclpy's serializer.
    """
    if len(raw) < 4:
        return None
    endian = "<" if raw[1] & 1 else ">"
    if msgtype == CLOCK_TYPE:
        if len(raw) < 12:
            return None
        sec, nsec = struct.unpack_from(endian + "iI", raw, 4)
        return sec * 1_000_000_000 + nsec
    off = _TICK_OFFSET.get(msgtype)
    if off is None or len(raw) < 4 + off + 8:
        return None
    (tick,) = struct.unpack_from(endian + "Q", raw, 4 + off)
    return tick_to_ns(tick, ticks_per_second)


def string_cdr(text: str) -> bytes:
    """CDR bytes of a std_msgs/msg/String (what rclpy's serialize_message gives)."""
    store = make_typestore()
    cls = store.types[STRING_TYPE]
    return bytes(store.serialize_cdr(cls(data=text), STRING_TYPE))


# --------------------------------------------------------------------------------------------
# Finding and opening bags
# --------------------------------------------------------------------------------------------
def is_bag(path: "os.PathLike[str] | str") -> bool:
    """A rosbag2 directory (metadata.yaml or a storage file inside) or a .mcap/.db3 file."""
    p = Path(path)
    if p.is_file():
        return p.suffix in STORAGE_SUFFIXES
    if p.is_dir():
        if (p / "metadata.yaml").exists():
            return True
        return any(c.suffix in STORAGE_SUFFIXES and c.is_file() for c in p.iterdir())
    return False


def find_bags(path: "os.PathLike[str] | str") -> List[Path]:
    """The bags at ``path``: itself if it is a bag, else every bag below it (sorted).

    Raises :class:`BagError` when there is nothing to read.
    """
    p = Path(path)
    if not p.exists():
        raise BagError(p, "no such file or directory")
    if is_bag(p):
        return [p]
    if p.is_file():
        raise BagError(p, f"not a bag (expected a rosbag2 directory or a "
                          f"{'/'.join(STORAGE_SUFFIXES)} file)")
    found: List[Path] = []
    for root, dirs, files in os.walk(p):
        dirs.sort()
        r = Path(root)
        if r != p and is_bag(r):
            found.append(r)
            dirs[:] = []  # do not descend into a bag
    if not found:
        raise BagError(p, "no bags found (no directory with metadata.yaml or "
                          f"{'/'.join(STORAGE_SUFFIXES)} file below it)")
    return found


def storage_files(bag: "os.PathLike[str] | str") -> List[Path]:
    """The storage files of a bag (from metadata.yaml when present)."""
    p = Path(bag)
    if p.is_file():
        return [p]
    meta = p / "metadata.yaml"
    if meta.exists():
        import yaml

        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            return [p / Path(f).name for f in info["relative_file_paths"]]
        except Exception as exc:  # noqa: BLE001
            raise BagError(meta, f"unreadable metadata.yaml: {exc}") from None
    return sorted(c for c in p.iterdir() if c.suffix in STORAGE_SUFFIXES)


@contextlib.contextmanager
def open_reader(path: "os.PathLike[str] | str") -> Iterator[Any]:
    """``with open_reader(p) as reader:`` an open ``rosbags.highlevel.AnyReader`` on one bag;
    every failure to open it becomes a :class:`BagError` naming the file and the problem."""
    from rosbags.highlevel import AnyReader

    p = Path(path)
    if not p.exists():
        raise BagError(p, "no such file or directory")
    if p.is_dir() and not (p / "metadata.yaml").exists():
        storage = sorted(c for c in p.iterdir() if c.suffix in STORAGE_SUFFIXES)
        if not storage:
            raise BagError(p, "not a bag: no metadata.yaml and no .mcap/.db3 file")
        if len(storage) > 1:
            raise BagError(p, "no metadata.yaml (the recording was not closed?) and several "
                              "storage files; open one of them directly")
        p = storage[0]  # an unclosed recording: try its storage file alone
    for f in storage_files(p):
        if not f.exists():
            raise BagError(f, "storage file listed in metadata.yaml is missing")
        if f.stat().st_size == 0:
            raise BagError(f, "storage file is empty (truncated recording?)")
        if f.suffix == ".mcap" and not _mcap_complete(f):
            raise BagError(f, "truncated MCAP file: it does not end with the MCAP magic (the "
                              "recording was cut off or the file was truncated)")
    # The default typestore (Jazzy + our types) is used only by bags without any definitions.
    reader = AnyReader([p], default_typestore=make_typestore())
    try:
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises many kinds; all mean "bad bag"
        target = storage_files(p)[0] if storage_files(p) else p
        raise BagError(target, f"cannot open bag: {_describe(exc)}") from None
    try:
        yield reader
    finally:
        reader.close()


_MCAP_MAGIC = b"\x89MCAP0\r\n"


def _mcap_complete(path: Path) -> bool:
    with open(path, "rb") as fh:
        head = fh.read(8)
        if head != _MCAP_MAGIC:
            return False
        fh.seek(0, os.SEEK_END)
        if fh.tell() < 16:
            return False
        fh.seek(-8, os.SEEK_END)
        return fh.read(8) == _MCAP_MAGIC


def _describe(exc: BaseException) -> str:
    text = " ".join(str(a) for a in exc.args) or type(exc).__name__
    low = text.lower()
    if "hash mismatch" in low:
        name = text.split("'")[1] if text.count("'") >= 2 else "?"
        return (f"unknown message type {name}: the bag's definition of it does not match its "
                f"type hash ({text})")
    if "no type definitions" in low:
        return f"unknown message types: the bag carries no definitions ({text})"
    if any(k in low for k in ("magic", "truncat", "unexpected end", "footer", "end of file",
                              "not a database", "malformed", "eof", "short read", "invalid")):
        return f"truncated or corrupt file ({text})"
    return text


def bag_size_per_sim_minute(bag_dir: "os.PathLike[str] | str") -> float:
    """Bytes of storage per simulated minute of a recorded run.

    Size = the storage files (metadata.yaml and run_config.yaml are a few KiB and excluded);
    sim time = the last message's timestamp (bags of runs start at sim time 0).
    """
    files = storage_files(bag_dir)
    if not files:
        raise BagError(bag_dir, "no storage file")
    size = sum(f.stat().st_size for f in files if f.exists())
    with open_reader(bag_dir) as reader:
        if not reader.message_count:
            raise BagError(bag_dir, "bag holds no messages")
        end_ns = reader.end_time - 1  # rosbags' end time is exclusive
    minutes = end_ns / 60e9  # a run's sim time starts at 0
    if minutes <= 0:
        raise BagError(bag_dir, "bag spans no simulated time")
    return size / minutes

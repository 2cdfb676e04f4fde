"""Shared helpers of the test_bags_* tests (and test_foxglove): synthetic run bags written with rosbags.

Its quick self-checks are test/experiment_manager/test_bags_helpers.py.
"""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Dict, List, Sequence, Tuple

import numpy as np

from experiment_manager.bags import io as bagio
from experiment_manager.bags.recorder import BagWriter, run_config_dict

RS = bagio.msg_type("RobotState")
CS = bagio.msg_type("ChainStatus")
RE = bagio.msg_type("RunEnd")

def ros_env(domain_id: int) -> None:
    """Environment for rclpy in this test process (call before rclpy.init)."""
    import sys

    os.environ.setdefault("AMENT_PREFIX_PATH", os.environ.get("VIRTUAL_ENV") or sys.prefix)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_LOG_DIR", "/tmp/roslog")
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)


def make_msg(msgtype: str, **fields):
    """A rosbags message of ``msgtype``; missing fields get zero values, unknown ones are
    dropped (the installed interface may lag the source tree by a field)."""
    store = bagio.make_typestore()
    cls = store.types[msgtype]
    kwargs = {}
    for f in dataclasses.fields(cls):
        ftype = str(f.type)
        if f.name.startswith("__") or "ClassVar" in ftype:
            continue
        if f.name in fields:
            value = fields[f.name]
            if "ndarray" in ftype:
                dtype = ftype.split("np.dtype[np.")[1].split("]")[0]
                value = np.asarray(list(value) if not isinstance(value, (bytes, bytearray))
                                   else list(value), dtype=dtype)
            kwargs[f.name] = value
        elif "ndarray" in ftype:
            dtype = ftype.split("np.dtype[np.")[1].split("]")[0]
            kwargs[f.name] = np.asarray([], dtype=dtype)
        elif ftype in ("int",):
            kwargs[f.name] = 0
        elif ftype == "float":
            kwargs[f.name] = 0.0
        elif ftype == "bool":
            kwargs[f.name] = False
        elif ftype == "str":
            kwargs[f.name] = ""
        elif "list" in ftype:
            kwargs[f.name] = []
        else:
            raise TypeError(f"make_msg: cannot default field {f.name}: {ftype}")
    return cls(**kwargs)


def cdr(msgtype: str, **fields) -> bytes:
    store = bagio.make_typestore()
    return bytes(store.serialize_cdr(make_msg(msgtype, **fields), msgtype))


def clock_cdr(tick: int, tps: int = 10) -> bytes:
    store = bagio.make_typestore()
    ns = bagio.tick_to_ns(tick, tps)
    msg = store.types[bagio.CLOCK_TYPE](
        clock=store.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9))
    return bytes(store.serialize_cdr(msg, bagio.CLOCK_TYPE))


def make_run(robots: int = 4, approach: str = "classical", byzantine: int = 0,
             difficulty: float = 0.52, max_time: float = 100.0, **extra):
    from experiment_manager.run.plan import plan_run
    from experiment_manager.spec.grid import expand_grid
    from experiment_manager.spec.load import load_sweep

    spec = load_sweep(None, dict({"robots": robots, "approach": [approach], "byzantine": [byzantine],
                                  "difficulty": [difficulty], "repetitions": 1,
                                  "max_time": max_time, "out": "/tmp/unused", "record": True},
                                 **extra))
    run = expand_grid(spec)[0]
    return run, plan_run(run)


@dataclasses.dataclass
class Scenario:
    """A run written straight to a bag: state changes, the verdict, chain statuses."""

    run: object
    plan: object
    changes: List[Tuple[int, int, int]]  # (tick published, robot, new opinion)
    end_tick: int
    consensus: bool
    opinion: int
    reason: str
    white: int
    black: int
    chain: Dict[int, dict] = dataclasses.field(default_factory=dict)  # robot -> final status
    wall_s: float = 1.25

    @property
    def robot_ids(self) -> List[int]:
        return [int(r["robot_id"]) for r in self.plan.robots]

    def initial(self, rid: int) -> int:
        return int(self.plan.robots[rid]["initial_opinion"])

    def byzantine(self, rid: int) -> bool:
        return bool(self.plan.robots[rid]["byzantine"])


def consensus_scenario(robots: int = 4, approach: str = "classical", **kw) -> Scenario:
    """Initial opinions alternate white/black; the black robots turn white one by one; the last
    change is published at tick 57, so the arena sees consensus (white) at tick 58."""
    run, plan = make_run(robots=robots, approach=approach, **kw)
    sc = Scenario(run, plan, [], 58, True, 0, "consensus", 0, 0)
    blacks = [r for r in sc.robot_ids if sc.initial(r) == 1 and not sc.byzantine(r)]
    ticks = list(range(57 - 10 * (len(blacks) - 1), 58, 10))
    sc.changes = [(t, r, 0) for t, r in zip(ticks, blacks)]
    # a white robot wavers and returns before the end
    sc.changes.insert(0, (5, 0, 1))
    sc.changes.insert(1, (9, 0, 0))
    sc.changes.sort()
    sc.white = sum(1 for r in sc.robot_ids if not sc.byzantine(r))
    if approach != "classical":
        sc.chain = {r: dict(height=10 + r, forks=1, reorgs=r, orphaned_blocks=2 * r,
                            rejected_blocks=1, deferred_blocks=2, equivocations=r % 2, txs_sent=3 + r,
                            blocks_sealed=2, seal_cpu_s=0.5,
                            verify_cpu_s=0.25, head_hash=bytes([r]) * 32, engine=approach)
                    for r in sc.robot_ids}
    return sc


def write_scenario(bag_dir: Path, sc: Scenario, *, storage: str = "mcap", run_end: bool = True,
                   outcome: bool = True, clock: bool = True, shuffle: bool = True,
                   skip_states_of: Sequence[int] = (), compression: str = "none") -> Path:
    """Write ``sc`` as the recorder would (BagWriter: sim-time stamps, reorder buffer)."""
    from experiment_manager.run.outcome import ChainFigures, RunOutcome

    with_chain = bool(sc.chain)
    config = run_config_dict(sc.run, sc.plan, storage=storage)
    w = BagWriter(bag_dir, config=config, storage=storage, compression=compression)
    for topic, msgtype in bagio.run_topics(sc.robot_ids, with_chain, record_clock=clock):
        w.add_topic(topic, msgtype)
    msgs: List[Tuple[int, str, bytes]] = []
    current = {r: sc.initial(r) for r in sc.robot_ids}
    for r in sc.robot_ids:
        if r in skip_states_of:
            continue
        msgs.append((0, bagio.state_topic(r), cdr(RS, id=r, tick=0, opinion=current[r],
                                                   quality=0.5, byzantine=sc.byzantine(r))))
    for tick, r, op in sc.changes:
        current[r] = op
        if r in skip_states_of:
            continue
        msgs.append((tick, bagio.state_topic(r), cdr(RS, id=r, tick=tick, opinion=op, quality=0.75,
                                                      phase=1, byzantine=sc.byzantine(r))))
    for r in sc.robot_ids:
        if r in skip_states_of:
            continue
        msgs.append((sc.end_tick, bagio.state_topic(r),
                     cdr(RS, id=r, tick=sc.end_tick, opinion=current[r], quality=0.75,
                         byzantine=sc.byzantine(r), final=True)))
    for r, st in sc.chain.items():
        msgs.append((sc.end_tick // 2, bagio.chain_status_topic(r),
                     cdr(CS, robot_id=r, tick=sc.end_tick // 2, engine=st["engine"], height=1)))
        msgs.append((sc.end_tick, bagio.chain_status_topic(r),
                     cdr(CS, robot_id=r, tick=sc.end_tick, final=True, **st)))
    if clock:
        for t in range(sc.end_tick + 1):
            msgs.append((t, "/clock", clock_cdr(t)))
    for t in range(0, sc.end_tick + 1, 10):
        msgs.append((t, "/arena/poses", cdr(bagio.msg_type("Poses"), tick=t, ids=sc.robot_ids,
                                            x=[0.1] * len(sc.robot_ids), y=[0.2] * len(sc.robot_ids),
                                            theta=[0.0] * len(sc.robot_ids))))
        msgs.append((t, "/arena/radio", cdr(bagio.msg_type("RadioSummary"), tick=t, packets_sent=t)))
    if run_end:
        msgs.append((sc.end_tick, "/arena/run_end",
                     cdr(RE, tick=sc.end_tick, time_s=sc.end_tick / 10, consensus=sc.consensus,
                         opinion=sc.opinion, reason=sc.reason, final_white=sc.white,
                         final_black=sc.black, wall_s=sc.wall_s)))
    msgs.sort(key=lambda m: m[0])
    if shuffle:  # DDS delivers topics in any order: swap neighbours of different topics
        for i in range(0, len(msgs) - 1, 2):
            if msgs[i][1] != msgs[i + 1][1]:
                msgs[i], msgs[i + 1] = msgs[i + 1], msgs[i]
    for _, topic, data in msgs:
        w.write(topic, data)
    out = None
    if outcome:
        traj = [(0, r, sc.initial(r)) for r in sc.robot_ids] + [tuple(c) for c in sc.changes]
        out = RunOutcome(end_tick=sc.end_tick, time_s=sc.end_tick / 10, consensus=sc.consensus,
                         opinion=sc.opinion, reason=sc.reason, final_white=sc.white,
                         final_black=sc.black, wall_s=sc.wall_s,
                         chains={r: ChainFigures(**{k: v for k, v in st.items()
                                                    if k in {f.name for f in dataclasses.fields(ChainFigures)}
                                                    and k != "head_hash"})
                                 for r, st in sc.chain.items()},
                         trajectory=sorted(traj))
    w.close(out)
    return bag_dir

"""One running run as the dashboard draws it, built from the run's topics (pure, no ROS).

:class:`LiveRunState` takes the fields of ``/arena/poses``, ``/epuck_<i>/state``,
``/epuck_<i>/chain/status`` and ``/arena/run_end`` and keeps what the page shows: the floor,
every robot's pose, opinion and Byzantine mark, the opinion counts over simulated time, and for
chain runs each robot's height, head, forks and rejections. Messages are hostile input: an unknown
robot, arrays of different lengths or a non-finite number raise :class:`LiveInputError` and change
nothing; every list kept is bounded.
"""
from __future__ import annotations

import math
from typing import Any, Dict, List, Mapping, Optional, Sequence

MAX_SAMPLES = 600  # opinion-count samples kept; beyond it every other one is dropped
MAX_REASONS = 16  # rejection reasons kept per robot
MAX_TEXT = 64  # characters kept of a reason or engine name
OPINIONS = {0: "white", 1: "black"}


class LiveInputError(ValueError):
    """A topic message the live view cannot take (the message names the field)."""


def _finite(name: str, value: Any) -> float:
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise LiveInputError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(f):
        raise LiveInputError(f"{name}: expected a finite number, got {value!r}")
    return f


def _count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise LiveInputError(f"{name}: expected a count >= 0, got {value!r}")
    return value


def _text(value: Any) -> str:
    return str(value)[:MAX_TEXT]


class LiveRunState:
    def __init__(self, run_id: str, robot_ids: Sequence[int], with_chain: bool, tiles: Sequence[Sequence[int]],
                 arena_size_m: float, max_time_s: float, ticks_per_second: int = 10,
                 max_samples: int = MAX_SAMPLES) -> None:
        if max_samples < 2:
            raise ValueError("max_samples must be >= 2")
        self.run_id = run_id
        self.robot_ids = sorted(int(r) for r in robot_ids)
        self._known = set(self.robot_ids)
        self.with_chain = with_chain
        self.tiles = [[int(v) for v in row] for row in tiles]
        self.arena_size_m = float(arena_size_m)
        self.max_time_s = float(max_time_s)
        self.ticks_per_second = int(ticks_per_second)
        self.max_samples = max_samples
        self.tick = 0
        self.poses: Dict[int, List[float]] = {}
        self.robots: Dict[int, Dict[str, Any]] = {}
        self.chain: Dict[int, Dict[str, Any]] = {}
        self.samples: List[List[float]] = []  # [time_s, white, black, byzantine]
        self.end: Optional[Dict[str, Any]] = None
        self.ignored = 0  # messages refused (counted by the node that feeds this)

    def _robot(self, robot_id: Any) -> int:
        if isinstance(robot_id, bool) or not isinstance(robot_id, int) or robot_id not in self._known:
            raise LiveInputError(f"robot id: {robot_id!r} is not a robot of run {self.run_id}")
        return robot_id

    # -- topics ----------------------------------------------------------------------------------
    def on_poses(self, tick: int, ids: Sequence[int], xs: Sequence[float], ys: Sequence[float],
                 thetas: Sequence[float]) -> None:
        tick = _count("poses.tick", tick)
        if not len(ids) == len(xs) == len(ys) == len(thetas):
            raise LiveInputError(f"poses: ids, x, y and theta differ in length "
                                 f"({len(ids)}, {len(xs)}, {len(ys)}, {len(thetas)})")
        if len(ids) > len(self.robot_ids):
            raise LiveInputError(f"poses: {len(ids)} poses for {len(self.robot_ids)} robots")
        parsed = {}
        for rid, x, y, th in zip(ids, xs, ys, thetas):
            rid = self._robot(int(rid))
            parsed[rid] = [_finite("poses.x", x), _finite("poses.y", y), _finite("poses.theta", th)]
        if tick < self.tick:
            return  # an older message arriving late: the newer poses stay
        self.tick = tick
        self.poses.update(parsed)
        self._sample(tick / self.ticks_per_second)

    def on_state(self, robot_id: int, tick: int, opinion: int, quality: float, phase: int,
                 byzantine: bool) -> None:
        rid = self._robot(robot_id)
        if opinion not in OPINIONS:
            raise LiveInputError(f"state.opinion: expected 0 (white) or 1 (black), got {opinion!r}")
        self.robots[rid] = {"opinion": int(opinion), "quality": _finite("state.quality", quality),
                            "phase": _count("state.phase", phase), "byzantine": bool(byzantine),
                            "tick": _count("state.tick", tick)}

    def on_chain(self, robot_id: int, *, engine: str, height: int, head_hash: bytes, forks: int,
                 reorgs: int, rejected_blocks: int, reject_reasons: Sequence[str],
                 reject_counts: Sequence[int], equivocations: int, blocks_sealed: int, tick: int) -> None:
        rid = self._robot(robot_id)
        if len(reject_reasons) != len(reject_counts):
            raise LiveInputError(f"chain.reject_reasons: {len(reject_reasons)} reasons for "
                                 f"{len(reject_counts)} counts")
        reasons = {_text(r): _count("chain.reject_counts", c)
                   for r, c in list(zip(reject_reasons, reject_counts))[:MAX_REASONS]}
        self.chain[rid] = {
            "engine": _text(engine), "height": _count("chain.height", height),
            "head": bytes(head_hash[:32]).hex(), "forks": _count("chain.forks", forks),
            "reorgs": _count("chain.reorgs", reorgs), "rejected": _count("chain.rejected_blocks", rejected_blocks),
            "reasons": reasons, "equivocations": _count("chain.equivocations", equivocations),
            "sealed": _count("chain.blocks_sealed", blocks_sealed), "tick": _count("chain.tick", tick)}

    def on_end(self, tick: int, time_s: float, consensus: bool, opinion: int, reason: str) -> None:
        self.end = {"tick": _count("run_end.tick", tick), "time_s": _finite("run_end.time_s", time_s),
                    "consensus": bool(consensus),
                    "opinion": OPINIONS.get(int(opinion)) if consensus else None, "reason": _text(reason)}
        self._sample(self.end["time_s"])

    def on_final(self, final_poses: Sequence[Mapping[str, Any]]) -> None:
        """The run's final poses and opinions as the supervisor collected them (``RunOutcome.final_poses``)."""
        poses: Dict[int, List[float]] = {}
        opinions: Dict[int, Dict[str, Any]] = {}
        for p in final_poses:
            rid = self._robot(p.get("id"))
            poses[rid] = [_finite("final.x", p.get("x")), _finite("final.y", p.get("y")),
                          _finite("final.theta", p.get("theta"))]
            opinion = p.get("opinion")
            if opinion is not None:
                if opinion not in OPINIONS:
                    raise LiveInputError(f"final.opinion: expected 0 or 1, got {opinion!r}")
                previous = self.robots.get(rid, {})
                opinions[rid] = dict(previous, opinion=int(opinion), byzantine=bool(p.get("byzantine")))
                opinions[rid].setdefault("quality", 0.0)
        self.poses.update(poses)
        self.robots.update(opinions)

    # -- derived ---------------------------------------------------------------------------------
    def counts(self) -> Dict[str, int]:
        """Robots showing each opinion now (Byzantine robots counted apart)."""
        out = {"white": 0, "black": 0, "byzantine": 0}
        for state in self.robots.values():
            if state["byzantine"]:
                out["byzantine"] += 1
            else:
                out[OPINIONS[state["opinion"]]] += 1
        return out

    def _sample(self, time_s: float) -> None:
        c = self.counts()
        sample = [round(time_s, 3), c["white"], c["black"], c["byzantine"]]
        if self.samples and self.samples[-1][0] == sample[0]:
            self.samples[-1] = sample
            return
        self.samples.append(sample)
        if len(self.samples) > self.max_samples:  # halve the resolution, keep the latest
            self.samples = self.samples[-1::-2][::-1]

    def to_dict(self) -> Dict[str, Any]:
        robots = []
        for rid in self.robot_ids:
            pose = self.poses.get(rid)
            state = self.robots.get(rid, {})
            robots.append({"id": rid, "x": pose[0] if pose else None, "y": pose[1] if pose else None,
                           "theta": pose[2] if pose else None,
                           "opinion": OPINIONS.get(state.get("opinion")) if state else None,
                           "byzantine": bool(state.get("byzantine", False)),
                           "quality": state.get("quality")})
        chain = [dict(self.chain[rid], robot_id=rid) for rid in self.robot_ids if rid in self.chain]
        return {"run_id": self.run_id, "tick": self.tick, "time_s": self.tick / self.ticks_per_second,
                "max_time_s": self.max_time_s, "arena_size_m": self.arena_size_m, "tiles": self.tiles,
                "robots": robots, "counts": self.counts(), "samples": self.samples,
                "with_chain": self.with_chain, "chain": chain, "end": self.end, "ignored": self.ignored}


def describe_end(end: Optional[Mapping[str, Any]]) -> str:
    """'consensus on white at 123.4 s' / 'max_time at 600.0 s' / '' while running."""
    if not end:
        return ""
    if end.get("consensus"):
        return f"consensus on {end.get('opinion')} at {float(end['time_s']):.1f} s"
    return f"{end.get('reason')} at {float(end['time_s']):.1f} s"

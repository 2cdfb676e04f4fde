"""The live feed: a passive node in each run that writes ``DIR/live/<run_id>.json`` for the dashboard.

It joins the run like the supervisor and the bag recorder do (``extra_nodes`` of the runner: same
process, same rclpy context, same ROS domain), subscribes to ``/arena/poses``, ``/epuck_<i>/state``,
``/epuck_<i>/chain/status`` and ``/arena/run_end``, and rewrites the file at most every
``WRITE_PERIOD_S`` wall seconds and once when the run ends. The dashboard only reads files, so it
never has to join a run's DDS domain, and any number of dashboards (or none) can watch.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable, List, Optional

from rclpy.node import Node

from experiment_manager.live.state import LiveInputError, LiveRunState
from experiment_manager.run.plan import BLOCKCHAIN_APPROACHES, arena_config_kwargs
from experiment_manager.run.supervisor import HISTORY, LATCHED
from experiment_manager.sweep.feed_files import write_json_atomic

WRITE_PERIOD_S = 0.5
LIVE_DIR = "live"


def live_path(out_dir: "Path | str", run_id: str) -> Path:
    return Path(out_dir) / LIVE_DIR / f"{run_id}.json"


class LiveFeedNode(Node):
    def __init__(self, state: LiveRunState, path: Path, write_period_s: float = WRITE_PERIOD_S, **kwargs: Any) -> None:
        super().__init__("dashboard_live_feed", **kwargs)
        from poi_interfaces.msg import ChainStatus, Poses, RobotState, RunEnd

        self.state = state
        self.path = Path(path)
        self._period = write_period_s
        self._next_write = 0.0
        self.create_subscription(Poses, "/arena/poses", self._on_poses, 10)
        self.create_subscription(RunEnd, "/arena/run_end", self._on_end, LATCHED)
        for rid in state.robot_ids:
            self.create_subscription(RobotState, f"/epuck_{rid}/state", self._state_of(rid), HISTORY)
            if state.with_chain:
                self.create_subscription(ChainStatus, f"/epuck_{rid}/chain/status", self._chain_of(rid), HISTORY)
        self.write()

    def _take(self, update: Callable[[], None], force: bool = False) -> None:
        try:
            update()
        except (LiveInputError, ValueError, TypeError, OverflowError):
            self.state.ignored += 1  # a bad message changes nothing; the count is shown
            return
        now = time.monotonic()
        if force or now >= self._next_write:
            self._next_write = now + self._period
            self.write()

    def _on_poses(self, msg: Any) -> None:
        self._take(lambda: self.state.on_poses(int(msg.tick), list(msg.ids), list(msg.x), list(msg.y),
                                               list(msg.theta)))

    def _state_of(self, rid: int) -> Callable[[Any], None]:
        # the topic names the robot; a message claiming another id is refused
        def on_state(msg: Any) -> None:
            def update() -> None:
                if int(msg.id) != rid:
                    raise LiveInputError(f"state.id: {msg.id} on the topic of robot {rid}")
                self.state.on_state(rid, int(msg.tick), int(msg.opinion), float(msg.quality), int(msg.phase),
                                    bool(msg.byzantine))
            self._take(update)
        return on_state

    def _chain_of(self, rid: int) -> Callable[[Any], None]:
        def on_chain(msg: Any) -> None:
            def update() -> None:
                if int(msg.robot_id) != rid:
                    raise LiveInputError(f"chain.robot_id: {msg.robot_id} on the topic of robot {rid}")
                self.state.on_chain(rid, engine=msg.engine, height=int(msg.height), head_hash=bytes(msg.head_hash),
                                    forks=int(msg.forks), reorgs=int(msg.reorgs),
                                    rejected_blocks=int(msg.rejected_blocks), reject_reasons=list(msg.reject_reasons),
                                    reject_counts=[int(c) for c in msg.reject_counts],
                                    equivocations=int(msg.equivocations), blocks_sealed=int(msg.blocks_sealed),
                                    tick=int(msg.tick))
            self._take(update)
        return on_chain

    def _on_end(self, msg: Any) -> None:
        self._take(lambda: self.state.on_end(int(msg.tick), float(msg.time_s), bool(msg.consensus),
                                             int(msg.opinion), str(msg.reason)), force=True)

    def write(self) -> None:
        try:
            write_json_atomic(self.path, self.state.to_dict())
        except OSError as exc:  # a full disk must not stop the run
            self.get_logger().warning(f"live feed: cannot write {self.path}: {exc}")

    def destroy_node(self) -> None:
        self.write()  # the final states that came in after the last periodic write
        super().destroy_node()


def live_state_for(run: Any, plan: Any) -> LiveRunState:
    """The empty live view of one run: its robots, floor and limits, as the arena builds them."""
    from arena_sim.config import ArenaConfig
    from arena_sim.tiles import TileMap

    config = ArenaConfig(**arena_config_kwargs(plan))
    tiles = TileMap.from_config(config)
    return LiveRunState(run.run_id, [r["robot_id"] for r in plan.robots],
                        plan.robots[0]["approach"] in BLOCKCHAIN_APPROACHES, tiles.grid.tolist(),
                        config.arena_size_m, float(run.max_time), ticks_per_second=config.ticks_per_second)


class LiveFeed:
    """The live feed of one run: ``extra_nodes`` for the runner, then :meth:`finish` with its outcome.

    The runner stops spinning as soon as the supervisor has the run's end, so the node may not
    have taken ``/arena/run_end`` yet; :meth:`finish` writes the end the supervisor saw.
    """

    def __init__(self, run: Any, plan: Any, out_dir: "Path | str",
                 extra_nodes: Optional[Callable[[Any], List[Any]]] = None) -> None:
        self.path = live_path(out_dir, run.run_id)
        self._run = run
        self._plan = plan
        self._extra = extra_nodes
        self.state: Optional[LiveRunState] = None

    def extra_nodes(self, context: Any) -> List[Any]:
        nodes = list(self._extra(context)) if self._extra is not None else []
        self.state = live_state_for(self._run, self._plan)  # a retried run starts afresh
        nodes.append(LiveFeedNode(self.state, self.path, context=context))
        return nodes

    def finish(self, outcome: Any) -> None:
        if self.state is None:
            return
        try:
            self.state.on_final(outcome.final_poses)
            self.state.on_end(outcome.end_tick, outcome.time_s, outcome.consensus, outcome.opinion, outcome.reason)
        except LiveInputError:
            self.state.ignored += 1
        try:
            write_json_atomic(self.path, self.state.to_dict())
        except OSError:  # the dashboard misses the end; the run's row is unaffected
            pass


def live_feed_observer(run: Any, plan: Any, out_dir: "Path | str",
                       extra_nodes: Optional[Callable[[Any], List[Any]]] = None):
    """The live feed as a sweep observer (:mod:`experiment_manager.sweep.observers`):
    ``DIR/live/<run_id>.json`` for the dashboard, its end written by the finisher."""
    feed = LiveFeed(run, plan, out_dir, extra_nodes)
    return feed.extra_nodes, feed.finish


"""Live recording over real DDS: a tiny rclpy graph recorded by RecorderNode."""
from __future__ import annotations

import time

import rclpy
from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from bags_helpers import make_run, ros_env
from experiment_manager.bags.analyze import analyze_bag
from experiment_manager.bags.recorder import make_recorder_factory
from poi_interfaces.msg import Poses, RobotState, RunEnd

LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)


class FakeRun:
    """Publishes what the arena and 3 robots would: robots 0 and 2 white, 1 black turning
    white at tick 23, so the arena's verdict is consensus white at tick 24."""

    END = 24

    def __init__(self, context, robot_ids=(0, 1, 2)):
        from rclpy.node import Node

        self.node = Node("fake_run", context=context)
        self.clock = self.node.create_publisher(Clock, "/clock", 10)
        self.poses = self.node.create_publisher(Poses, "/arena/poses", 10)
        self.end = self.node.create_publisher(RunEnd, "/arena/run_end", LATCHED)
        self.states = {r: self.node.create_publisher(RobotState, f"/epuck_{r}/state", STATE_QOS)
                       for r in robot_ids}
        self.opinion = {0: 0, 1: 1, 2: 0}

    def state(self, rid, tick, final=False):
        self.states[rid].publish(RobotState(id=rid, tick=tick, opinion=self.opinion[rid],
                                            quality=0.5, final=final))

    def start(self):
        for r in self.states:
            self.state(r, 0)

    def tick(self, t):
        if t == self.END - 1:
            self.opinion[1] = 0
            self.state(1, t)
        self.clock.publish(Clock(clock=Time(sec=(t + 1) // 10, nanosec=((t + 1) % 10) * 100_000_000)))
        if (t + 1) % 10 == 0:
            self.poses.publish(Poses(tick=t + 1, ids=[0, 1, 2], x=[0.0] * 3, y=[0.0] * 3,
                                     theta=[0.0] * 3))

    def finish(self):
        for r in self.states:
            self.state(r, self.END, final=True)
        kwargs = dict(tick=self.END, time_s=self.END / 10, consensus=True, opinion=0,
                      reason="consensus", final_white=3, final_black=0)
        if "wall_s" in RunEnd.get_fields_and_field_types():
            kwargs["wall_s"] = 0.5
        self.end.publish(RunEnd(**kwargs))


def _outcome():
    from experiment_manager.run.outcome import RunOutcome

    return RunOutcome(end_tick=24, time_s=2.4, consensus=True, opinion=0, reason="consensus",
                      final_white=3, final_black=0, wall_s=0.5,
                      trajectory=[(0, 0, 0), (0, 1, 1), (0, 2, 0), (23, 1, 0)])


def _check_bag(bag):
    a = analyze_bag(bag)
    assert a.outcome.consensus and a.outcome.end_tick == 24 and a.outcome.time_s == 2.4
    assert a.recomputed is not None and a.recomputed.tick == 24 and a.recomputed.consensus
    assert (a.outcome.final_white, a.outcome.final_black) == (3, 0)
    assert a.trajectory == [(0, 0, 0), (0, 1, 1), (0, 2, 0), (23, 1, 0)]
    assert a.message_counts["/clock"] == FakeRun.END
    assert a.message_counts["/arena/run_end"] == 1
    assert a.message_counts["/epuck_1/state"] == 3
    assert not a.warnings, a.warnings
    return a


def test_recorder_in_the_runs_executor_keeps_the_last_messages(tmp_path):
    """Composed-run layout: recorder and publishers on one EventsExecutor. The run loop stops
    right after the last publications, before the executor dispatches them: destroy_node's
    drain must still record the final states and RunEnd."""
    from rclpy.experimental import EventsExecutor

    ros_env(161)
    run, plan = make_run(robots=3, max_time=100.0)
    recorder, extra = make_recorder_factory(run, plan, tmp_path / "bags" / run.run_id)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=161)
    executor = EventsExecutor(context=context)
    nodes = []
    try:
        nodes.extend(extra(context))
        fake = FakeRun(context)
        nodes.append(fake.node)
        for n in nodes:
            executor.add_node(n)
        fake.start()
        for t in range(FakeRun.END):
            fake.tick(t)
            for _ in range(3):
                executor.spin_once(timeout_sec=0.01)
        fake.finish()  # never dispatched by the executor
    finally:
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=context)
    assert recorder.node.drained_messages >= 4  # 3 final states + RunEnd
    bag = recorder.close(_outcome())
    assert recorder.stats["late_messages"] == 0
    a = _check_bag(bag)
    assert a.recorded_outcome["end_tick"] == 24


def _composed_attempt(extra, domain, complete):
    from rclpy.experimental import EventsExecutor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    executor = EventsExecutor(context=context)
    nodes = []
    try:
        nodes.extend(extra(context))
        fake = FakeRun(context)
        nodes.append(fake.node)
        for n in nodes:
            executor.add_node(n)
        fake.start()
        for t in range(FakeRun.END if complete else 7):
            fake.tick(t)
            for _ in range(3):
                executor.spin_once(timeout_sec=0.01)
        if complete:
            fake.finish()
    finally:
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_retried_run_records_only_the_last_attempt(tmp_path):
    """The sweep's worker retries a failed run once with the same extra_nodes callable."""
    ros_env(168)
    run, plan = make_run(robots=3, max_time=100.0)
    recorder, extra = make_recorder_factory(run, plan, tmp_path / "retry")
    _composed_attempt(extra, 168, complete=False)  # the first attempt dies after 7 ticks
    _composed_attempt(extra, 168, complete=True)
    bag = recorder.close(_outcome())
    assert recorder.attempts == 1
    _check_bag(bag)


def test_recorder_in_its_own_participant(tmp_path):
    """Process-isolation layout: publishers in another participant (context) on the domain,
    the recorder alone on its executor; messages cross real DDS."""
    from rclpy.executors import SingleThreadedExecutor

    ros_env(162)
    run, plan = make_run(robots=3, max_time=100.0)
    recorder, extra = make_recorder_factory(run, plan, tmp_path / "own", storage="sqlite3")
    pub_ctx, rec_ctx = rclpy.Context(), rclpy.Context()
    rclpy.init(context=pub_ctx, domain_id=162)
    rclpy.init(context=rec_ctx, domain_id=162)
    rec_exec = SingleThreadedExecutor(context=rec_ctx)
    (node,) = extra(rec_ctx)
    rec_exec.add_node(node)
    fake = FakeRun(pub_ctx)
    try:
        deadline = time.monotonic() + 20
        while fake.clock.get_subscription_count() == 0 or any(
                p.get_subscription_count() == 0 for p in fake.states.values()):
            rec_exec.spin_once(timeout_sec=0.05)
            assert time.monotonic() < deadline, "recorder never matched the publishers"
        fake.start()
        for t in range(FakeRun.END):
            fake.tick(t)
            rec_exec.spin_once(timeout_sec=0.01)
        fake.finish()
        deadline = time.monotonic() + 10
        while recorder.writer.message_count < 1 + FakeRun.END + 3 + 3 + 3 + 1:
            rec_exec.spin_once(timeout_sec=0.05)
            assert time.monotonic() < deadline, recorder.stats
    finally:
        rec_exec.shutdown()
        node.destroy_node()
        fake.node.destroy_node()
        rclpy.try_shutdown(context=pub_ctx)
        rclpy.try_shutdown(context=rec_ctx)
    bag = recorder.close(_outcome())
    assert list(bag.glob("*.db3"))
    _check_bag(bag)

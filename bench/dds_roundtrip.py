"""The floor under every lockstep step: one SensorTick out and one RobotCommand back over DDS.

Two rclpy nodes in one process on one EventsExecutor (as a composed run), ping-ponging the
arena's real message types (or std_msgs/UInt64 for comparison) with the lockstep QoS:
whatever a robot's step costs in Python comes on top of this, so a run of S agent steps cannot
tick faster than S times this figure. Prints microseconds per round trip, wall and CPU.

    python bench/dds_roundtrip.py [--trips 20000] [--qos lockstep,volatile,best_effort]
"""
from __future__ import annotations

import argparse
import os
import sys
import time


def qos_profile(name: str):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if name == "lockstep":  # the arena's LOCKSTEP_QOS
        from arena_sim.arena_node import LOCKSTEP_QOS

        return LOCKSTEP_QOS
    reliability = ReliabilityPolicy.BEST_EFFORT if name == "best_effort" else ReliabilityPolicy.RELIABLE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=8, reliability=reliability,
                      durability=DurabilityPolicy.VOLATILE)


def round_trips(kind: str, qos_name: str, trips: int, domain: int) -> tuple:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from std_msgs.msg import UInt64

    from poi_interfaces.msg import GroundColour, Proximity, RobotCommand, SensorTick

    qos = qos_profile(qos_name)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    executor = EventsExecutor(context=context)
    arena, robot = Node("bench_arena", context=context), Node("bench_robot", context=context)
    if kind == "lockstep":
        out_type, back_type = SensorTick, RobotCommand

        def out_msg(i):
            return SensorTick(tick=i, robot_id=1, ground=GroundColour(colour=1, white_ticks=1),
                              proximity=Proximity(readings=[0.0] * 8))

        def back_msg(i):
            return RobotCommand(tick=i, robot_id=1, left=0.16, right=0.16, sleep_until_tick=i + 1)
    else:
        out_type = back_type = UInt64

        def out_msg(i):
            return UInt64(data=i)

        back_msg = out_msg
    state = {"n": 0}
    to_robot = arena.create_publisher(out_type, "/bench/sense", qos)
    to_arena = robot.create_publisher(back_type, "/bench/commands", qos)

    def on_sense(msg):
        to_arena.publish(back_msg(state["n"]))

    def on_command(msg):
        state["n"] += 1
        if state["n"] < trips:
            to_robot.publish(out_msg(state["n"]))

    robot.create_subscription(out_type, "/bench/sense", on_sense, qos)
    arena.create_subscription(back_type, "/bench/commands", on_command, qos)
    executor.add_node(arena)
    executor.add_node(robot)
    try:
        while to_robot.get_subscription_count() == 0 or to_arena.get_subscription_count() == 0:
            executor.spin_once(timeout_sec=0.01)
        wall0, cpu0 = time.perf_counter(), time.process_time()
        to_robot.publish(out_msg(0))
        while state["n"] < trips:
            executor.spin_once(timeout_sec=0.1)
        return (time.perf_counter() - wall0) / trips, (time.process_time() - cpu0) / trips
    finally:
        executor.shutdown()
        arena.destroy_node()
        robot.destroy_node()
        rclpy.try_shutdown(context=context)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trips", type=int, default=20000)
    parser.add_argument("--qos", default="lockstep,volatile,best_effort")
    args = parser.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = int(os.environ.get("ROS_DOMAIN_ID", "121"))
    print(f"DDS round trips, {args.trips} a row, one process, EventsExecutor; load average "
          + "%.1f %.1f %.1f" % os.getloadavg())
    print(f"{'messages':28} {'qos':12} | {'us wall':>8} {'us CPU':>8}")
    for kind, label in (("lockstep", "SensorTick -> RobotCommand"), ("uint64", "UInt64 -> UInt64")):
        for qos in args.qos.split(","):
            wall, cpu = round_trips(kind, qos, args.trips, domain)
            print(f"{label:28} {qos:12} | {wall * 1e6:8.1f} {cpu * 1e6:8.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

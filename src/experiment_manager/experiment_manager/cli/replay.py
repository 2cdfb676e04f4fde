"""``ros2 run experiment_manager replay <bag> [--rate X] [--loop]``.

Republishes a recorded run on its original topics (ROS_DOMAIN_ID from the environment) with
/clock paced at X times the recorded sim rate; watch it with ``ros2 topic echo
/epuck_0/state`` or, with ``--foxglove``, live in Foxglove (``--foxglove-port``, default 8765).
Ctrl-C stops. Exit status 2 for an unusable bag.
"""
from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from typing import List, Optional

from experiment_manager.bags.io import BagError
from experiment_manager.bags.replay import replay
from experiment_manager.live.foxglove_bridge import FoxgloveServeError, add_foxglove_arguments, check_port, serve_replay
from experiment_manager.spec.flags import add_bool_flag, parse_args_with_bool_flags

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ros2 run experiment_manager replay",
                                     description="Republish a recorded run on its original topics.")
    parser.add_argument("bag", help="a bag (rosbag2 directory, .mcap or .db3)")
    parser.add_argument("--rate", type=float, default=1.0,
                        help="playback speed, times the recorded sim rate (default 1.0)")
    add_bool_flag(parser, "--loop", dest="loop", default=False, help="start again at the end")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC",
                        help="replay only these topics (/clock is always replayed)")
    parser.add_argument("--wait", type=float, default=2.0, metavar="S",
                        help="wait up to S wall seconds for a first subscriber (default 2)")

    add_foxglove_arguments(parser, "the replayed run")
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    import rclpy
    from rclpy.utilities import remove_ros_args

    full = sys.argv if argv is None else ["replay"] + list(argv)
    args = parse_args_with_bool_flags(build_parser(), remove_ros_args(full)[1:])
    if not args.rate > 0:
        print(f"replay: error: --rate must be > 0, got {args.rate}", file=sys.stderr)
        return 2

    try:
        check_port(args.foxglove_port)
    except FoxgloveServeError as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda *_: stop.set())
    context = rclpy.Context()
    rclpy.init(args=full, context=context)
    log = lambda s: print(s, file=sys.stderr)  # noqa: E731
    try:
        with (serve_replay(args.bag, args.foxglove_port, context, log=log) if args.foxglove
              else contextlib.nullcontext()):
            stats = replay(args.bag, rate=args.rate, loop=args.loop, context=context,
                           topics=args.topics, stop=stop, wait_for_subscribers_s=args.wait, log=log)
    except (BagError, FoxgloveServeError) as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGINT, previous)
        rclpy.try_shutdown(context=context)
    print(f"replay: {stats.published} messages on {len(stats.per_topic)} topics, "
          f"{stats.sim_span_s:.1f} sim s in {stats.wall_s:.1f} wall s"
          + (f", {stats.loops} loops" if args.loop else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())

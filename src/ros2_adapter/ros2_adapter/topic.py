"""``ros2 topic list`` and ``ros2 topic echo`` (ros2topic's syntax and output)."""
import argparse
import copy
import sys
import time

from . import _node

SUBCOMMANDS = {'echo': 'Output messages from a topic',
               'list': 'Output a list of available topics'}
DEFAULT_TRUNCATE_LENGTH = 128
QOS_PROFILES = ('system_default', 'sensor_data', 'services_default', 'parameters',
                'parameter_events', 'action_status_default', 'best_available')


def list_main(argv):
    parser = argparse.ArgumentParser(prog='ros2 topic list', description=SUBCOMMANDS['list'])
    _node.add_common_arguments(parser)
    parser.add_argument('-t', '--show-types', action='store_true',
                        help='Additionally show the topic type')
    parser.add_argument('-c', '--count-topics', action='store_true',
                        help='Only display the number of topics discovered')
    parser.add_argument('--include-hidden-topics', action='store_true',
                        help='Consider hidden topics as well')
    args = parser.parse_args(argv)
    with _node.cli_node(spin_time=args.spin_time, use_sim_time=args.use_sim_time) as (node, _):
        topics = sorted(node.get_topic_names_and_types())
    if not args.include_hidden_topics:
        topics = [(n, t) for n, t in topics if not _node.is_hidden_name(n)]
    if args.count_topics:
        print(len(topics))
        return 0
    for name, types in topics:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _choose_qos(node, topic_name, args):
    """ros2topic's choose_qos: match the publishers' reliability/durability unless overridden."""
    from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSPresetProfiles, QoSReliabilityPolicy

    qos = copy.copy(QoSPresetProfiles.get_from_short_key(args.qos_profile))
    pubs = node.get_publishers_info_by_topic(topic_name)
    if pubs:
        reliable = sum(p.qos_profile.reliability == QoSReliabilityPolicy.RELIABLE for p in pubs)
        latched = sum(p.qos_profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL
                      for p in pubs)
        if 0 < reliable < len(pubs):
            print('Some, but not all, publishers are offering QoSReliabilityPolicy.RELIABLE. '
                  'Falling back to QoSReliabilityPolicy.BEST_EFFORT as it will connect to all '
                  'publishers', file=sys.stderr)
        if 0 < latched < len(pubs):
            print('Some, but not all, publishers are offering '
                  'QoSDurabilityPolicy.TRANSIENT_LOCAL. Falling back to '
                  'QoSDurabilityPolicy.VOLATILE as it will connect to all publishers',
                  file=sys.stderr)
        qos.reliability = (QoSReliabilityPolicy.RELIABLE if reliable == len(pubs)
                           else QoSReliabilityPolicy.BEST_EFFORT)
        qos.durability = (QoSDurabilityPolicy.TRANSIENT_LOCAL if latched == len(pubs)
                          else QoSDurabilityPolicy.VOLATILE)
    if args.qos_reliability:
        qos.reliability = QoSReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if args.qos_durability:
        qos.durability = QoSDurabilityPolicy.get_from_short_key(args.qos_durability)
    if args.qos_history:
        qos.history = QoSHistoryPolicy.get_from_short_key(args.qos_history)
    if args.qos_depth is not None and args.qos_depth >= 0:
        qos.depth = args.qos_depth
    return qos


def echo_main(argv):
    from ._message import get_interface, message_to_yaml

    parser = argparse.ArgumentParser(prog='ros2 topic echo', description=SUBCOMMANDS['echo'])
    _node.add_common_arguments(parser, spin_time=0.0)
    parser.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    parser.add_argument('message_type', nargs='?',
                        help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    parser.add_argument('--qos-profile', choices=QOS_PROFILES, default='sensor_data',
                        help='Quality of service preset profile to subscribe with '
                             '(default: %(default)s)')
    parser.add_argument('--qos-depth', metavar='N', type=int,
                        help='Queue size setting to subscribe with (overrides depth value of '
                             '--qos-profile option)')
    parser.add_argument('--qos-history', choices=('system_default', 'keep_last', 'keep_all'),
                        help='History of samples setting to subscribe with')
    parser.add_argument('--qos-reliability', choices=('system_default', 'reliable',
                                                      'best_effort', 'best_available'),
                        help='Quality of service reliability setting to subscribe with '
                             '(overrides the publishers\' setting)')
    parser.add_argument('--qos-durability', choices=('system_default', 'transient_local',
                                                     'volatile', 'best_available'),
                        help='Quality of service durability setting to subscribe with '
                             '(overrides the publishers\' setting)')
    parser.add_argument('--full-length', '-f', action='store_true',
                        help='Output all elements for arrays, bytes, and string with a length '
                             '> \'--truncate-length\', by default they are truncated after '
                             "'--truncate-length' elements with '...'")
    parser.add_argument('--truncate-length', '-l', type=int, default=DEFAULT_TRUNCATE_LENGTH,
                        help='The length to truncate arrays, bytes, and string to '
                             '(default: %(default)s)')
    parser.add_argument('--no-arr', action='store_true',
                        help="Don't print array fields of messages")
    parser.add_argument('--no-str', action='store_true',
                        help="Don't print string fields of messages")
    parser.add_argument('--flow-style', action='store_true',
                        help='Print collections in the flow style')
    parser.add_argument('--once', action='store_true',
                        help='Print the first message received and then exit')
    parser.add_argument('--timeout', type=float,
                        help='Give up if no message arrived within this many seconds '
                             '(adapter extension; default: wait forever)')
    args = parser.parse_args(argv)
    topic = args.topic_name if args.topic_name.startswith('/') else '/' + args.topic_name
    msg_type = None
    if args.message_type:
        try:
            msg_type = get_interface(args.message_type, 'msg')
        except ValueError as e:
            return str(e)
    truncate = None if args.full_length else args.truncate_length

    with _node.cli_node(spin_time=args.spin_time, use_sim_time=args.use_sim_time) as (node, ex):
        deadline = None if args.timeout is None else time.monotonic() + args.timeout

        def left():
            return None if deadline is None else max(0.0, deadline - time.monotonic())

        if not node.get_publishers_info_by_topic(topic):
            print(f'WARNING: topic [{topic}] does not appear to be published yet', flush=True)
            if not _node.spin_until(ex, lambda: node.get_publishers_info_by_topic(topic),
                                    timeout=left()):
                if msg_type is None:
                    return 'Could not determine the type for the passed topic'
                return f"Timed out waiting for a publisher on '{topic}'"
        if msg_type is None:
            types = [t for n, ts in node.get_topic_names_and_types() if n == topic for t in ts]
            types = types or [p.topic_type for p in node.get_publishers_info_by_topic(topic)]
            try:
                msg_type = get_interface(types[0], 'msg')
            except (ValueError, IndexError):
                return 'Could not determine the type for the passed topic'

        received = []

        def callback(msg):
            received.append(True)
            print(message_to_yaml(msg, truncate_length=truncate, no_arr=args.no_arr,
                                  no_str=args.no_str, flow_style=args.flow_style),
                  end='---\n', flush=True)

        node.create_subscription(msg_type, topic, callback, _choose_qos(node, topic, args))
        while not (args.once and received):
            # --once: stop at the first message; otherwise run until Ctrl-C (or --timeout)
            if deadline is not None and not received and time.monotonic() >= deadline:
                return f"Timed out after {args.timeout:g} s waiting for a message on '{topic}'"
            ex.spin_once(timeout_sec=0.1)
    return 0


def main(argv):
    return {'echo': echo_main, 'list': list_main}[argv[0]](argv[1:])

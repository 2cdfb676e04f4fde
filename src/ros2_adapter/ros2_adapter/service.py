"""``ros2 service list`` and ``ros2 service call`` (ros2service's syntax and output)."""
import argparse
import time

from . import _node

SUBCOMMANDS = {'call': 'Call a service', 'list': 'Output a list of available services'}
DEFAULT_TIMEOUT = 10.0


def list_main(argv):
    parser = argparse.ArgumentParser(prog='ros2 service list', description=SUBCOMMANDS['list'])
    _node.add_common_arguments(parser)
    parser.add_argument('-t', '--show-types', action='store_true',
                        help='Additionally show the service type')
    parser.add_argument('-c', '--count-services', action='store_true',
                        help='Only display the number of services discovered')
    parser.add_argument('-a', '--include-hidden-services', action='store_true',
                        help='Consider hidden services as well')
    args = parser.parse_args(argv)
    with _node.cli_node(spin_time=args.spin_time, use_sim_time=args.use_sim_time) as (node, _):
        services = sorted(node.get_service_names_and_types())
    if not args.include_hidden_services:
        services = [(n, t) for n, t in services if not _node.is_hidden_name(n)]
    if args.count_services:
        print(len(services))
        return 0
    for name, types in services:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def call_main(argv):
    import yaml

    from ._message import get_interface, set_message_fields

    parser = argparse.ArgumentParser(prog='ros2 service call', description=SUBCOMMANDS['call'])
    parser.add_argument('service_name',
                        help="Name of the ROS service to call to (e.g. '/add_two_ints')")
    parser.add_argument('service_type', help="Type of the ROS service (e.g. 'std_srvs/srv/Empty')")
    parser.add_argument('values', nargs='?', default='{}',
                        help='Values to fill the service request with in YAML format '
                             "(e.g. '{a: 1, b: 2}'), otherwise the service request will be "
                             'published with default values')
    parser.add_argument('-r', '--rate', metavar='N', type=float,
                        help='Repeat the call at a specific rate in Hz')
    parser.add_argument('--timeout', type=float, default=DEFAULT_TIMEOUT,
                        help='Seconds to wait for the service and for each response '
                             '(adapter extension; default: %(default)s)')
    args = parser.parse_args(argv)
    if args.rate is not None and args.rate <= 0:
        return 'the rate has to be greater than zero'
    try:
        srv_type = get_interface(args.service_type, 'srv')
    except ValueError as e:
        return str(e)
    try:
        values = yaml.safe_load(args.values)
    except yaml.YAMLError as e:
        return f'The passed value needs to be in YAML format: {e}'
    request = srv_type.Request()
    try:
        set_message_fields(request, {} if values is None else values)
    except Exception as e:  # noqa: BLE001 - report any bad field the way ros2cli does
        return f'Failed to populate field: {e}'

    package, name = args.service_type.split('/')[0], args.service_type.split('/')[-1]
    node_name = f'{_node.NODE_NAME_PREFIX}_requester_{package}_{name}'
    with _node.cli_node(node_name) as (node, executor):
        client = node.create_client(srv_type, args.service_name)
        if not client.service_is_ready():
            print('waiting for service to become available...', flush=True)
            if not client.wait_for_service(timeout_sec=args.timeout):
                if not node.context.ok():  # Ctrl-C while waiting
                    raise KeyboardInterrupt
                return (f"Timed out after {args.timeout:g} s waiting for service "
                        f"'{args.service_name}' [{args.service_type}] to become available")
        while True:
            print('requester: making request: %r\n' % (request,), flush=True)
            last_call = time.monotonic()
            future = client.call_async(request)
            if not _node.spin_until(executor, future.done, timeout=args.timeout):
                client.remove_pending_request(future)
                return (f"Timed out after {args.timeout:g} s waiting for a response from "
                        f"'{args.service_name}'")
            if future.exception() is not None:
                return 'Exception while calling service: %r' % (future.exception(),)
            print('response:\n%r\n' % (future.result(),), flush=True)
            if args.rate is None:
                return 0
            _node.spin_for(executor, max(0.0, last_call + 1.0 / args.rate - time.monotonic()))


def main(argv):
    return {'call': call_main, 'list': list_main}[argv[0]](argv[1:])

"""The shared node/executor helper: one short-lived node per command, always shut down."""
import contextlib
import os
import time

NODE_NAME_PREFIX = '_ros2cli'
# ros2cli spins 0.5 s when it has no daemon.  Measured here (Fast DDS 2.14, localhost
# discovery), a new participant finds an existing one either within ~0.1 s or only at its
# next periodic announcement, 2-3 s later (about one start in four).  So the list commands
# spin 3 s by default; commands that wait for a specific endpoint (echo, call) need no spin.
DEFAULT_SPIN_TIME = 3.0


def add_common_arguments(parser, spin_time=DEFAULT_SPIN_TIME):
    """Options every graph command of ros2cli accepts (daemon ones are accepted and ignored)."""
    parser.add_argument(
        '--spin-time', type=float, default=spin_time,
        help='Spin time in seconds to wait for discovery (default: %(default)s; discovery of '
             'an existing node can take up to ~3 s here)')
    parser.add_argument('--no-daemon', action='store_true', help='Accepted for compatibility '
                        '(this adapter never uses a daemon)')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='Enable ROS simulation time')


@contextlib.contextmanager
def cli_node(name=None, *, spin_time=0.0, use_sim_time=False):
    """Yield ``(node, executor)``; the executor and rclpy are shut down on every exit path.

    Uses a SingleThreadedExecutor driven by ``spin_once`` only: ``spin_until_future_complete``
    leaks tasks in rclpy 7.1.5 (see the project notes).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    # No rclpy signal handlers: with them a Ctrl-C shuts the context down from the handler
    # while this thread still holds the node and executor, and the process sometimes died of
    # SIGSEGV on its way out (measured: 3 of 15 Ctrl-Cs). Without them Ctrl-C is Python's
    # KeyboardInterrupt, raised between spin_once calls, and the clean-up below runs in order.
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    interrupted = False
    try:
        overrides = [Parameter('use_sim_time', Parameter.Type.BOOL, True)] if use_sim_time else []
        node = rclpy.create_node(name or f'{NODE_NAME_PREFIX}_{os.getpid()}',
                                 start_parameter_services=False,
                                 parameter_overrides=overrides)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        if spin_time:
            spin_for(executor, spin_time)
        yield node, executor
    except ExternalShutdownException:  # rclpy's SIGINT handler shut the context down first
        interrupted = True
    finally:
        # Clean up even if the pending KeyboardInterrupt of a Ctrl-C lands in the middle.
        for step in (lambda: executor is not None and executor.shutdown(timeout_sec=1.0),
                     lambda: node is not None and node.destroy_node(),
                     rclpy.try_shutdown):
            try:
                step()
            except KeyboardInterrupt:
                interrupted = True
    if interrupted:
        raise KeyboardInterrupt


def spin_for(executor, seconds):
    """Spin the executor for ``seconds`` (discovery, callbacks)."""
    deadline = time.monotonic() + seconds
    while (left := deadline - time.monotonic()) > 0:
        executor.spin_once(timeout_sec=min(left, 0.1))


def spin_until(executor, predicate, timeout=None, step=0.1):
    """Spin until ``predicate()`` is true; return False if ``timeout`` seconds passed first."""
    deadline = None if timeout is None else time.monotonic() + timeout
    while not predicate():
        if deadline is not None and time.monotonic() >= deadline:
            return False
        executor.spin_once(timeout_sec=step)
    return True


def is_hidden_name(name):
    """ros2cli's topic_or_service_is_hidden: any name token starting with '_'."""
    return any(token.startswith('_') for token in name.split('/'))

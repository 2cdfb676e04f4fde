"""A small ``ros2`` command-line adapter for venvs without ros2cli.

ROS 2 Jazzy from PyPI wheels ships neither ros2cli, launch nor rosbag2, so this package
provides the handful of ``ros2`` commands the project uses, with ros2cli's syntax and output
style.  When a real ros2cli is importable, ``ros2`` delegates to it entirely (see ``main``).

One module per verb (``run``, ``service``, ``topic``, ``interface``, ``bag``); ``_node`` holds the
shared node/executor helper and ``_message`` the message <-> YAML conversion.
"""

# verb -> sub-commands (None: the verb takes no sub-command)
SUPPORTED = {
    'bag': ('info',),
    'interface': ('show',),
    'run': None,
    'service': ('call', 'list'),
    'topic': ('echo', 'list'),
}


def supported_commands():
    """Return the supported commands as 'verb sub' strings, sorted."""
    return [verb if subs is None else f'{verb} {sub}'
            for verb, subs in sorted(SUPPORTED.items()) for sub in (subs or (None,))]

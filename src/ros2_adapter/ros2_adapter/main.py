"""Entry point of the ``ros2`` console script: delegate to ros2cli if present, else adapt."""
import importlib
import importlib.util
import os
import signal
import sys

from . import SUPPORTED, supported_commands

DESCRIPTIONS = {
    'bag': 'Various rosbag related sub-commands',
    'interface': 'Show information about ROS interfaces',
    'run': 'Run a package specific executable',
    'service': 'Various service related sub-commands',
    'topic': 'Various topic related sub-commands',
}


def _real_ros2cli_main():
    """ros2cli's main if a real ros2cli is importable (never this adapter itself), else None."""
    try:
        spec = importlib.util.find_spec('ros2cli.cli')
    except (ImportError, ValueError):
        return None
    here = os.path.dirname(os.path.abspath(__file__))
    if spec is None or not spec.origin or os.path.abspath(spec.origin).startswith(here + os.sep):
        return None
    try:
        return importlib.import_module('ros2cli.cli').main
    except ImportError:
        return None


def _help():
    lines = ['usage: ros2 [-h] Call `ros2 <command> -h` for more detailed usage. ...', '',
             'ros2 is an extensible command-line tool for ROS 2.',
             '(This is the project adapter: ros2cli is not installed, so only the commands '
             'below are available.)', '',
             'options:', '  -h, --help            show this help message and exit', '',
             'Commands:']
    lines += [f'  {verb:<10} {DESCRIPTIONS[verb]}' for verb in sorted(SUPPORTED)]
    lines += ['', 'Supported: ' + ', '.join(supported_commands()), '',
              '  Call `ros2 <command> -h` for more detailed usage.']
    print('\n'.join(lines))


def _verb_help(verb):
    width = max(len(s) for s in _verb_module(verb).SUBCOMMANDS)
    lines = [f'usage: ros2 {verb} [-h] Call `ros2 {verb} <command> -h` for more detailed '
             'usage. ...', '', DESCRIPTIONS[verb], '',
             'options:', '  -h, --help  show this help message and exit', '', 'Commands:']
    lines += [f'  {sub:<{width}}  {text}' for sub, text in
              sorted(_verb_module(verb).SUBCOMMANDS.items())]
    lines += ['', f'  Call `ros2 {verb} <command> -h` for more detailed usage.']
    print('\n'.join(lines))


def _verb_module(verb):
    return importlib.import_module(f'{__package__}.{verb}')


def _unsupported(command):
    print(f"ros2: '{command}' is not supported by this adapter "
          f"(supported: {', '.join(supported_commands())})", file=sys.stderr)
    return 2


def adapter_main(argv):
    """Run one adapter command; returns an exit code or an error string (like ros2cli)."""
    if not argv or argv[0] in ('-h', '--help'):
        _help()
        return 0
    verb, rest = argv[0], argv[1:]
    if verb not in SUPPORTED:
        return _unsupported(verb)
    if SUPPORTED[verb] is not None:
        if not rest or rest[0] in ('-h', '--help'):
            _verb_help(verb)
            return 0
        if rest[0] not in SUPPORTED[verb]:
            return _unsupported(f'{verb} {rest[0]}')
    try:
        return _verb_module(verb).main(rest)
    except KeyboardInterrupt:
        return signal.SIGINT  # what ros2cli returns on Ctrl-C, without a traceback
    except RuntimeError as e:
        return str(e)


def main(argv=None):
    real = _real_ros2cli_main()
    if real is not None:
        sys.exit(real(argv=argv) if argv is not None else real())
    try:
        rc = adapter_main(sys.argv[1:] if argv is None else list(argv))
    except KeyboardInterrupt:
        rc = signal.SIGINT
    except BrokenPipeError:  # e.g. `ros2 topic echo /x | head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        rc = 0
    if isinstance(rc, str):
        print(rc, file=sys.stderr)
        rc = 1
    return int(rc or 0)


if __name__ == '__main__':
    sys.exit(main())

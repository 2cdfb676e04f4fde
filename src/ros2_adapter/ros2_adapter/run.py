"""``ros2 run <pkg> <exe> [args]``: find the executable like ros2run and exec it."""
import argparse
import importlib.metadata
import os
import shlex
import sys

SUBCOMMANDS = None  # 'run' takes no sub-command


class PackageNotFound(Exception):
    pass


class MultipleExecutables(Exception):
    def __init__(self, paths):
        super().__init__(paths)
        self.paths = paths


def _ament_prefix(package_name):
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        return get_package_prefix(package_name)
    except (PackageNotFoundError, EnvironmentError, ValueError):
        return None


def get_executable_paths(prefix, package_name):
    """Executable files under ``<prefix>/lib/<pkg>`` (ros2pkg's walk: sorted, no dot-dirs)."""
    paths = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(prefix, 'lib', package_name)):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith('.'))
        for filename in sorted(filenames):
            path = os.path.join(dirpath, filename)
            if os.access(path, os.X_OK):
                paths.append(path)
    return paths


def _console_script(package_name, executable_name):
    """(distribution, entry point) of console script ``executable_name`` of dist ``pkg``."""
    try:
        dist = importlib.metadata.distribution(package_name)
    except importlib.metadata.PackageNotFoundError:
        return None, None
    for ep in dist.entry_points:
        if ep.group == 'console_scripts' and ep.name == executable_name:
            return dist, ep
    return dist, None


def _script_file(dist, executable_name):
    """The installed wrapper script of a console script, if the distribution records it."""
    for f in dist.files or ():
        if f.name == executable_name and f.parent.name in ('bin', 'Scripts'):
            path = os.path.realpath(str(dist.locate_file(f)))
            if os.path.isfile(path) and os.access(path, os.X_OK):
                return path
    return None


def resolve(package_name, executable_name):
    """Return ``('path', path)``, ``('entry_point', ep)`` or None (package found, no executable).

    Looks in ``<prefix>/lib/<pkg>/`` of the ament index first (as ros2run does), then at the
    console scripts of the installed Python distribution named ``<pkg>``.
    Raises PackageNotFound or MultipleExecutables.
    """
    prefix = _ament_prefix(package_name)
    if prefix is not None:
        matches = [p for p in get_executable_paths(prefix, package_name)
                   if os.path.basename(p) == executable_name]
        if len(matches) > 1:
            raise MultipleExecutables(matches)
        if matches:
            return 'path', matches[0]
    dist, ep = _console_script(package_name, executable_name)
    if prefix is None and dist is None:
        raise PackageNotFound(package_name)
    if ep is None:
        return None
    script = _script_file(dist, executable_name)
    return ('path', script) if script else ('entry_point', ep)


def main(argv):
    parser = argparse.ArgumentParser(prog='ros2 run',
                                     description='Run a package specific executable')
    parser.add_argument('--prefix', metavar='PREFIX',
                        help='Prefix command, which should go before the executable. '
                             "Command must be wrapped in quotes if it contains spaces "
                             "(e.g. --prefix 'gdb -ex run --args').")
    parser.add_argument('package_name', help='Name of the ROS package')
    parser.add_argument('executable_name', help='Name of the executable')
    parser.add_argument('argv', nargs=argparse.REMAINDER,
                        help='Pass arbitrary arguments to the executable')
    args = parser.parse_args(argv)
    try:
        found = resolve(args.package_name, args.executable_name)
    except PackageNotFound:
        return f"Package '{args.package_name}' not found"
    except MultipleExecutables as e:
        return 'Multiple executables found:' + ''.join(f'\n- {p}' for p in e.paths)
    if found is None:
        return 'No executable found'
    kind, target = found
    prefix = shlex.split(args.prefix) if args.prefix else []
    sys.stdout.flush()
    sys.stderr.flush()
    if kind == 'path':
        cmd = prefix + [target] + args.argv
        os.execvp(cmd[0], cmd)  # does not return
    if prefix:  # an entry point without an installed script: run it through this interpreter
        code = (f'import sys; from importlib.metadata import EntryPoint; sys.argv[0] = '
                f'{args.executable_name!r}; sys.exit(EntryPoint({target.name!r}, '
                f'{target.value!r}, {target.group!r}).load()())')
        cmd = prefix + [sys.executable, '-c', code] + args.argv
        os.execvp(cmd[0], cmd)
    sys.argv = [args.executable_name] + args.argv
    return target.load()()

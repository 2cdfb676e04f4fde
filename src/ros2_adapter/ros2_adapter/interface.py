"""``ros2 interface show``: print a .msg/.srv/.action definition as ros2interface does."""
import argparse
import os
import sys

SUBCOMMANDS = {'show': 'Output the interface definition'}


def get_interface_path(interface_name):
    """rosidl_runtime_py.get_interface_path: <prefix>/share/<pkg>/<msg|srv|action>/<Name>.<ext>."""
    from ament_index_python import has_resource

    parts = interface_name.split('/')
    if len(parts) < 2:
        raise ValueError(
            f"Invalid name '{interface_name}'. Expected at least two parts separated by '/'")
    if not all(parts):
        raise ValueError(f"Invalid name '{interface_name}'. Must not contain empty parts")
    if '..' in parts:
        raise ValueError(f"Invalid name '{interface_name}'. Must not contain '..'")
    try:
        prefix_path = has_resource('packages', parts[0])
    except EnvironmentError:  # AMENT_PREFIX_PATH unset
        prefix_path = None
    if not prefix_path:
        raise LookupError(f"Unknown package '{parts[0]}'")
    path = os.path.join(prefix_path, 'share', interface_name)
    if len(parts[-1].rsplit('.', 1)) == 1:
        if os.path.exists(path + '.' + parts[-2]):
            return path + '.' + parts[-2]
        path += '.idl'
    if not os.path.exists(path):
        raise LookupError(f"Could not find the interface '{path}'")
    return path


class _Line:
    """One line of an interface file, parsed with rosidl_adapter to find comments and types."""

    def __init__(self, pkg_name, msg_name, text):
        from rosidl_adapter.parser import (
            ACTION_REQUEST_RESPONSE_SEPARATOR,
            SERVICE_REQUEST_RESPONSE_SEPARATOR,
            parse_message_string,
        )
        self.text = text
        self.spec = None
        if text not in (SERVICE_REQUEST_RESPONSE_SEPARATOR, ACTION_REQUEST_RESPONSE_SEPARATOR):
            self.spec = parse_message_string(pkg_name, msg_name, text)
        self.field = self.spec.fields[0] if self.spec and self.spec.fields else None

    def is_comment(self):
        return bool(self.spec and self.spec.annotations.get('comment'))

    def trailing_comment(self):
        comment = self.field.annotations.get('comment') if self.field else None
        return comment[0] if comment else None

    def nested_type(self):
        if self.field is None or '/' not in str(self.field.type):
            return None
        name = str(self.field.type)
        if self.field.type.is_array:
            name = name[:name.find('[')]
        return name.replace('/', '/msg/')


def _lines(identifier):
    parts = identifier.split('/')
    if len(parts) != 3:
        raise ValueError(f"Invalid name '{identifier}'. Expected three parts separated by '/'")
    with open(get_interface_path(identifier), encoding='utf-8') as f:
        for text in f:
            yield _Line(parts[0], parts[2], text.rstrip())


def show_interface(identifier, *, comments=True, nested_comments=False, indent=0, out=print):
    """Print the definition; nested types are expanded below their field, one tab deeper."""
    for line in _lines(identifier):
        text = line.text
        if not comments:
            if not text or line.is_comment():
                text = None
            elif line.trailing_comment():
                text = text[:text.find(line.trailing_comment()) - 1].strip()
        if text is not None:
            out('\t' * indent + text if text else '')
        if line.nested_type():
            show_interface(line.nested_type(), comments=nested_comments,
                           nested_comments=nested_comments, indent=indent + 1, out=out)


class _ReadStdinPipe(argparse.Action):
    def __call__(self, parser, namespace, values, option_string=None):
        if values == '-':
            if sys.stdin.isatty():
                parser.error('expected stdin pipe')
            values = sys.stdin.readline().strip()
        if not values:
            parser.error('the passed value is empty')
        setattr(namespace, self.dest, values)


def main(argv):
    parser = argparse.ArgumentParser(prog='ros2 interface show', description=SUBCOMMANDS['show'])
    group = parser.add_mutually_exclusive_group()
    group.add_argument('--all-comments', action='store_true',
                       help='Show all comments, including for nested interface definitions')
    group.add_argument('--no-comments', action='store_true',
                       help='Show no comments or whitespace')
    parser.add_argument('type', action=_ReadStdinPipe,
                        help="Show an interface definition (e.g. 'std_msgs/msg/String'). "
                             "Passing '-' reads the argument from stdin.")
    args = parser.parse_args(argv[1:])
    try:
        show_interface(args.type, comments=not args.no_comments,
                       nested_comments=args.all_comments)
    except (ValueError, LookupError) as e:
        return str(e)
    return 0

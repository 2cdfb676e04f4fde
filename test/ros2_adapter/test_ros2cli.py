"""Tests of the ``ros2`` adapter (ros2_adapter) against real DDS.

Every ``ros2`` call is a subprocess under ``timeout -k 5`` with its own ROS_DOMAIN_ID
(71-79, this module's range); ``ros2cli_fixture_node.py`` provides the topics and services.
"""
import os
import pathlib
import re
import signal
import subprocess
import sys
import textwrap
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PKG_SRC = ROOT / 'src' / 'experiment_manager'
FIXTURE_NODE = pathlib.Path(__file__).resolve().parents[1] / 'ros2cli_fixture_node.py'
DOMAIN_FIXTURE = 71   # the fixture node's graph
DOMAIN_EMPTY = 72     # a graph nobody publishes on
DOMAIN_LOCAL = 73     # commands that need no graph at all
LIST_SPIN = '3'       # discovery of an existing participant can take ~3 s here

pytest.importorskip('rclpy')


def ros_env(domain, *, pythonpath=(), ament_prefixes=()):
    env = dict(os.environ)
    env.update(
        AMENT_PREFIX_PATH=os.pathsep.join([*map(str, ament_prefixes), sys.prefix]),
        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
        ROS_LOG_DIR='/tmp/roslog',
        ROS_DOMAIN_ID=str(domain),
        PYTHONPATH=os.pathsep.join(
            [*map(str, pythonpath), str(PKG_SRC)] + env.get('PYTHONPATH', '').split(os.pathsep)
        ).rstrip(os.pathsep),
    )
    return env


def ros2_cmd(*args, timeout=60):
    return ['timeout', '-k', '5', str(timeout), sys.executable, '-m',
            'ros2_adapter.main', *args]


def without_dds_log(text):
    """Drop Fast DDS's own log lines (it logs to stdout, e.g. about stale shared-memory ports)."""
    return ''.join(line for line in text.splitlines(keepends=True)
                   if not (line.startswith('\x1b[') and 'RTPS_' in line))


def ros2(*args, domain=DOMAIN_LOCAL, timeout=60, **env_kw):
    r = subprocess.run(ros2_cmd(*args, timeout=timeout), capture_output=True, text=True,
                       env=ros_env(domain, **env_kw), cwd=ROOT)
    r.stdout = without_dds_log(r.stdout)
    return r


def ros2_list(*args, expect):
    """``ros2 <args>`` until ``expect`` shows up: retried, since discovery timing is DDS's."""
    for _ in range(3):
        r = ros2(*args, '--spin-time', LIST_SPIN, domain=DOMAIN_FIXTURE)
        assert r.returncode == 0, r.stderr
        if expect in r.stdout:
            return r
    return r


@pytest.fixture(scope='module')
def fixture_node(tmp_path_factory):
    os.makedirs('/tmp/roslog', exist_ok=True)
    log = tmp_path_factory.mktemp('fixture') / 'stderr.log'
    with open(log, 'w') as err:
        proc = subprocess.Popen(
            ['timeout', '-k', '5', '600', sys.executable, str(FIXTURE_NODE)],
            stdout=subprocess.PIPE, stderr=err, text=True, env=ros_env(DOMAIN_FIXTURE))
    try:
        for line in proc.stdout:  # Fast DDS may log to stdout before READY
            if line.strip() == 'READY':
                break
        else:
            raise AssertionError(f'fixture node died: {log.read_text()}')
        yield proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


# --- dispatcher --------------------------------------------------------------------------

def test_help_lists_supported_commands():
    r = ros2('--help')
    assert r.returncode == 0
    for command in ('bag info', 'interface show', 'run', 'service call', 'service list',
                    'topic echo', 'topic list'):
        assert command in r.stdout


@pytest.mark.parametrize('args,shown', [
    (['launch', 'pkg', 'file.launch.py'], 'launch'),
    (['topic', 'pub', '/x', 'std_msgs/msg/String'], 'topic pub'),
    (['bag', 'record', '-a'], 'bag record'),
])
def test_unsupported_command_exits_2(args, shown):
    r = ros2(*args)
    assert r.returncode == 2
    assert f"ros2: '{shown}' is not supported by this adapter (supported: " in r.stderr
    assert 'topic echo' in r.stderr


def test_delegates_to_real_ros2cli_when_importable(tmp_path):
    fake = tmp_path / 'ros2cli'
    fake.mkdir()
    (fake / '__init__.py').write_text('')
    (fake / 'cli.py').write_text(textwrap.dedent('''\
        import sys
        def main(*, script_name='ros2', argv=None, description=None, extension=None):
            print('REAL ROS2CLI', sys.argv[1:])
            return 7
    '''))
    r = ros2('topic', 'list', pythonpath=[tmp_path])
    assert r.returncode == 7
    assert r.stdout.strip() == "REAL ROS2CLI ['topic', 'list']"


# --- interface show ------------------------------------------------------------------------

def test_interface_show_srv_prints_the_definition():
    r = ros2('interface', 'show', 'poi_interfaces/srv/Sign')
    assert r.returncode == 0, r.stderr
    text = (pathlib.Path(sys.prefix) / 'share/poi_interfaces/srv/Sign.srv').read_text()
    assert r.stdout == text.rstrip() + '\n'
    request, response = r.stdout.split('\n---\n')
    assert 'uint8[] signature' in request and 'string robot_address' in request
    assert 'bool ok' in response and 'uint8[] certificate' in response


def test_interface_show_expands_nested_types():
    r = ros2('interface', 'show', 'geometry_msgs/msg/PoseStamped')
    assert r.returncode == 0, r.stderr
    assert ('std_msgs/Header header\n'
            '\tbuiltin_interfaces/Time stamp\n'
            '\t\tint32 sec\n'
            '\t\tuint32 nanosec\n'
            '\tstring frame_id\n'
            'Pose pose\n'
            '\tPoint position\n'
            '\t\tfloat64 x\n') in r.stdout
    assert '\t\tfloat64 w 1\n' in r.stdout
    assert '\t#' not in r.stdout  # nested comments are hidden, as in ros2cli


@pytest.mark.parametrize('name,error', [
    ('no_such_pkg/msg/X', "Unknown package 'no_such_pkg'"),
    ('std_msgs/msg/NoSuchType', "Could not find the interface '"),
    ('std_msgs', "Invalid name 'std_msgs'. Expected three parts separated by '/'"),
])
def test_interface_show_errors(name, error):
    r = ros2('interface', 'show', name)
    assert r.returncode == 1
    assert error in r.stderr


# --- topic ---------------------------------------------------------------------------------

def test_topic_list(fixture_node):
    r = ros2_list('topic', 'list', expect='/ros2cli_test/chatter')
    names = r.stdout.split()
    assert {'/ros2cli_test/chatter', '/ros2cli_test/radio', '/ros2cli_test/latched'} <= set(names)
    assert names == sorted(names)


def test_topic_list_with_types(fixture_node):
    r = ros2_list('topic', 'list', '-t', expect='/ros2cli_test/radio')
    assert '/ros2cli_test/chatter [std_msgs/msg/String]\n' in r.stdout
    assert '/ros2cli_test/radio [poi_interfaces/msg/RadioPacket]\n' in r.stdout


def test_topic_echo_once_prints_yaml(fixture_node):
    r = ros2('topic', 'echo', '/ros2cli_test/chatter', '--once', '--timeout', '30',
             domain=DOMAIN_FIXTURE)
    assert r.returncode == 0, r.stderr
    assert re.search(r'^data: hello \d+\n---\n\Z', r.stdout, re.M), r.stdout


def test_topic_echo_uint8_array_and_given_type(fixture_node):
    r = ros2('topic', 'echo', '/ros2cli_test/radio', 'poi_interfaces/msg/RadioPacket', '--once',
             '--timeout', '30', domain=DOMAIN_FIXTURE)
    assert r.returncode == 0, r.stderr
    assert re.search(r'sender: 7\nkind: 2\npayload:\n- 1\n- 2\n- 255\nstamp_tick: \d+\n---\n\Z',
                     r.stdout), r.stdout


def test_topic_echo_transient_local(fixture_node):
    r = ros2('topic', 'echo', '/ros2cli_test/latched', '--once', '--qos-durability',
             'transient_local', '--timeout', '30', domain=DOMAIN_FIXTURE)
    assert r.returncode == 0, r.stderr
    assert r.stdout.endswith('data: latched hello\n---\n'), r.stdout


def test_topic_echo_ctrl_c_is_clean(fixture_node):
    proc = subprocess.Popen(ros2_cmd('topic', 'echo', '/ros2cli_test/chatter'),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=ros_env(DOMAIN_FIXTURE))
    try:
        seen = ''
        while '---' not in seen:
            line = proc.stdout.readline()
            assert line, 'echo ended before printing a message'
            seen += line
        # SIGINT the python process itself (``timeout`` would not relay it)
        children = subprocess.run(['pgrep', '-P', str(proc.pid)], capture_output=True,
                                  text=True).stdout.split()
        os.kill(int(children[0]), signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == signal.SIGINT  # ros2cli's exit code on Ctrl-C
    assert 'Traceback' not in err, err


def test_topic_echo_without_publisher_times_out():
    r = ros2('topic', 'echo', '/nobody/here', '--once', '--timeout', '1', domain=DOMAIN_EMPTY)
    assert r.returncode == 1
    assert 'WARNING: topic [/nobody/here] does not appear to be published yet' in r.stdout
    assert 'Could not determine the type for the passed topic' in r.stderr


def test_topic_echo_invalid_type():
    r = ros2('topic', 'echo', '/x', 'std_msgs/msg/Nope', '--once')
    assert r.returncode == 1
    assert 'The passed message type is invalid' in r.stderr


# --- service -------------------------------------------------------------------------------

def test_service_list(fixture_node):
    r = ros2_list('service', 'list', expect='/ros2cli_test/trigger')
    names = r.stdout.split()
    assert {'/ros2cli_test/get_public_key', '/ros2cli_test/sign',
            '/ros2cli_test/trigger'} <= set(names)
    assert names == sorted(names)
    r = ros2_list('service', 'list', '-t', expect='/ros2cli_test/sign [')
    assert '/ros2cli_test/sign [poi_interfaces/srv/Sign]\n' in r.stdout
    assert '/ros2cli_test/trigger [std_srvs/srv/Trigger]\n' in r.stdout


def test_service_call_trigger(fixture_node):
    r = ros2('service', 'call', '/ros2cli_test/trigger', 'std_srvs/srv/Trigger', '--timeout', '30',
             domain=DOMAIN_FIXTURE)
    assert r.returncode == 0, r.stderr
    assert r.stdout.endswith(
        'requester: making request: std_srvs.srv.Trigger_Request()\n\n'
        'response:\n'
        "std_srvs.srv.Trigger_Response(success=True, message='triggered')\n\n"), r.stdout


def test_service_call_get_public_key(fixture_node):
    r = ros2('service', 'call', '/ros2cli_test/get_public_key', 'poi_interfaces/srv/GetPublicKey',
             '{}', '--timeout', '30', domain=DOMAIN_FIXTURE)
    assert r.returncode == 0, r.stderr
    assert ('poi_interfaces.srv.GetPublicKey_Response(public_key=[0, 1, 2, 3, '
            in r.stdout)
    assert f"address='0x{'ab' * 20}')" in r.stdout


def test_service_call_sets_fields_from_yaml(fixture_node):
    r = ros2('service', 'call', '/ros2cli_test/sign', 'poi_interfaces/srv/Sign',
             "{robot_address: '0x12', chain_id: 5, timestamp: 9, signature: [1, 2, 3], "
             'enrollment_token: tok}', '--timeout', '30', domain=DOMAIN_FIXTURE)
    assert r.returncode == 0, r.stderr
    assert ("requester: making request: poi_interfaces.srv.Sign_Request(robot_address='0x12', "
            "chain_id=5, timestamp=9, nonce='', signature=[1, 2, 3], enrollment_token='tok')"
            in r.stdout)
    assert ("poi_interfaces.srv.Sign_Response(ok=True, error='0x12', certificate=[3, 2, 1], "
            "controller_address='tok', expiry=9, serial=6)" in r.stdout)


def test_service_call_uint8_array_from_string(fixture_node):
    r = ros2('service', 'call', '/ros2cli_test/sign', 'poi_interfaces/srv/Sign',
             '{signature: abc}', '--timeout', '30', domain=DOMAIN_FIXTURE)
    assert r.returncode == 0, r.stderr
    assert 'certificate=[99, 98, 97]' in r.stdout


@pytest.mark.parametrize('args,error', [
    (['/s', 'poi_interfaces/srv/Nope'], 'The passed service type is invalid'),
    (['/s', 'std_msgs/msg/String'], 'The passed service type is invalid'),
    (['/s', 'poi_interfaces/srv/Sign', '{bogus: 1}'],
     "Failed to populate field: 'Sign_Request' object has no attribute 'bogus'"),
    (['/s', 'poi_interfaces/srv/Sign', '{chain_id: [1]}'], 'Failed to populate field: '),
])
def test_service_call_argument_errors(args, error):
    r = ros2('service', 'call', *args)
    assert r.returncode == 1
    assert error in r.stderr


def test_service_call_wait_timeout():
    r = ros2('service', 'call', '/nobody/here', 'std_srvs/srv/Trigger', '--timeout', '1',
             domain=DOMAIN_EMPTY)
    assert r.returncode == 1
    assert 'waiting for service to become available...' in r.stdout
    assert ("Timed out after 1 s waiting for service '/nobody/here' [std_srvs/srv/Trigger] to "
            'become available') in r.stderr


# --- run -----------------------------------------------------------------------------------

def make_prefix(root, package, executables=()):
    """A fake install prefix: ament index marker plus executables in lib/<pkg>/."""
    index = root / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True, exist_ok=True)
    (index / package).write_text('')
    lib = root / 'lib' / package
    lib.mkdir(parents=True, exist_ok=True)
    for name, body in executables:
        path = lib / name
        path.write_text(body)
        path.chmod(0o755)
    return root


ARGV_SCRIPT = f'#!{sys.executable}\nimport sys\nprint("ARGV", sys.argv[1:])\nsys.exit(3)\n'


def test_run_unknown_package():
    r = ros2('run', 'no_such_pkg', 'whatever')
    assert r.returncode == 1
    assert r.stderr.strip() == "Package 'no_such_pkg' not found"


def test_run_unknown_executable(tmp_path):
    prefix = make_prefix(tmp_path, 'fake_pkg', [('talker', ARGV_SCRIPT)])
    r = ros2('run', 'fake_pkg', 'listener', ament_prefixes=[prefix])
    assert r.returncode == 1
    assert r.stderr.strip() == 'No executable found'


def test_run_executable_from_ament_prefix(tmp_path):
    prefix = make_prefix(tmp_path, 'fake_pkg', [('talker', ARGV_SCRIPT),
                                                ('not_executable', '')])
    (prefix / 'lib' / 'fake_pkg' / 'not_executable').chmod(0o644)
    r = ros2('run', 'fake_pkg', 'talker', 'a', '--flag', '--ros-args', '-p', 'x:=1',
             ament_prefixes=[prefix])
    assert r.returncode == 3  # the executable's own exit code
    assert r.stdout.strip() == "ARGV ['a', '--flag', '--ros-args', '-p', 'x:=1']"


def test_run_resolver_in_process(tmp_path, monkeypatch):
    from ros2_adapter import run
    prefix = make_prefix(tmp_path, 'fake_pkg', [('talker', ARGV_SCRIPT)])
    (prefix / 'lib' / 'fake_pkg' / 'sub').mkdir()
    make_prefix(tmp_path, 'fake_pkg', [('sub/talker', ARGV_SCRIPT)])
    monkeypatch.setenv('AMENT_PREFIX_PATH', f'{prefix}{os.pathsep}{sys.prefix}')
    with pytest.raises(run.MultipleExecutables):
        run.resolve('fake_pkg', 'talker')
    (prefix / 'lib' / 'fake_pkg' / 'sub' / 'talker').unlink()
    assert run.resolve('fake_pkg', 'talker') == ('path', str(prefix / 'lib/fake_pkg/talker'))
    assert run.resolve('fake_pkg', 'nope') is None
    with pytest.raises(run.PackageNotFound):
        run.resolve('no_such_pkg', 'talker')


def make_distribution(site, name, script_in_record):
    """A minimal installed distribution with console script ``hello_<name>``."""
    (site / f'{name}_mod.py').write_text(textwrap.dedent('''\
        import sys
        def main():
            print('ENTRY', sys.argv)
            return 5
    '''))
    info = site / f'{name}-0.1.dist-info'
    info.mkdir()
    (info / 'METADATA').write_text(f'Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n')
    (info / 'entry_points.txt').write_text(
        f'[console_scripts]\nhello_{name} = {name}_mod:main\n')
    if script_in_record:
        bin_dir = site / 'bin'
        bin_dir.mkdir()
        script = bin_dir / f'hello_{name}'
        script.write_text(f'#!{sys.executable}\nimport sys\nsys.path.insert(0, {str(site)!r})\n'
                          f'from {name}_mod import main\nsys.exit(main())\n')
        script.chmod(0o755)
        (info / 'RECORD').write_text(f'bin/hello_{name},,\n{name}_mod.py,,\n')


def test_run_console_script_entry_point(tmp_path):
    make_distribution(tmp_path, 'fakedist', script_in_record=False)
    r = ros2('run', 'fakedist', 'hello_fakedist', 'x', '--ros-args', pythonpath=[tmp_path])
    assert r.returncode == 5, r.stderr
    assert r.stdout.strip() == "ENTRY ['hello_fakedist', 'x', '--ros-args']"


def test_run_console_script_file(tmp_path):
    make_distribution(tmp_path, 'fakescript', script_in_record=True)
    r = ros2('run', 'fakescript', 'hello_fakescript', 'y', pythonpath=[tmp_path])
    assert r.returncode == 5, r.stderr
    assert r.stdout.strip() == f"ENTRY ['{tmp_path}/bin/hello_fakescript', 'y']"


def test_run_installed_ros2_adapter_ros2():
    import importlib.metadata
    try:
        importlib.metadata.distribution('ros2_adapter')
    except importlib.metadata.PackageNotFoundError:
        pytest.skip('ros2_adapter is not pip-installed yet')
    r = ros2('run', 'ros2_adapter', 'ros2', '--help')
    assert r.returncode == 0, r.stderr
    assert 'topic echo' in r.stdout


# --- bag info ------------------------------------------------------------------------------

def write_bag(path, storage):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    msgdef = (pathlib.Path(sys.prefix) / 'share/poi_interfaces/msg/RadioPacket.msg').read_text()
    typestore.register(get_types_from_msg(msgdef, 'poi_interfaces/msg/RadioPacket'))
    string = typestore.types['std_msgs/msg/String']
    radio = typestore.types['poi_interfaces/msg/RadioPacket']
    import numpy
    t0 = 1_700_000_000_123_456_789
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        chatter = writer.add_connection('/chatter', 'std_msgs/msg/String', typestore=typestore)
        packets = writer.add_connection('/radio', 'poi_interfaces/msg/RadioPacket',
                                        typestore=typestore)
        for i in range(3):
            writer.write(chatter, t0 + i * 10**9,
                         typestore.serialize_cdr(string(data=f'hi {i}'), 'std_msgs/msg/String'))
        for i in range(2):
            msg = radio(sender=1, kind=2, payload=numpy.array([1, 2], dtype=numpy.uint8),
                        stamp_tick=i)
            writer.write(packets, t0 + 500_000_000 + i * 10**9,
                         typestore.serialize_cdr(msg, 'poi_interfaces/msg/RadioPacket'))
    return t0


@pytest.mark.parametrize('storage,suffix', [('mcap', '.mcap'), ('sqlite3', '.db3')])
def test_bag_info(tmp_path, storage, suffix):
    bag = tmp_path / 'run_bag'
    t0 = write_bag(bag, storage)
    r = ros2('bag', 'info', str(bag))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.split('\n')
    assert lines[0] == ''
    assert lines[1] == f'Files:             run_bag{suffix}'
    assert re.fullmatch(r'Bag size:          \d+\.\d (KiB|B)|Bag size:          \d+ B', lines[2])
    assert lines[3] == f'Storage id:        {storage}'
    assert lines[4] == 'ROS Distro:        rosbags'
    assert lines[5] == 'Duration:          2.000000000s'
    start = time.strftime('%b %e %Y %H:%M:%S', time.localtime(t0 // 10**9))
    end = time.strftime('%b %e %Y %H:%M:%S', time.localtime(t0 // 10**9 + 2))
    assert lines[6] == f'Start:             {start}.123456789 (1700000000.123456789)'
    assert lines[7] == f'End:               {end}.123456789 (1700000002.123456789)'
    assert lines[8] == 'Messages:          5'
    assert lines[9] == ('Topic information: Topic: /chatter | Type: std_msgs/msg/String | '
                        'Count: 3 | Serialization Format: cdr')
    assert lines[10] == ('                   Topic: /radio | Type: poi_interfaces/msg/RadioPacket'
                         ' | Count: 2 | Serialization Format: cdr')
    assert lines[11:] == ['Service:           0', 'Service information: ', '']
    # a single storage file works too
    r = ros2('bag', 'info', str(bag / f'run_bag{suffix}'))
    assert r.returncode == 0, r.stderr
    assert 'Messages:          5' in r.stdout and 'Duration:          2.000000000s' in r.stdout


def test_bag_info_not_a_bag(tmp_path):
    junk = tmp_path / 'notes.txt'
    junk.write_text('hello')
    empty_dir = tmp_path / 'empty'
    empty_dir.mkdir()
    for path in (junk, empty_dir, tmp_path / 'missing'):
        r = ros2('bag', 'info', str(path))
        assert r.returncode == 1
        assert f'Could not read metadata for {path}' in r.stderr


# --- message conversion (in process) -------------------------------------------------------

def test_set_message_fields_and_yaml():
    from geometry_msgs.msg import Polygon, PoseStamped

    from poi_interfaces.msg import RadioPacket
    from ros2_adapter._message import get_interface, message_to_yaml, set_message_fields

    pose = PoseStamped()
    set_message_fields(pose, {'header': {'frame_id': 'map', 'stamp': {'sec': 3}},
                              'pose': {'position': {'x': 1, 'y': 2.5}}})
    assert message_to_yaml(pose) == textwrap.dedent('''\
        header:
          stamp:
            sec: 3
            nanosec: 0
          frame_id: map
        pose:
          position:
            x: 1.0
            y: 2.5
            z: 0.0
          orientation:
            x: 0.0
            y: 0.0
            z: 0.0
            w: 1.0
    ''')
    polygon = Polygon()
    set_message_fields(polygon, {'points': [{'x': 1.0}, {'y': 2.0}]})
    assert [p.y for p in polygon.points] == [0.0, 2.0]
    packet = RadioPacket()
    set_message_fields(packet, {'payload': 'AB'})
    assert bytes(packet.payload) == b'AB'
    packet.payload = bytes(range(200))
    text = message_to_yaml(packet, truncate_length=2)
    assert 'payload:\n- 0\n- 1\n- \'...\'\n' in text
    assert message_to_yaml(packet, no_arr=True).count('<sequence type: uint8, length: 200>') == 1
    assert get_interface('poi_interfaces/RadioPacket', 'msg') is RadioPacket
    with pytest.raises(ValueError, match='invalid'):
        get_interface('poi_interfaces/srv/Sign', 'msg')

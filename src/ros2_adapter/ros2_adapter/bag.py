"""``ros2 bag info <bag>``: rosbag2's metadata layout, read with ``rosbags`` (MCAP, sqlite3)."""
import argparse
import os
import time

SUBCOMMANDS = {'info': 'Print information about a bag to the screen'}
INDENT = ' ' * 19  # rosbag2: the longest info field plus one space


def _file_size(size):
    units = ('B', 'KiB', 'MiB', 'GiB', 'TiB')
    index = 0
    while size >= 1024 and index < 4:
        size /= 1024
        index += 1
    return f'{size:.{0 if index == 0 else 1}f} {units[index]}'


def _seconds(ns):
    return f'{ns // 10**9}.{ns % 10**9:09d}'


def _time_point(ns):
    t = time.localtime(ns // 10**9)
    return (f"{time.strftime('%b %e %Y', t)} {time.strftime('%H:%M:%S', t)}.{ns % 10**9:09d}"
            f' ({_seconds(ns)})')


def _is_service_event(topic, msgtype):
    return topic.endswith('/_service_event') and msgtype.endswith('_Event')


def read_info(path):
    """Return a dict with the bag's metadata; raises ValueError naming the path if not a bag."""
    from rosbags.rosbag2 import Reader

    if not os.path.exists(path):
        raise ValueError(f"Could not read metadata for {path}: no such file or directory")
    try:
        with Reader(path) as reader:
            conns = [(c.topic, c.msgtype, c.msgcount, c.ext.serialization_format)
                     for c in reader.connections]
            count = reader.message_count
            start = reader.start_time if count else 0
            end = reader.end_time - 1 if count else 0  # rosbags' end time is exclusive
            distro = reader.ros_distro
            if os.path.isdir(path):
                import yaml
                with open(os.path.join(path, 'metadata.yaml'), encoding='utf-8') as f:
                    meta = yaml.safe_load(f)['rosbag2_bagfile_information']
                files = list(meta['relative_file_paths'])
                storage = meta['storage_identifier']
                paths = [os.path.join(path, os.path.basename(f)) for f in files]
            else:
                files, paths = [os.path.basename(path)], [path]
                storage = {'.mcap': 'mcap', '.db3': 'sqlite3'}[os.path.splitext(path)[1]]
    except Exception as e:  # noqa: BLE001 - rosbags raises many kinds; all mean "not a bag"
        raise ValueError(
            f'Could not read metadata for {path}: {e} Please specify the path to the folder '
            "containing an existing 'metadata.yaml' file or a .mcap/.db3 storage file.") from None
    return {'files': files, 'bag_size': sum(os.path.getsize(p) for p in paths if
                                            os.path.exists(p)),
            'storage': storage, 'distro': distro or 'unknown', 'start': start, 'end': end,
            'message_count': count, 'connections': conns}


def format_info(info):
    """The text ``ros2 bag info`` prints (rosbag2_py's format_bag_meta_data, Jazzy)."""
    topics = {}
    for topic, msgtype, count, fmt in info['connections']:  # merge connections per topic
        entry = topics.setdefault((topic, msgtype), [0, fmt])
        entry[0] += count
    regular = sorted((k, v) for k, v in topics.items() if not _is_service_event(*k))
    services = sorted((k, v) for k, v in topics.items() if _is_service_event(*k))
    event_count = sum(v[0] for _, v in services)
    out = ['', 'Files:             ' + f'\n{INDENT}'.join(info['files'])]
    out += [f"Bag size:          {_file_size(info['bag_size'])}",
            f"Storage id:        {info['storage']}",
            f"ROS Distro:        {info['distro']}",
            f"Duration:          {_seconds(info['end'] - info['start'])}s",
            f"Start:             {_time_point(info['start'])}",
            f"End:               {_time_point(info['end'])}",
            f"Messages:          {info['message_count'] - event_count}"]
    lines = [f'Topic: {t} | Type: {ty} | Count: {c} | Serialization Format: {f}'
             for (t, ty), (c, f) in regular]
    out.append('Topic information: ' + f'\n{INDENT}'.join(lines))
    out.append(f'Service:           {len(services)}')
    lines = [f"Service: {t[:-len('/_service_event')]} | Type: {ty[:-len('_Event')]} | "
             f'Event Count: {c} | Serialization Format: {f}' for (t, ty), (c, f) in services]
    out.append('Service information: ' + f'\n{INDENT}  '.join(lines) + ('\n' if lines else ''))
    return '\n'.join(out)


def main(argv):
    parser = argparse.ArgumentParser(prog='ros2 bag info', description=SUBCOMMANDS['info'])
    parser.add_argument('bag_path', help='Bag to open (a rosbag2 directory or a storage file)')
    parser.add_argument('-s', '--storage', help='Storage implementation of bag (detected by '
                        'default; accepted for compatibility)')
    args = parser.parse_args(argv[1:])
    try:
        info = read_info(args.bag_path)
    except ValueError as e:
        return str(e)
    print(format_info(info))
    return 0

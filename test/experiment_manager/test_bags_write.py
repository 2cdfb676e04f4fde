"""Bags written by the recorder's BagWriter open in rosbags and in the mcap library."""
from __future__ import annotations

import sqlite3

import pytest
import yaml

from bags_helpers import RS, cdr, clock_cdr, consensus_scenario, make_run, write_scenario
from experiment_manager.bags import io as bagio
from experiment_manager.bags.recorder import BagWriter, run_config_dict


@pytest.fixture(scope="module")
def mcap_bag(tmp_path_factory):
    sc = consensus_scenario(robots=4, approach="poa")
    return write_scenario(tmp_path_factory.mktemp("w") / "run", sc), sc


def test_anyreader_decodes_without_registration(mcap_bag):
    from rosbags.highlevel import AnyReader

    bag, sc = mcap_bag
    with AnyReader([bag]) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics["/epuck_0/state"] == "poi_interfaces/msg/RobotState"
        assert topics["/epuck_3/chain/status"] == "poi_interfaces/msg/ChainStatus"
        assert topics["/clock"] == "rosgraph_msgs/msg/Clock"
        assert topics[bagio.CONFIG_TOPIC] == topics[bagio.OUTCOME_TOPIC] == "std_msgs/msg/String"
        first = next(iter(reader.messages()))
        assert first[0].topic == bagio.CONFIG_TOPIC and first[1] == 0
        stamps, states = [], []
        for conn, stamp, raw in reader.messages():
            stamps.append(stamp)
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/epuck_1/state":
                states.append((stamp, msg.tick, msg.opinion, msg.final))
        assert stamps == sorted(stamps)
        # the bag timestamp is the message's own tick in sim time
        assert all(stamp == bagio.tick_to_ns(tick) for stamp, tick, _, _ in states)
        assert states[0][2] == sc.initial(1) and states[-1][3] is True


def test_mcap_library_reads_messages_and_schemas(mcap_bag):
    from mcap.reader import make_reader

    bag, _ = mcap_bag
    (mcap_file,) = bag.glob("*.mcap")
    with open(mcap_file, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        names = {s.name for s in summary.schemas.values()}
        assert {"poi_interfaces/msg/RobotState", "poi_interfaces/msg/ChainStatus",
                "poi_interfaces/msg/RunEnd", "poi_interfaces/msg/Poses",
                "poi_interfaces/msg/RadioSummary", "rosgraph_msgs/msg/Clock",
                "std_msgs/msg/String"} <= names
        for s in summary.schemas.values():
            assert s.encoding == "ros2msg" and s.data  # definitions travel with the bag
        rs = next(s for s in summary.schemas.values() if s.name == "poi_interfaces/msg/RobotState")
        assert b"uint64 tick" in rs.data and b"bool final" in rs.data
        count = 0
        topics = set()
        for schema, channel, message in reader.iter_messages():
            count += 1
            topics.add(channel.topic)
            assert channel.message_encoding == "cdr"
            assert message.log_time == message.publish_time
        assert count == summary.statistics.message_count
        assert "/epuck_2/state" in topics and "/arena/run_end" in topics
        meta = list(reader.iter_metadata())
        assert any(m.name == "rosbag2" for m in meta)


def test_config_in_three_places(mcap_bag):
    bag, sc = mcap_bag
    side = yaml.safe_load((bag / bagio.CONFIG_FILE).read_text())
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    custom = yaml.safe_load(meta["custom_data"][bagio.CONFIG_KEY])
    assert side == custom
    assert side["run"]["run_id"] == sc.run.run_id
    assert side["robot_ids"] == [0, 1, 2, 3] and side["with_chain"] is True
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        conn = [c for c in reader.connections if c.topic == bagio.CONFIG_TOPIC]
        (_, _, raw), = list(reader.messages(connections=conn))
        assert yaml.safe_load(reader.deserialize(raw, conn[0].msgtype).data) == side
    # the stored RunSpec is the original's dict (tuples stored as lists) and rebuilds it
    from experiment_manager.bags.recorder import _plain
    from experiment_manager.spec.model import RunSpec

    assert side["run"] == _plain(sc.run.to_dict())
    rebuilt = RunSpec.from_dict(side["run"])
    assert (rebuilt.run_id, rebuilt.seed, rebuilt.black_share) == (sc.run.run_id, sc.run.seed,
                                                                   sc.run.black_share)


def test_sqlite3_storage(tmp_path):
    from rosbags.highlevel import AnyReader

    sc = consensus_scenario(robots=3)
    bag = write_scenario(tmp_path / "sq", sc, storage="sqlite3")
    (db,) = bag.glob("*.db3")
    con = sqlite3.connect(db)
    tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    assert {"messages", "topics", "message_definitions"} <= tables
    types = {r[0] for r in con.execute("SELECT topic_type FROM message_definitions")}
    assert "poi_interfaces/msg/RobotState" in types
    con.close()
    with AnyReader([bag]) as reader:
        n = sum(1 for _ in reader.messages())
        assert n == reader.message_count > 0
    from experiment_manager.bags.analyze import analyze_bag

    a = analyze_bag(bag)
    assert a.outcome.consensus and a.outcome.end_tick == 58 and not a.warnings
    assert a.config["recorder"]["storage"] == "sqlite3"


def test_reorder_buffer_sorts_by_sim_time(tmp_path):
    run, plan = make_run(robots=2)
    w = BagWriter(tmp_path / "r", config=run_config_dict(run, plan))
    for t, m in bagio.run_topics([0, 1], False):
        w.add_topic(t, m)
    # delivered out of order across topics: state of tick 5 before clock 3 and 4
    w.write("/clock", clock_cdr(2))
    w.write("/epuck_0/state", cdr(RS, id=0, tick=5, opinion=1))
    w.write("/clock", clock_cdr(4))
    w.write("/clock", clock_cdr(3))
    w.write("/epuck_1/state", cdr(RS, id=1, tick=0))
    w.close()
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "r"]) as reader:
        seen = [(c.topic, s) for c, s, _ in reader.messages()]
    assert [s for _, s in seen] == sorted(s for _, s in seen)
    assert seen[:3] == [(bagio.CONFIG_TOPIC, 0), ("/epuck_1/state", 0), ("/clock", 2 * 10**8)]
    assert w.late_messages == 0


def test_same_content_whatever_the_delivery_order(tmp_path):
    sc = consensus_scenario(robots=4)
    a = write_scenario(tmp_path / "1" / "run", sc, shuffle=False)
    b = write_scenario(tmp_path / "2" / "run", sc, shuffle=True)
    assert (a / "run.mcap").read_bytes() == (b / "run.mcap").read_bytes()


def test_canonical_bytes_match_rclpy(tmp_path):
    """Recorded bytes decode with rclpy into the message that was published."""
    pytest.importorskip("rclpy")
    from rclpy.serialization import deserialize_message, serialize_message

    from poi_interfaces.msg import ChainStatus, RobotState

    run, plan = make_run(robots=1)
    w = BagWriter(tmp_path / "c", config=run_config_dict(run, plan))
    w.add_topic("/epuck_0/state", RS)
    w.add_topic("/epuck_0/chain/status", bagio.msg_type("ChainStatus"))
    st = RobotState(id=0, tick=7, opinion=1, quality=0.5, phase=1, byzantine=True, final=True)
    ch = ChainStatus(robot_id=0, tick=9, engine="poi", height=4, head_hash=b"\x01\x02",
                     reject_reasons=["bad_seal"], reject_counts=[2], seal_cpu_s=0.125)
    w.write("/epuck_0/state", serialize_message(st))
    w.write("/epuck_0/chain/status", serialize_message(ch))
    assert bagio.stamp_from_raw(RS, serialize_message(st)) == bagio.tick_to_ns(7)
    w.close()
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "c"]) as reader:
        got = {c.topic: raw for c, _, raw in reader.messages()}
    assert deserialize_message(got["/epuck_0/state"], RobotState) == st
    assert deserialize_message(got["/epuck_0/chain/status"], ChainStatus) == ch


def test_bag_size_per_sim_minute(mcap_bag):
    bag, sc = mcap_bag
    size = sum(f.stat().st_size for f in bag.glob("*.mcap"))
    per_min = bagio.bag_size_per_sim_minute(bag)
    assert per_min == pytest.approx(size / (sc.end_tick / 10 / 60))


def test_existing_bag_dir_is_refused_unless_overwrite(tmp_path):
    run, plan = make_run(robots=1)
    BagWriter(tmp_path / "x", config=run_config_dict(run, plan)).close()
    with pytest.raises(bagio.BagError, match="exists already"):
        BagWriter(tmp_path / "x", config=run_config_dict(run, plan))
    BagWriter(tmp_path / "x", config=run_config_dict(run, plan), overwrite=True).close()
    (tmp_path / "y").mkdir()
    (tmp_path / "y" / "notes.txt").write_text("mine")
    with pytest.raises(bagio.BagError, match="not a bag"):
        BagWriter(tmp_path / "y", config=None, overwrite=True)

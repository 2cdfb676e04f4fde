"""Bad bags give a BagError naming the file and the problem; the CLIs print it and exit 2."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bags_helpers import RS, cdr, clock_cdr, consensus_scenario, make_run, write_scenario
from experiment_manager.bags import io as bagio
from experiment_manager.bags.analyze import analyze_bag
from experiment_manager.bags.io import BagError
from experiment_manager.bags.recorder import BagWriter, run_config_dict
from experiment_manager.cli import analyze as analyze_cli

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    sc = consensus_scenario(robots=4)
    base = tmp_path_factory.mktemp("good")
    return {"mcap": write_scenario(base / "m", sc), "sqlite3": write_scenario(base / "s", sc,
                                                                                storage="sqlite3")}


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_truncated_mcap(good, tmp_path):
    bag = _copy(good["mcap"], tmp_path / "m")
    f = bag / "m.mcap"
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError) as err:
        analyze_bag(bag)
    assert str(f) in str(err.value) and "truncated" in str(err.value)
    assert err.value.path == str(f)


def test_unclosed_recording(good, tmp_path):
    """A recorder killed mid-run leaves no metadata.yaml and an MCAP without its end."""
    bag = _copy(good["mcap"], tmp_path / "m")
    (bag / "metadata.yaml").unlink()
    f = bag / "m.mcap"
    f.write_bytes(f.read_bytes()[:-100])
    with pytest.raises(BagError, match="truncated MCAP") as err:
        analyze_bag(bag)
    assert str(f) in str(err.value)


def test_truncated_sqlite(good, tmp_path):
    bag = _copy(good["sqlite3"], tmp_path / "s")
    f = bag / "s.db3"
    data = f.read_bytes()
    f.write_bytes(data[:4096])
    with pytest.raises(BagError) as err:
        analyze_bag(bag)
    assert str(bag) in str(err.value)
    assert any(k in str(err.value) for k in ("truncated", "corrupt", "malformed"))


def test_unknown_message_type(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    run, plan = make_run(robots=1)
    w = Writer(tmp_path / "u", version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    c = w.add_connection("/epuck_0/state", "mystery_msgs/msg/Thing", msgdef="",
                         rihs01="RIHS01_" + "0" * 64)
    w.write(c, 0, b"\x00\x01\x00\x00\x01\x00\x00\x00")
    w.close()
    with pytest.raises(BagError) as err:
        analyze_bag(tmp_path / "u")
    text = str(err.value)
    assert "u.mcap" in text and "unknown message type mystery_msgs/msg/Thing" in text


def test_wrong_type_on_a_known_topic(tmp_path):
    run, plan = make_run(robots=1)
    w = BagWriter(tmp_path / "t", config=run_config_dict(run, plan))
    w.add_topic("/epuck_0/state", bagio.msg_type("Poses"))
    w.write("/epuck_0/state", cdr(bagio.msg_type("Poses"), tick=0))
    w.close()
    with pytest.raises(BagError, match="topic /epuck_0/state has message type "
                                       "poi_interfaces/msg/Poses, expected "
                                       "poi_interfaces/msg/RobotState") as err:
        analyze_bag(tmp_path / "t")
    assert str(tmp_path / "t") in str(err.value)


def test_no_state_topic(tmp_path):
    run, plan = make_run(robots=2)
    w = BagWriter(tmp_path / "n", config=run_config_dict(run, plan))
    w.add_topic("/clock", bagio.CLOCK_TYPE)
    w.write("/clock", clock_cdr(1))
    w.close()
    with pytest.raises(BagError, match=r"missing topic: no /epuck_<i>/state") as err:
        analyze_bag(tmp_path / "n")
    assert str(tmp_path / "n") in str(err.value)


def test_one_robot_missing(tmp_path):
    sc = consensus_scenario(robots=4)
    w = BagWriter(tmp_path / "o", config=run_config_dict(sc.run, sc.plan))
    for r in (0, 1, 2):
        w.add_topic(bagio.state_topic(r), RS)
        w.write(bagio.state_topic(r), cdr(RS, id=r, tick=0))
    w.close()
    with pytest.raises(BagError, match=r"missing topic: /epuck_3/state"):
        analyze_bag(tmp_path / "o")


def test_no_messages_for_a_robot(tmp_path):
    sc = consensus_scenario(robots=4)
    bag = write_scenario(tmp_path / "e", sc, skip_states_of=[2])
    with pytest.raises(BagError, match=r"no messages on /epuck_2/state"):
        analyze_bag(bag)


def test_no_config(tmp_path):
    w = BagWriter(tmp_path / "c", config=None)
    w.add_topic("/epuck_0/state", RS)
    w.write("/epuck_0/state", cdr(RS, id=0, tick=0))
    w.close()
    with pytest.raises(BagError, match="no run configuration"):
        analyze_bag(tmp_path / "c")


def test_not_a_bag(tmp_path):
    with pytest.raises(BagError, match="no such file"):
        analyze_bag(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="no bags found"):
        bagio.find_bags(tmp_path / "empty")
    (tmp_path / "x.txt").write_text("hi")
    with pytest.raises(BagError, match="not a bag"):
        bagio.find_bags(tmp_path / "x.txt")


def test_analyze_cli_prints_the_error_and_exits_2(good, tmp_path, capsys):
    bag = _copy(good["mcap"], tmp_path / "bags" / "m")
    f = bag / "m.mcap"
    f.write_bytes(f.read_bytes()[:300])
    _copy(good["mcap"], tmp_path / "bags" / "ok")  # one good bag next to the bad one
    rc = analyze_cli.main([str(tmp_path / "bags")])
    captured = capsys.readouterr()
    assert rc == 2
    assert f"analyze: error: {f}: truncated" in captured.err
    assert "approach" in captured.out  # the good bag is still summarised
    rc = analyze_cli.main([str(tmp_path / "missing")])
    assert rc == 2 and "no such file" in capsys.readouterr().err


def test_replay_cli_exits_2_on_a_bad_bag(good, tmp_path):
    bag = _copy(good["mcap"], tmp_path / "m")
    (bag / "m.mcap").write_bytes((bag / "m.mcap").read_bytes()[:200])
    env = dict(os.environ, ROS_DOMAIN_ID="165", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR="/tmp/roslog",
               AMENT_PREFIX_PATH=os.environ.get("AMENT_PREFIX_PATH") or sys.prefix,
               PYTHONPATH=os.pathsep.join(str(p) for p in sorted((ROOT / "src").iterdir())
                                          if (p / "setup.py").exists()))
    proc = subprocess.run([sys.executable, "-m", "experiment_manager.cli.replay", str(bag)],
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert f"replay: error: {bag / 'm.mcap'}: truncated" in proc.stderr

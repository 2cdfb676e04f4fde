"""The dashboard's parts without a browser: the sweep's status and control files, the live view of
a run (hostile topic input included, and the real live-feed node on a real ROS graph), the form's
checks, the figures' numbers and the download paths."""
from __future__ import annotations

import io
import json
import math
import os
import subprocess
import time
import zipfile

import pytest

from experiment_manager.dashboard.sweeps import SweepFormError, sweep_arguments
from experiment_manager.live.state import LiveInputError, LiveRunState, describe_end
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.load import load_sweep
from experiment_manager.sweep.feed_files import FeedFileError, read_json, write_json_atomic
from experiment_manager.sweep.progress import Progress
from experiment_manager.sweep.status import (
    ControlFileError,
    ControlWriter,
    ProgressWithStatus,
    SweepControl,
    SweepStatus,
    parse_control,
    read_status,
    status_path,
)

LIVE_DOMAIN = 52


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def small_runs(tmp_path, **keys):
    spec = load_sweep(None, {"robots": 3, "rule": "dc", "max_time": 60, "repetitions": 3, "out": str(tmp_path),
                             **keys})
    return expand_grid(spec)


# -- status: sweep -> dashboard ---------------------------------------------------------------
def test_status_follows_the_sweep_loop_with_the_progress_eta(tmp_path):
    runs = small_runs(tmp_path)
    clock = Clock()
    progress = Progress(total=3, done_already=1, stream=io.StringIO(), clock=clock)
    status = SweepStatus(tmp_path, runs, done_ids=[runs[0].run_id], clock=clock)
    tee = ProgressWithStatus(progress, status)
    doc = read_status(tmp_path)
    assert doc["counts"] == {"pending": 2, "running": 0, "done": 1, "failed": 0, "cancelled": 0}
    assert doc["alive"] and doc["pid"] == os.getpid()

    tee.started(runs[1].run_id, 60.0)
    tee.running(runs[1].run_id, 12.5)
    assert progress.running_runs[runs[1].run_id] == [60.0, 12.5]  # Progress still gets every call
    doc = read_status(tmp_path)
    assert [r["state"] for r in doc["runs"]] == ["done", "running", "pending"]
    assert doc["runs"][1]["sim_time_s"] == 12.5

    clock.t = 20.0
    tee.advance({"run_id": runs[1].run_id, "correct": 1, "consensus": 1, "consensus_time_s": 18.0})
    doc = read_status(tmp_path)
    assert doc["runs"][1]["state"] == "done" and "correct t=18.0s" in doc["runs"][1]["summary"]
    assert doc["eta_s"] == pytest.approx(progress.eta()) == pytest.approx(20.0)
    tee.started(runs[2].run_id, 60.0)
    tee.run_failed(runs[2].run_id, "sweep: run failed: boom")
    tee.running(runs[2].run_id, 30.0)  # a late report of an ended run changes nothing
    status.finish()
    doc = read_status(tmp_path)
    assert doc["runs"][2]["state"] == "failed" and doc["runs"][2]["sim_time_s"] == 0.0
    assert doc["state"] == "finished" and not doc["alive"]
    assert doc["counts"] == {"pending": 0, "running": 0, "done": 2, "failed": 1, "cancelled": 0}


def test_a_killed_sweep_reads_as_not_alive(tmp_path):
    runs = small_runs(tmp_path)
    SweepStatus(tmp_path, runs, done_ids=[])
    doc = json.loads(status_path(tmp_path).read_text())
    dead = subprocess.Popen(["true"])
    dead.wait()
    doc["pid"] = dead.pid
    write_json_atomic(status_path(tmp_path), doc)
    assert read_status(tmp_path)["state"] == "running" and not read_status(tmp_path)["alive"]


@pytest.mark.parametrize("content", ["{not json", json.dumps({"version": 99, "runs": []}), json.dumps([1, 2]),
                                     "\xff\xfe"])
def test_a_bad_status_file_is_a_typed_error(tmp_path, content):
    status_path(tmp_path).write_text(content, encoding="latin-1")
    with pytest.raises(FeedFileError, match="sweep-status.json"):
        read_status(tmp_path)


def test_an_oversized_feed_file_is_refused_unread(tmp_path, monkeypatch):
    from experiment_manager.sweep import feed_files as files

    monkeypatch.setattr(files, "MAX_JSON_BYTES", 100)
    path = tmp_path / "big.json"
    path.write_text(json.dumps({"x": "y" * 200}))
    with pytest.raises(FeedFileError, match="more than the 100"):
        read_json(path)


# -- control: dashboard -> sweep --------------------------------------------------------------
@pytest.mark.parametrize("doc, key", [
    ([], "expected a JSON object"),
    ({"paused": "yes"}, "paused"),
    ({"paused": 1}, "paused"),
    ({"cancelled": "run-1"}, "cancelled"),
    ({"cancelled": [1, 2]}, "cancelled"),
    ({"pause": True}, "unknown key 'pause'"),
])
def test_a_bad_control_document_names_what_is_wrong(doc, key):
    with pytest.raises(ControlFileError, match=key):
        parse_control(doc, "control.json")


def test_control_round_trip_and_a_bad_file_changes_nothing(tmp_path):
    writer = ControlWriter(tmp_path / "control.json")
    warnings = []
    control = SweepControl(writer.path, warn=warnings.append)
    assert control.poll() == (False, frozenset())  # no file yet
    writer.reset()
    writer.set_paused(True)
    writer.cancel("run-b")
    writer.cancel("run-a")
    assert control.poll() == (True, frozenset({"run-a", "run-b"}))
    writer.path.write_text('{"paused": "no"')
    for _ in range(3):
        assert control.poll() == (True, frozenset({"run-a", "run-b"}))
    assert len(warnings) == 1 and "control file" in warnings[0]
    writer.set_paused(False)  # the writer recovers from the bad file too
    assert control.poll() == (False, frozenset())


def test_the_sweep_loop_drops_cancelled_runs_and_pauses(tmp_path):
    from experiment_manager.sweep.loop import apply_control

    runs = small_runs(tmp_path)
    status = SweepStatus(tmp_path, runs, done_ids=[])
    writer = ControlWriter(tmp_path / "control.json")
    writer.reset()
    control = SweepControl(writer.path)
    assert apply_control(control, list(runs), status) == list(runs) and not status.paused
    writer.cancel(runs[1].run_id)
    writer.set_paused(True)
    queue = apply_control(control, list(runs), status)
    assert [r.run_id for r in queue] == [runs[0].run_id, runs[2].run_id]
    doc = read_status(tmp_path)
    assert doc["paused"] and [r["state"] for r in doc["runs"]] == ["pending", "cancelled", "pending"]


# -- the live view of a run -------------------------------------------------------------------
def live(**kw) -> LiveRunState:
    tiles = [[0, 1], [1, 0]]
    return LiveRunState("run-x", [0, 1, 2], kw.pop("with_chain", True), tiles, 2.0, 60.0, **kw)


@pytest.mark.parametrize("feed, match", [
    (lambda s: s.on_poses(10, [0, 7], [0.1, 0.2], [0.1, 0.2], [0.0, 0.0]), "robot id: 7"),
    (lambda s: s.on_poses(10, [0, 1], [0.1], [0.1, 0.2], [0.0, 0.0]), "differ in length"),
    (lambda s: s.on_poses(10, [0, 1, 2, 0], [0.1] * 4, [0.1] * 4, [0.0] * 4), "4 poses for 3 robots"),
    (lambda s: s.on_poses(10, [0, 1], [0.1, math.nan], [0.1, 0.2], [0.0, 0.0]), "poses.x"),
    (lambda s: s.on_poses(10, [0, 1], [0.1, 0.2], [0.1, math.inf], [0.0, 0.0]), "poses.y"),
    (lambda s: s.on_state(0, 10, 2, 0.5, 0, False), "state.opinion"),
    (lambda s: s.on_state(3, 10, 0, 0.5, 0, False), "robot id: 3"),
    (lambda s: s.on_state(0, 10, 0, math.nan, 0, False), "state.quality"),
    (lambda s: s.on_chain(0, engine="poi", height=3, head_hash=b"\x01", forks=0, reorgs=0, rejected_blocks=1,
                          reject_reasons=["bad_seal", "x"], reject_counts=[1], equivocations=0, blocks_sealed=0,
                          tick=5), "reject_reasons"),
    (lambda s: s.on_chain(0, engine="poi", height=-1, head_hash=b"", forks=0, reorgs=0, rejected_blocks=0,
                          reject_reasons=[], reject_counts=[], equivocations=0, blocks_sealed=0, tick=5),
     "chain.height"),
    (lambda s: s.on_end(100, math.nan, True, 0, "consensus"), "run_end.time_s"),
    (lambda s: s.on_final([{"id": 9, "x": 0.1, "y": 0.1, "theta": 0.0}]), "robot id: 9"),
])
def test_hostile_topic_input_is_refused_and_changes_nothing(feed, match):
    state = live()
    state.on_poses(10, [0, 1, 2], [0.1, 0.5, 0.9], [0.1, 0.5, 0.9], [0.0, 1.0, 2.0])
    state.on_state(0, 10, 0, 0.4, 0, False)
    state.on_state(1, 10, 1, 0.6, 1, True)
    before = json.dumps(state.to_dict())
    with pytest.raises(LiveInputError, match=match):
        feed(state)
    assert json.dumps(state.to_dict()) == before


def test_counts_samples_and_chain_as_the_page_draws_them():
    state = live(max_samples=50)
    state.on_state(0, 1, 0, 0.4, 0, False)
    state.on_state(1, 1, 1, 0.6, 0, False)
    state.on_state(2, 1, 1, 1.0, 1, True)  # Byzantine: counted apart
    for tick in range(10, 10_010, 10):
        state.on_poses(tick, [0, 1, 2], [0.1, 0.5, 0.9], [0.1, 0.5, 0.9], [0.0, 0.0, 0.0])
    assert len(state.samples) <= 50 and state.samples[-1] == [1000.0, 1, 1, 1]
    times = [s[0] for s in state.samples]
    assert times == sorted(set(times))
    state.on_poses(20, [0], [1.9], [1.9], [0.0])  # older than what we have: ignored
    assert state.poses[0][:2] == [0.1, 0.1]
    state.on_chain(1, engine="poi", height=7, head_hash=bytes(range(40)), forks=2, reorgs=1, rejected_blocks=40,
                   reject_reasons=[f"rule_{i}" for i in range(30)], reject_counts=[1] * 30, equivocations=0,
                   blocks_sealed=3, tick=990)
    doc = state.to_dict()
    assert doc["counts"] == {"white": 1, "black": 1, "byzantine": 1}
    chain = doc["chain"][0]
    assert chain["robot_id"] == 1 and chain["height"] == 7 and chain["head"] == bytes(range(32)).hex()
    assert len(chain["reasons"]) == 16  # bounded
    state.on_final([{"id": 0, "x": 1.0, "y": 1.5, "theta": 0.0, "opinion": 1, "byzantine": False}])
    state.on_end(10_050, 1005.0, True, 1, "consensus")
    doc = state.to_dict()
    assert doc["counts"] == {"white": 0, "black": 2, "byzantine": 1}
    assert doc["samples"][-1] == [1005.0, 0, 2, 1]
    assert describe_end(doc["end"]) == "consensus on black at 1005.0 s"
    json.dumps(doc, allow_nan=False)  # what write_json_atomic needs


def test_the_live_feed_node_takes_real_topics_and_refuses_a_forged_robot(tmp_path):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from experiment_manager.live.feed import LiveFeedNode
    from experiment_manager.run.supervisor import HISTORY
    from poi_interfaces.msg import Poses, RobotState

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=LIVE_DOMAIN)
    executor = SingleThreadedExecutor(context=context)
    path = tmp_path / "live" / "run-x.json"
    feed = LiveFeedNode(live(with_chain=False), path, write_period_s=0.0, context=context)
    talker = rclpy.create_node("talker", context=context)
    try:
        states = talker.create_publisher(RobotState, "/epuck_0/state", HISTORY)
        poses = talker.create_publisher(Poses, "/arena/poses", 10)
        executor.add_node(feed)
        executor.add_node(talker)
        forged = RobotState(id=2, tick=5, opinion=1, quality=0.9, phase=0, byzantine=False)  # on robot 0's topic
        honest = RobotState(id=0, tick=6, opinion=1, quality=0.5, phase=0, byzantine=False)
        bad_poses = Poses(tick=10, ids=[0, 1], x=[0.5], y=[0.5, 0.6], theta=[0.0, 0.0])
        good_poses = Poses(tick=20, ids=[0, 1, 2], x=[0.5, 0.6, 0.7], y=[0.5, 0.6, 0.7], theta=[0.0, 0.0, 0.0])
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            for pub, msg in ((states, forged), (states, honest), (poses, bad_poses), (poses, good_poses)):
                pub.publish(msg)
            for _ in range(20):
                executor.spin_once(timeout_sec=0.05)
            doc = read_json(path)
            if doc["ignored"] >= 2 and doc["tick"] == 20 and doc["robots"][0]["opinion"] == "black":
                break
        assert doc["ignored"] >= 2  # the forged state and the ragged poses
        assert doc["robots"][0]["opinion"] == "black" and doc["robots"][2]["opinion"] is None
        assert [r["x"] for r in doc["robots"]] == pytest.approx([0.5, 0.6, 0.7])
        assert doc["counts"] == {"white": 0, "black": 1, "byzantine": 0}
    finally:
        executor.shutdown()
        feed.destroy_node()
        talker.destroy_node()
        rclpy.try_shutdown(context=context)


# -- the form ---------------------------------------------------------------------------------
def test_the_form_gives_the_sweep_the_same_runs_as_its_flags(tmp_path):
    from experiment_manager.cli.sweep import build_parser
    from experiment_manager.spec.arguments import overrides_from_args
    from experiment_manager.spec.flags import parse_args_with_bool_flags

    values = {"robots": "4", "rule": "dc,dmvd", "difficulty": "0.52, 0.92", "max_time": "90", "repetitions": "2",
              "record": "false", "seed": ""}
    args, run_ids = sweep_arguments(values, "agent.exploration_mean_s=12\n\n", tmp_path)
    assert not any(a.startswith("--seed") for a in args) and args[-1] == f"--out={tmp_path}"
    parsed = parse_args_with_bool_flags(build_parser(), args)  # what the sweep subprocess parses
    spec = load_sweep(None, overrides_from_args(parsed))
    assert [r.run_id for r in expand_grid(spec)] == run_ids and len(run_ids) == 8
    assert spec.agent["exploration_mean_s"] == 12 and spec.record is False and spec.out == str(tmp_path)


@pytest.mark.parametrize("values, set_lines, key", [
    ({"robots": "0"}, "", "robots"),
    ({"difficulty": "1.5"}, "", "difficulty"),
    ({"rule": "dmvd,dx"}, "", "rule"),
    ({"record": "maybe"}, "", "record"),
    ({"out": "/etc"}, "", "out"),  # DIR is the dashboard's, not the form's
    ({"robots": "3\n--out /etc"}, "", "robots"),
    ({"robots": ["3"]}, "", "robots"),
    ({"robots": "3"}, "agent.nope=1", "agent.nope"),
    ({"robots": "3"}, "nosection=1", "--set"),
    ({"robots": "3"}, "arena.tiles_per_side=0", "tiles_per_side"),
    ({"robots": "3", "byzantine": "3"}, "", "byzantine"),
])
def test_a_bad_form_value_is_refused_with_the_key_named(tmp_path, values, set_lines, key):
    with pytest.raises(SweepFormError) as info:
        sweep_arguments(values, set_lines, tmp_path)
    assert info.value.key == key, str(info.value)
    assert key.split(".")[0].lstrip("-") in str(info.value)


# -- the results view and the downloads -------------------------------------------------------
def _store_rows(out_dir, runs, outcomes):
    from experiment_manager.results.store import ResultStore, row_from_run
    from experiment_manager.run.outcome import RunOutcome, outcome_columns

    with ResultStore(out_dir) as store:
        for run, (consensus, opinion, t) in zip(runs, outcomes):
            outcome = RunOutcome(end_tick=int(t * 10), time_s=t, consensus=consensus, opinion=opinion,
                                 reason="consensus" if consensus else "max_time", final_white=3, final_black=0,
                                 wall_s=2.0)
            store.append(row_from_run(run, **outcome_columns(outcome)))


def test_the_figures_show_the_summaries_of_the_stored_rows(tmp_path):
    from experiment_manager.dashboard.views import results_view
    from experiment_manager.stats.summary import summarize

    runs = small_runs(tmp_path, difficulty="0.52,0.92")
    _store_rows(tmp_path, runs, [(True, 0, 20.0), (True, 1, 30.0), (False, 0, 60.0),
                                 (True, 0, 40.0), (True, 0, 50.0), (True, 0, 44.0)])
    view = results_view(tmp_path)
    assert len(view["rows"]) == 6 and not any(r["has_bag"] for r in view["rows"])
    (fig,) = view["figures"]
    (trace,) = fig["exit_probability"]["data"]
    summaries = summarize(view["rows"])
    assert trace["x"] == [s.difficulty for s in summaries]
    assert trace["y"] == pytest.approx([s.exit_probability for s in summaries])
    assert trace["y"] == pytest.approx([1 / 3, 1.0])
    assert trace["error_y"]["array"] == pytest.approx([s.ci_high - s.exit_probability for s in summaries])
    (box,) = fig["consensus_time"]["data"]
    assert sorted(box["y"]) == sorted(t for s in summaries for t in s.times_s) == [20.0, 40.0, 44.0, 50.0]


def test_empty_directory_has_no_rows_and_no_figures(tmp_path):
    from experiment_manager.dashboard.views import results_view, sweep_state

    assert results_view(tmp_path)["rows"] == [] and results_view(tmp_path)["figures"] == []
    assert sweep_state(tmp_path)["sweep"] is None


@pytest.mark.parametrize("run_id", ["../secret.key", "..", "run/../../etc", "", "a" * 300, "missing-run", ".hidden"])
def test_a_bag_download_names_only_a_bag_of_the_directory(tmp_path, run_id):
    from experiment_manager.dashboard.views import UnknownRunError, bag_folder

    (tmp_path / "bags" / "run-a").mkdir(parents=True)
    (tmp_path / "secret.key").write_text("secret")
    with pytest.raises(UnknownRunError, match="run_id"):
        bag_folder(tmp_path, run_id)


def test_a_bag_zip_holds_the_bag_and_follows_no_link(tmp_path):
    from experiment_manager.dashboard.views import bag_folder, zip_folder

    bag = tmp_path / "bags" / "run-a"
    bag.mkdir(parents=True)
    (bag / "run-a.mcap").write_bytes(b"\x89MCAP0\r\n" + b"x" * 100)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (tmp_path / "secret.key").write_text("secret")
    (bag / "leak").symlink_to(tmp_path / "secret.key")
    buf = io.BytesIO()
    zip_folder(bag_folder(tmp_path, "run-a"), "run-a", buf)
    names = zipfile.ZipFile(io.BytesIO(buf.getvalue())).namelist()
    assert names == ["run-a/metadata.yaml", "run-a/run-a.mcap"]

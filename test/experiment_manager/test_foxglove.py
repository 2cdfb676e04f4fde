"""--foxglove: our messages become Foxglove messages, served over the Foxglove WebSocket protocol.

Unit tests of the conversions (no ROS), then a replayed bag and a real 2-robot sweep served by
the SDK's server and read by a WebSocket client speaking the protocol, scene decoded with the
protobuf schema the server advertises.
"""
from __future__ import annotations

import base64
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bags_helpers import consensus_scenario, make_msg, make_run, write_scenario
from colour_truth import ground_colour_constants, luminance as rgb_luminance
from experiment_manager.live import foxglove_bridge as fb
from experiment_manager.live.foxglove_bridge import ArenaLayout, FoxgloveInputError, FoxgloveServeError, RunView

ROOT = Path(__file__).resolve().parents[2]
RS, CS, POSES = "poi_interfaces/msg/RobotState", "poi_interfaces/msg/ChainStatus", "poi_interfaces/msg/Poses"
SUBPROTOCOL = "foxglove.sdk.v1"  # what foxglove-sdk's server speaks (and the Foxglove app opens)
REPLAY_DOMAIN, SWEEP_BASE_DOMAIN = 57, 58  # the sweep's worker uses base + 1


# -- helpers ----------------------------------------------------------------------------------
def proto_class(schema_data: bytes, name: str = "foxglove.SceneUpdate"):
    """The protobuf class of ``name`` from a FileDescriptorSet (what the server advertises)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    pool = descriptor_pool.DescriptorPool()
    files = {f.name: f for f in descriptor_pb2.FileDescriptorSet.FromString(schema_data).file}
    added = set()

    def add(fname):
        if fname in added:
            return
        for dep in files[fname].dependency:
            add(dep)
        pool.Add(files[fname])
        added.add(fname)

    for fname in files:
        add(fname)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def decode_scene(cls, payload: bytes) -> dict:
    from google.protobuf import json_format

    return json_format.MessageToDict(cls.FromString(payload), preserving_proto_field_name=True)


def scene_class():
    from foxglove.messages import SceneUpdate

    return proto_class(SceneUpdate.get_schema().data)


def state(rid, tick=5, opinion=0, quality=0.75, phase=1, byzantine=False, final=False):
    return make_msg(RS, id=rid, tick=tick, opinion=opinion, quality=quality, phase=phase,
                    byzantine=byzantine, final=final)


def poses(tick, ids, xs, ys, ths):
    return make_msg(POSES, tick=tick, ids=ids, x=xs, y=ys, theta=ths)


def chain_status(rid, **fields):
    base = dict(robot_id=rid, tick=20, engine="poi", height=7, head_hash=b"\xab" * 32, forks=2,
                rejected_blocks=3, reject_reasons=["bad_seal", "unknown_signer"], reject_counts=[1, 2],
                seal_cpu_s=0.5, verify_cpu_s=0.25)
    base.update(fields)
    return make_msg(CS, **base)


@pytest.fixture
def view():
    import foxglove

    v = RunView(foxglove.Context(), [0, 1, 2], with_chain=True,
                layout=ArenaLayout(size_m=1.0, tiles=((0, 1), (1, 1))))
    yield v
    v.close()


# -- pure conversions -------------------------------------------------------------------------
def test_scene_has_one_entity_per_robot_coloured_by_opinion_with_byzantine_ring():
    tick, pose_map = fb.poses_from_msg(poses(30, [2, 0], [0.5, 1.5], [0.25, 1.0], [0.0, math.pi / 2]), [0, 1, 2])
    assert tick == 30 and pose_map == {0: (1.5, 1.0, pytest.approx(math.pi / 2)), 2: (0.5, 0.25, 0.0)}
    states = {0: fb.state_record(state(0, opinion=1), 0), 2: fb.state_record(state(2, byzantine=True), 2)}
    scene = fb.scene_update(pose_map, states, fb.stamp_of_tick(tick, 10), radius_m=0.035)
    by_id = {e["id"]: e for e in scene["entities"]}
    assert sorted(by_id) == ["robot_0", "robot_2"]  # robot 1 has no pose yet: not drawn
    r0, r2 = by_id["robot_0"], by_id["robot_2"]
    assert r0["spheres"][0]["pose"]["position"] == {"x": 1.5, "y": 1.0, "z": 0.035}
    assert r0["spheres"][0]["color"] == fb._colour(fb.OPINION_COLOURS[fb.BLACK])
    assert r2["spheres"][0]["color"] == fb._colour(fb.OPINION_COLOURS[fb.WHITE])
    assert "cylinders" not in r0 and r2["cylinders"][0]["color"] == fb._colour(fb.BYZANTINE_COLOUR)
    heading = r0["arrows"][0]["pose"]["orientation"]  # yaw pi/2 about z
    assert heading["z"] == pytest.approx(math.sqrt(0.5)) and heading["w"] == pytest.approx(math.sqrt(0.5))
    assert {"key": "opinion", "value": "black"} in r0["metadata"]
    assert r0["timestamp"] == {"sec": 3, "nsec": 0}


def luminance(colour: dict) -> float:
    """Of a Foxglove colour (.get: protobuf's JSON form leaves out a channel that is 0)."""
    return rgb_luminance(*(colour.get(k, 0.0) for k in "rgb"))


@pytest.mark.parametrize("name", ["WHITE", "BLACK"])
def test_a_robot_is_drawn_in_the_colour_of_its_opinion(name):
    """A robot of opinion GroundColour.WHITE is drawn near white, one of BLACK near black, opaque."""
    value = ground_colour_constants()[name]
    states = {0: fb.state_record(state(0, opinion=value), 0)}
    scene = fb.scene_update({0: (0.5, 0.5, 0.0)}, states, 0, radius_m=0.035)
    (robot,) = scene["entities"]
    colour = robot["spheres"][0]["color"]
    assert colour["a"] == 1.0
    if name == "WHITE":
        assert luminance(colour) > 0.8, colour
    else:
        assert luminance(colour) < 0.2, colour
    assert {"key": "opinion", "value": name.lower()} in robot["metadata"]


def test_a_white_tile_is_drawn_lighter_than_a_black_one():
    consts = ground_colour_constants()
    layout = ArenaLayout(size_m=1.0, tiles=((consts["WHITE"], consts["BLACK"]),))
    white, black = (c["color"] for c in fb.tiles_entity(layout, 0)["cubes"])
    assert luminance(white) > 0.5 > luminance(black), (white, black)


def test_tiles_are_the_floor_the_arena_builds_from_the_plan():
    from arena_sim.config import ArenaConfig
    from arena_sim.tiles import TileMap
    from experiment_manager.run.plan import arena_config_kwargs

    _, plan = make_run(robots=4)
    layout = ArenaLayout.from_arena_params(plan.arena)
    grid = TileMap.from_config(ArenaConfig(**arena_config_kwargs(plan))).grid
    n = grid.shape[0]
    entity = fb.tiles_entity(layout, 0)
    assert len(entity["cubes"]) == n * n and layout.size_m == 2.0
    side = layout.size_m / n
    dark = fb._colour(fb.TILE_COLOURS[fb.BLACK])
    for cube in entity["cubes"]:
        p = cube["pose"]["position"]
        ix, iy = int(p["x"] / side), int(p["y"] / side)
        assert (cube["color"] == dark) == bool(grid[iy, ix])
    assert sum(c["color"] == dark for c in entity["cubes"]) == int(grid.sum()) > 0


def test_records_carry_numbers_for_plots():
    rec = fb.state_record(state(1, tick=25, opinion=1, quality=0.5, phase=0, byzantine=True), 1)
    assert rec == {"id": 1, "tick": 25, "time_s": 2.5, "opinion": 1, "quality": 0.5, "phase": 0,
                   "byzantine": True, "final": False}
    chain = fb.chain_status_record(chain_status(2, final=True), 2)
    assert chain["height"] == 7 and chain["forks"] == 2 and chain["rejected_blocks"] == 3
    assert chain["rejections"] == {"bad_seal": 1, "unknown_signer": 2}
    assert chain["head"] == "ab" * 32 and chain["time_s"] == 2.0 and chain["final"] is True
    json.dumps(chain)  # a JSON message as it goes on the wire
    counts = fb.opinion_counts_record({0: rec, 2: fb.state_record(state(2, opinion=0), 2)}, [0, 1, 2], 40)
    assert counts == {"tick": 40, "time_s": 4.0, "white": 1, "black": 0, "byzantine": 1, "unknown": 1}


def test_sdk_scene_update_encodes_exactly_the_scene_as_foxglove_schema():
    from google.protobuf import json_format
    from google.protobuf.timestamp_pb2 import Timestamp

    layout = ArenaLayout(size_m=1.0, tiles=((0, 1), (1, 0)))
    states = {3: fb.state_record(state(3, byzantine=True, opinion=1), 3)}
    scene = fb.scene_update({3: (0.4, 0.6, 1.0), 4: (0.1, 0.2, -2.0)}, states, 1_500_000_000, layout,
                            with_tiles=True)
    cls = scene_class()
    decoded = cls.FromString(fb.sdk_scene_update(scene).encode())

    def as_proto_json(value):  # our {"sec", "nsec"} timestamps in protobuf's JSON form
        if isinstance(value, dict):
            if set(value) == {"sec", "nsec"}:
                ts = Timestamp(seconds=value["sec"], nanos=value["nsec"])
                return ts.ToJsonString()
            return {k: as_proto_json(v) for k, v in value.items()}
        if isinstance(value, list):
            return [as_proto_json(v) for v in value]
        return value

    assert decoded == json_format.ParseDict(as_proto_json(scene), cls())
    assert [e.id for e in decoded.entities] == ["tiles", "robot_3", "robot_4"]
    assert len(decoded.entities[0].cubes) == 4 and len(decoded.entities[1].cylinders) == 1


# -- hostile input ----------------------------------------------------------------------------
@pytest.mark.parametrize("msg, words", [
    (lambda: poses(1, [0, 1], [0.1], [0.1, 0.2], [0.0, 0.0]), "different lengths"),
    (lambda: poses(1, [0, 9], [0.1, 0.2], [0.1, 0.2], [0.0, 0.0]), "robot 9 is not in this run"),
    (lambda: poses(1, [1, 1], [0.1, 0.2], [0.1, 0.2], [0.0, 0.0]), "robot 1 appears twice"),
    (lambda: poses(1, [0], [float("nan")], [0.1], [0.0]), "x[0]"),
    (lambda: poses(1, [0], [0.1], [float("inf")], [0.0]), "y[0]"),
])
def test_bad_poses_are_refused_and_draw_nothing(view, msg, words):
    view.on_poses(poses(10, [0], [0.1], [0.1], [0.0]))
    before = (dict(view.states), view._last_tiles_ns, view.rejected)
    with pytest.raises(FoxgloveInputError, match=words.replace("[", r"\[").replace("]", r"\]")):
        view.on_poses(msg())
    assert (dict(view.states), view._last_tiles_ns, view.rejected - 1) == before


@pytest.mark.parametrize("rid, msg, words", [
    (1, lambda: state(2), "id: 2 is not the robot of the topic"),
    (1, lambda: state(1, opinion=7), "opinion: 7 is not one of"),
    (1, lambda: state(1, phase=9), "phase: 9"),
    (1, lambda: state(1, quality=float("nan")), "quality"),
    (7, lambda: state(7), "robot 7 is not in this run"),
])
def test_bad_states_are_refused_and_keep_the_last_good_one(view, rid, msg, words):
    good = view.on_state(1, state(1, opinion=1))
    with pytest.raises(FoxgloveInputError, match=words):
        view.on_state(rid, msg())
    assert view.states == {1: good} and view.rejected == 1  # nothing stored for unknown robot 7


@pytest.mark.parametrize("msg, words", [
    (lambda: chain_status(0, reject_counts=[1]), "2 reject_reasons but 1 reject_counts"),
    (lambda: chain_status(0, reject_reasons=[f"r{i}" for i in range(65)], reject_counts=[1] * 65),
     "65 names"),
    (lambda: chain_status(0, reject_reasons=["x" * 65], reject_counts=[1]), "65 characters"),
    (lambda: chain_status(0, reject_reasons=["a\nb"], reject_counts=[1]), "non-printable"),
    (lambda: chain_status(0, reject_reasons=["a", "a"], reject_counts=[1, 1]), "appears twice"),
    (lambda: chain_status(0, head_hash=b"\x00" * 65), "head_hash: 65 bytes"),
    (lambda: chain_status(0, engine="e" * 100), "engine: text of 100"),
    (lambda: chain_status(1), "robot_id: 1 is not the robot of the topic"),
    (lambda: chain_status(0, seal_cpu_s=float("-inf")), "seal_cpu_s"),
])
def test_bad_chain_status_is_refused(view, msg, words):
    with pytest.raises(FoxgloveInputError, match=words):
        view.on_chain_status(0, msg())
    assert view.chain == {} and view.rejected == 1


def test_chain_status_of_a_classical_run_is_refused():
    import foxglove

    v = RunView(foxglove.Context(), [0], with_chain=False)
    try:
        with pytest.raises(FoxgloveInputError, match="this run has no chains"):
            v.on_chain_status(0, chain_status(0))
        assert v.chain == {} and v.rejected == 1
    finally:
        v.close()


def test_floor_is_resent_every_ten_sim_seconds_and_after_a_loop(view):
    has_tiles = [any(e["id"] == "tiles" for e in view.on_poses(poses(t, [0], [0.1], [0.1], [0.0]))["entities"])
                 for t in (0, 10, 90, 100, 110, 20)]
    assert has_tiles == [True, False, False, True, False, True]  # 20 after 110: a replay started again
    view.want_tiles()  # a client subscribed to the scene
    assert any(e["id"] == "tiles" for e in view.on_poses(poses(30, [0], [0.1], [0.1], [0.0]))["entities"])


# -- flags ------------------------------------------------------------------------------------
@pytest.mark.parametrize("module", ["cli.sweep", "cli.replay"])
def test_foxglove_flags_take_the_boolean_forms(module):
    import importlib

    from experiment_manager.spec.flags import parse_args_with_bool_flags

    parser = importlib.import_module(f"experiment_manager.{module}").build_parser()
    bag = ["some.mcap"] if module == "cli.replay" else []
    for argv, expected in ((["--foxglove"], True), (["--no-foxglove"], False), (["--foxglove", "false"], False),
                           (["--foxglove", "true"], True), ([], False)):
        args = parse_args_with_bool_flags(parser, argv + bag)
        assert args.foxglove is expected and args.foxglove_port == fb.DEFAULT_PORT
    assert parse_args_with_bool_flags(parser, ["--foxglove", "--foxglove-port", "9001"] + bag).foxglove_port == 9001


def test_sweep_port_refuses_parallel_runs_bad_and_busy_ports():
    assert fb.sweep_port(False, 8765, 4) is None
    with pytest.raises(FoxgloveServeError, match="use it with --jobs 1"):
        fb.sweep_port(True, free_port(), 2)
    for bad in (0, 70000, -1):
        with pytest.raises(FoxgloveServeError, match="--foxglove-port"):
            fb.sweep_port(True, bad, 1)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        with pytest.raises(FoxgloveServeError, match="already in use"):
            fb.sweep_port(True, busy.getsockname()[1], 1)


def test_sweep_refuses_foxglove_with_parallel_jobs(tmp_path):
    from experiment_manager.cli import sweep as sweep_cli

    code = sweep_cli.main(["sweep", "--robots", "2", "--approach", "classical", "--repetitions", "2",
                           "--jobs", "2", "--foxglove", "--out", str(tmp_path / "out")])
    assert code == 2 and not (tmp_path / "out").exists()


# -- over the wire ----------------------------------------------------------------------------
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ros_subprocess_env(domain: int) -> dict:
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                ROS_LOG_DIR="/tmp/roslog", AMENT_PREFIX_PATH=os.environ.get("AMENT_PREFIX_PATH") or sys.prefix,
                PYTHONPATH=os.pathsep.join(str(p) for p in sorted((ROOT / "src").iterdir())
                                           if (p / "setup.py").exists()))


class FoxgloveClient:
    """A client of the Foxglove WebSocket protocol: serverInfo, advertise, subscribe, messageData."""

    def __init__(self, port: int, deadline: float, proc: subprocess.Popen) -> None:
        from websockets.sync.client import connect

        while True:  # the server starts with the run
            try:
                self._connection = connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=5)
                break
            except OSError:
                assert proc.poll() is None, proc.communicate()
                assert time.monotonic() < deadline, "the Foxglove server never came up"
                time.sleep(0.05)
        self.ws = self._connection.__enter__()
        assert self.ws.subprotocol == SUBPROTOCOL
        self.server_info = None
        self.channels = {}  # topic -> advertised channel
        self.by_sub = {}  # subscription id -> topic
        self.messages = {}  # topic -> [(log time, payload)]

    def close(self) -> None:
        self._connection.__exit__(None, None, None)

    def pump(self, timeout: float = 1.0) -> None:
        try:
            frame = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return
        if isinstance(frame, str):
            op = json.loads(frame)
            if op["op"] == "serverInfo":
                self.server_info = op
            elif op["op"] == "advertise":
                fresh = [c for c in op["channels"] if c["topic"] not in self.channels]
                self.channels.update({c["topic"]: c for c in op["channels"]})
                subs = []
                for c in fresh:
                    sub_id = len(self.by_sub) + 1
                    self.by_sub[sub_id] = c["topic"]
                    subs.append({"id": sub_id, "channelId": c["id"]})
                if subs:
                    self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        elif frame[0] == 0x01:  # messageData: u32 subscription, u64 log time, payload
            sub_id = int.from_bytes(frame[1:5], "little")
            stamp = int.from_bytes(frame[5:13], "little")
            self.messages.setdefault(self.by_sub[sub_id], []).append((stamp, frame[13:]))

    def json_messages(self, topic: str):
        return [json.loads(p) for _, p in self.messages.get(topic, [])]

    def scenes(self):
        c = self.channels[fb.SCENE_TOPIC]
        cls = proto_class(base64.b64decode(c["schema"]), c["schemaName"])
        return [decode_scene(cls, p) for _, p in self.messages.get(fb.SCENE_TOPIC, [])]


def stop(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return out + err


def handshake(port: int, origin=None):
    """A WebSocket handshake with the server as a browser page of ``origin`` opens it (None: a
    native client, which sends no Origin)."""
    from websockets.sync.client import connect

    return connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], origin=origin, open_timeout=5)


@pytest.fixture
def sweep_server():
    """The server a sweep worker starts at its first run (``serve``), showing a 2-robot run."""
    port = free_port()
    server = fb.serve(port)
    server.new_run("origin-check", [0, 1], with_chain=False)
    try:
        yield port
    finally:
        fb.stop_serving(port)


@pytest.mark.security(finding="front door 7", attack="a page of another origin reads the live Foxglove stream",
                      engine="all", outcome="refused")
def test_a_page_of_another_origin_is_refused_at_the_handshake(sweep_server):
    from websockets.exceptions import InvalidStatus

    for origin in ("http://evil.example", "http://127.0.0.1.evil.example", "http://localhost.evil.example:8765",
                   "null", "file://"):
        with pytest.raises(InvalidStatus) as refused:
            handshake(sweep_server, origin)
        assert refused.value.response.status_code == 403, origin


@pytest.mark.parametrize("origin", [None, "http://127.0.0.1:{port}", "http://localhost:{port}", "http://[::1]:{port}",
                                    "https://localhost", "http://127.0.0.1"])
def test_native_clients_and_loopback_pages_get_the_stream(sweep_server, origin):
    with handshake(sweep_server, origin and origin.format(port=sweep_server)) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        first = json.loads(ws.recv(timeout=5))
        assert first["op"] == "serverInfo" and first["sessionId"] == "origin-check"
        second = json.loads(ws.recv(timeout=5))
        assert second["op"] == "advertise"
        assert {c["topic"] for c in second["channels"]} >= {fb.SCENE_TOPIC, "/epuck_1/state"}


def test_the_sdk_port_behind_the_relay_refuses_what_a_browser_can_open(sweep_server):
    """A page that finds the SDK's own port gets no stream: plain ws:// is not spoken there and
    its TLS certificate is one no browser trusts."""
    import ssl

    from websockets.exceptions import InvalidHandshake, InvalidMessage

    inner = fb.serve(sweep_server).internal_port
    assert inner != sweep_server
    with pytest.raises((InvalidHandshake, InvalidMessage, OSError, EOFError)):
        with handshake(inner, "http://evil.example") as ws:
            ws.recv(timeout=2)
    from websockets.sync.client import connect

    with pytest.raises(ssl.SSLCertVerificationError):
        connect(f"wss://127.0.0.1:{inner}", subprotocols=[SUBPROTOCOL], origin="http://evil.example",
                open_timeout=5)


def test_relay_bounds_its_connections_and_closes_with_the_server(sweep_server):
    import contextlib

    from websockets.exceptions import ConnectionClosed, InvalidStatus

    from experiment_manager.live.foxglove_relay import MAX_CONNECTIONS

    with contextlib.ExitStack() as stack:
        open_ws = [stack.enter_context(handshake(sweep_server)) for _ in range(MAX_CONNECTIONS)]
        for ws in open_ws:
            assert json.loads(ws.recv(timeout=5))["op"] == "serverInfo"
        with pytest.raises(InvalidStatus) as busy:
            handshake(sweep_server)
        assert busy.value.response.status_code == 503
        open_ws.pop().close()
        deadline = time.monotonic() + 10
        while True:  # a freed slot is served again
            try:
                open_ws.append(stack.enter_context(handshake(sweep_server)))
                break
            except InvalidStatus:
                assert time.monotonic() < deadline, "the freed slot was never reused"
                time.sleep(0.05)
        fb.stop_serving(sweep_server)
        with pytest.raises(ConnectionClosed):
            while True:
                open_ws[0].recv(timeout=5)
        with pytest.raises(OSError):
            handshake(sweep_server)


def test_replay_serves_the_run_in_foxglove(tmp_path):
    sc = consensus_scenario(robots=4, approach="poa", byzantine=1)
    bag = write_scenario(tmp_path / "run", sc)
    byz = [r for r in sc.robot_ids if sc.byzantine(r)]
    assert len(byz) == 1
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "experiment_manager.cli.replay", str(bag), "--loop",
                             "--rate", "4", "--foxglove", "--foxglove-port", str(port)],
                            env=ros_subprocess_env(REPLAY_DOMAIN), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 40
    client = None
    try:
        client = FoxgloveClient(port, deadline, proc)

        def finals():
            return {r: s for r in sc.robot_ids
                    for s in client.json_messages(f"/epuck_{r}/state") if s["final"]}

        while time.monotonic() < deadline:
            client.pump()
            scenes = client.scenes() if fb.SCENE_TOPIC in client.messages else []
            if (len(finals()) == len(sc.robot_ids) and any(e["id"] == "tiles" for s in scenes for e in s["entities"])
                    and any(m["final"] for m in client.json_messages(f"/epuck_{byz[0]}/chain/status"))):
                break
        else:
            pytest.fail(f"not everything arrived: {sorted(client.messages)}\n{stop(proc)}")
    finally:
        log = stop(proc)
        if client is not None:
            client.close()
    assert f"Foxglove WebSocket on ws://127.0.0.1:{port}" in log
    assert client.server_info["capabilities"] == ["time"] and client.server_info["sessionId"] == sc.run.run_id
    expected = {fb.SCENE_TOPIC: "foxglove.SceneUpdate", fb.OPINIONS_TOPIC: "poi.OpinionCounts"}
    for r in sc.robot_ids:
        expected[f"/epuck_{r}/state"] = "poi.RobotState"
        expected[f"/epuck_{r}/chain/status"] = "poi.ChainStatus"
    assert {t: c["schemaName"] for t, c in client.channels.items()} == expected
    assert client.channels[fb.SCENE_TOPIC]["encoding"] == "protobuf"
    assert json.loads(client.channels["/epuck_0/state"]["schema"])["properties"]["opinion"] == {"type": "integer"}

    # the scene: the 20 x 20 floor, and each robot where the bag puts it, filled with its opinion
    scenes = client.scenes()
    tiles = next(e for s in scenes for e in s["entities"] if e["id"] == "tiles")
    assert len(tiles["cubes"]) == 400
    last = [s for s in scenes if any(e["id"].startswith("robot_") for e in s["entities"])][-1]
    robots = {e["id"]: e for e in last["entities"] if e["id"].startswith("robot_")}
    assert sorted(robots) == [f"robot_{r}" for r in sc.robot_ids]
    for e in robots.values():
        pos = e["spheres"][0]["pose"]["position"]
        assert (pos["x"], pos["y"]) == pytest.approx((0.1, 0.2))
    byz_entity = robots[f"robot_{byz[0]}"]
    assert byz_entity["cylinders"][0]["color"]["r"] == pytest.approx(fb.BYZANTINE_COLOUR[0])
    assert sum("cylinders" in e for e in robots.values()) == 1
    meta = {e["id"]: {kv["key"]: kv["value"] for kv in e["metadata"]} for e in robots.values()}
    assert {m["opinion"] for m in meta.values()} <= {"white", "black"}

    # per-robot plots: the final states and chain status as recorded, log times in sim time
    final = finals()
    for r in sc.robot_ids:
        assert final[r]["tick"] == sc.end_tick and final[r]["byzantine"] == sc.byzantine(r)
        if not sc.byzantine(r):
            assert final[r]["opinion"] == 0  # the scenario ends in white consensus
        statuses = [m for m in client.json_messages(f"/epuck_{r}/chain/status") if m["final"]]
        if statuses:
            assert statuses[-1]["height"] == sc.chain[r]["height"] and statuses[-1]["engine"] == "poa"
    stamps = [t for t, _ in client.messages[fb.SCENE_TOPIC]]
    assert all(t % 1_000_000_000 == 0 and t <= sc.end_tick * 100_000_000 for t in stamps)  # poses each sim s
    counts = client.json_messages(fb.OPINIONS_TOPIC)
    assert all(c["white"] + c["black"] + c["byzantine"] + c["unknown"] == len(sc.robot_ids) for c in counts)
    assert any(c["byzantine"] == 1 and c["unknown"] == 0 for c in counts)


def test_sweep_serves_its_run_in_foxglove(tmp_path):
    port = free_port()
    out = tmp_path / "out"
    # paced at 2x real time so the client sees the run while it runs
    proc = subprocess.Popen([sys.executable, "-m", "experiment_manager.cli.sweep", "--robots", "2",
                             "--approach", "classical", "--difficulty", "0.52", "--max-time", "12",
                             "--repetitions", "1",
                             "--set", "arena.pace=2", "--no-record", "--jobs", "1", "--out", str(out),
                             "--foxglove", "--foxglove-port", str(port)],
                            env=ros_subprocess_env(SWEEP_BASE_DOMAIN), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 90
    client = None
    try:
        client = FoxgloveClient(port, deadline, proc)
        while time.monotonic() < deadline and proc.poll() is None:
            client.pump(0.5)
            scenes = client.scenes() if fb.SCENE_TOPIC in client.messages else []
            robots = [e for s in scenes for e in s["entities"] if e["id"].startswith("robot_")]
            if {e["id"] for e in robots} == {"robot_0", "robot_1"} and client.json_messages("/epuck_1/state"):
                break
        else:
            pytest.fail(f"the sweep's run did not show: {sorted(client.messages)}\n{stop(proc)}")
        assert "/epuck_0/chain/status" not in client.channels  # a classical run has no chains
        from websockets.exceptions import InvalidStatus

        with pytest.raises(InvalidStatus) as refused:  # the sweep's own server: a foreign page is refused
            handshake(port, "http://evil.example")
        assert refused.value.response.status_code == 403
        assert {"/epuck_0/state", "/epuck_1/state", fb.OPINIONS_TOPIC} <= set(client.channels)
        for e in robots:  # as the viewer draws them: white robots light, black robots dark
            shade = {kv["value"] for kv in e["metadata"] if kv["key"] == "opinion"}
            if shade == {"white"}:
                assert luminance(e["spheres"][0]["color"]) > 0.8, e
            elif shade == {"black"}:
                assert luminance(e["spheres"][0]["color"]) < 0.2, e
        states = client.json_messages("/epuck_1/state")
        assert states[-1]["id"] == 1 and states[-1]["opinion"] in (0, 1)
        out_text, err_text = proc.communicate(timeout=60)  # the sweep finishes on its own
    finally:
        if proc.poll() is None:
            stop(proc)
        if client is not None:
            client.close()
    assert proc.returncode == 0, out_text + err_text
    assert f"Foxglove WebSocket on ws://127.0.0.1:{port}" in out_text
    assert (out / "results.csv").read_text().count("\n") == 2  # header + the run's row


def test_bridge_node_drops_bad_bytes_and_keeps_going():
    """Garbage on a robot's state topic is refused by the bridge; the next good message shows."""
    import foxglove
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import serialize_message

    from bags_helpers import ros_env
    from poi_interfaces.msg import RobotState

    ros_env(56)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=56)
    view = RunView(foxglove.Context(), [0], with_chain=False)
    bridge = fb.make_bridge_node(view, context=context)
    talker = rclpy.create_node("hostile_talker", context=context)
    from experiment_manager.bags.recorder import rclpy_qos

    pub = talker.create_publisher(RobotState, "/epuck_0/state", rclpy_qos("/epuck_0/state"))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(bridge)
    try:
        deadline = time.monotonic() + 20
        while pub.get_subscription_count() == 0:
            executor.spin_once(timeout_sec=0.05)
            assert time.monotonic() < deadline
        good = serialize_message(RobotState(id=0, tick=12, opinion=1, quality=0.5))
        pub.publish(good[:7])  # truncated CDR
        pub.publish(serialize_message(RobotState(id=0, tick=3, opinion=5)))  # well-formed, bad opinion
        pub.publish(good)
        while 0 not in view.states and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert view.states[0]["tick"] == 12 and view.states[0]["opinion"] == 1
        assert view.rejected == 2
    finally:
        executor.shutdown()
        bridge.destroy_node()
        talker.destroy_node()
        rclpy.try_shutdown(context=context)

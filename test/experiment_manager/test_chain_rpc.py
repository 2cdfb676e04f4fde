"""chain-rpc: a recorded 10-robot PoI run's chains, read back with web3.py over JSON-RPC.

One real recorded sweep run (module fixture, ~40 s) with a fixed key secret, so the run is a
pure function of its configuration. Expected values come from the bag itself (the sealed
blocks' hashes and parent links, the final chain statuses, the raw transactions), never from
the code under test. Servers run as subprocesses (``python -m experiment_manager.rpc.cli``),
so a crash fails the test instead of hiding in a thread.
"""
from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import web3  # pinned, as are json-rpc and the ROS stack the sweep runs: a missing one fails, not skips

from src_env import src_env

ROOT = Path(__file__).resolve().parents[2]

DOMAIN = 66
SECRET = "5eed" * 16  # 32 bytes: the run's keys, hence its blocks, are fixed
CONTRACT = "0x00000000000000000000000000000000000D3c15"
OK = 1  # strobel.vy's code of an accepted call


def _env() -> dict:
    return src_env(DOMAIN)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """(bag, facts read from the bag alone) of one recorded 10-robot PoI run."""
    out = tmp_path_factory.mktemp("rpc") / "out"
    out.mkdir()
    secret = out / "secret.key"
    secret.write_text(SECRET + "\n")
    secret.chmod(0o600)
    cmd = [sys.executable, "-m", "experiment_manager.cli.sweep", "--robots", "10", "--approach", "poi",
           "--byzantine", "1", "--max-time", "60", "--repetitions", "1", "--seed", "29",
           "--record", "true", "--out", str(out)]
    proc = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    (bag,) = (out / "bags").iterdir()
    return bag, _bag_facts(bag)


def _bag_facts(bag: Path) -> dict:
    """Sealed blocks, final statuses and robot addresses, straight from the bag's messages."""
    import yaml

    from experiment_manager.bags import io as bagio

    sealed, finals, config = {}, {}, None
    with bagio.open_reader(bag) as reader:
        for conn, _, raw in reader.messages():
            if not (conn.topic.endswith("/chain/sealed") or conn.topic.endswith("/chain/status")
                    or conn.topic == bagio.CONFIG_TOPIC):
                continue
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == bagio.CONFIG_TOPIC:
                config = yaml.safe_load(msg.data)
            elif conn.topic.endswith("/chain/sealed"):
                sealed[bytes(msg.block_hash)] = msg
            elif msg.final:
                finals[int(msg.robot_id)] = msg
    addresses = config["plan"]["robots"][0]["robot_addresses"]
    return {"sealed": sealed, "finals": finals, "addresses": addresses, "run_id": config["run_id"]}


def _canonical(facts: dict, robot: int) -> list:
    """Robot ``robot``'s canonical block hashes, block 1 first, by the bag's parent links."""
    final = facts["finals"][robot]
    out, h = [], bytes(final.head_hash)
    while len(out) < final.height:
        out.append(h)
        h = bytes(facts["sealed"][h].parent_hash)
    return out[::-1]


def _fork_pair(facts: dict):
    """Two robots whose final heads differ (the run forks), and where, by the bag alone."""
    chains = {r: _canonical(facts, r) for r in sorted(facts["finals"])}
    for a in chains:
        for b in chains:
            if a < b and chains[a] != chains[b]:
                pairs = list(zip(chains[a], chains[b]))
                first = next((i + 1 for i, (x, y) in enumerate(pairs) if x != y), None)
                if first is not None:
                    return a, b, first
    raise AssertionError("the recorded run has no two robots on different branches")


class Server:
    """``chain-rpc --bag BAG --robot N --port 0`` as a subprocess, until closed."""

    def __init__(self, bag: Path, robot: int, abi: Path) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "experiment_manager.rpc.cli", "--bag", str(bag), "--robot", str(robot),
             "--port", "0", "--abi-out", str(abi)],
            env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.banner = []
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.banner.append(line)
            if "serving http://" in line:
                self.url = line.split("serving ", 1)[1].strip()
                host, port = self.url.rsplit("/", 1)[-1].rsplit(":", 1)
                self.address = (host, int(port))
                return
        self.proc.kill()
        raise AssertionError("chain-rpc did not start: " + "".join(self.banner) + self.proc.stderr.read())

    def web3(self):
        from web3 import HTTPProvider, Web3
        from web3.middleware import ExtraDataToPOAMiddleware

        w3 = Web3(HTTPProvider(self.url))
        w3.middleware_onion.inject(ExtraDataToPOAMiddleware, layer=0)  # PoI seals live in extraData
        return w3

    def alive(self) -> bool:
        return self.proc.poll() is None

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


@pytest.fixture(scope="module")
def servers(recorded, tmp_path_factory):
    """Servers of two robots on different branches: (server A, server B, fork number, ABI)."""
    bag, facts = recorded
    a, b, first = _fork_pair(facts)
    abi_dir = tmp_path_factory.mktemp("abi")
    started = [Server(bag, a, abi_dir / "a.json"), Server(bag, b, abi_dir / "b.json")]
    started[0].robot, started[1].robot = a, b
    yield started[0], started[1], first, json.loads((abi_dir / "a.json").read_text())
    for s in started:
        s.close()


def _contract(w3, abi):
    return w3.eth.contract(address=CONTRACT, abi=abi)


def _checksum(a: str) -> str:
    from web3 import Web3

    return Web3.to_checksum_address(a)


def test_blocks_numbers_and_hashes_are_the_bags(recorded, servers):
    _, facts = recorded
    for server, full in ((servers[0], True), (servers[1], False)):  # every transaction of one robot's chain
        w3 = server.web3()
        expected = _canonical(facts, server.robot)
        assert w3.eth.chain_id == 1337 and w3.net.version == "1337"
        assert w3.eth.block_number == facts["finals"][server.robot].height == len(expected)
        parent = w3.eth.get_block(0).hash
        for n, h in enumerate(expected, start=1):
            block = w3.eth.get_block(n, full_transactions=full)
            msg = facts["sealed"][h]
            assert (block.number, bytes(block.hash), bytes(block.parentHash)) == (n, h, bytes(parent))
            assert (int(msg.number), int(msg.timestamp), int(msg.tx_count)) == (
                n, block.timestamp, len(block.transactions))
            parent = block.hash
            if not full:
                continue
            assert w3.eth.get_block(block.hash).number == n
            for i, tx in enumerate(block.transactions):
                assert w3.eth.get_transaction(tx.hash).blockNumber == n
                receipt = w3.eth.get_transaction_receipt(tx.hash)
                assert (receipt.blockHash, receipt.transactionIndex, receipt.status) == (block.hash, i, 1)
        assert w3.eth.get_block("latest").hash == expected[-1]
        with pytest.raises(web3.exceptions.BlockNotFound):
            w3.eth.get_block(len(expected) + 1)


def test_contract_calls_read_the_runs_final_flags_and_assignments(recorded, servers):
    _, facts = recorded
    abi = servers[3]
    for server in servers[:2]:
        w3 = server.web3()
        c = _contract(w3, abi)
        final = facts["finals"][server.robot]
        flags = [c.functions.is_byzantine(_checksum(a)).call() for a in facts["addresses"]]
        assert flags == [bool(f) for f in final.flagged_byzantine_by_robot]
        assert c.functions.robot_count().call() == final.registered_voters
        assigned = c.events.OpinionAssigned().get_logs(from_block=0)
        assert assigned, "no assignment logged"
        last = {log.args.robot: log for log in assigned if log.args.code == OK}  # in chain order
        assert set(last) == {_checksum(a) for a in facts["addresses"]}  # every robot registered
        for robot, log in last.items():
            opinion, stable_block, stable_hash = c.functions.assignment(robot).call()
            # the contract's stored assignment is the one its last OpinionAssigned event announced
            assert (opinion, stable_block, stable_hash) == (
                log.args.opinion, log.args.stable_block, log.args.stable_hash)


def _vote_txs(w3, robot_address: str, abi) -> list:
    """(block, tx hash) of every canonical transaction ``robot_address`` sent to ``vote``."""
    from eth_utils import function_abi_to_4byte_selector

    (vote_abi,) = [f for f in abi if f.get("name") == "vote"]
    selector = function_abi_to_4byte_selector(vote_abi)
    out = []
    for n in range(1, w3.eth.block_number + 1):
        for tx in w3.eth.get_block(n, full_transactions=True).transactions:
            if tx["from"] == robot_address and bytes(tx.input[:4]) == selector:
                out.append((n, tx.hash))
    return out


def test_get_logs_returns_every_vote_of_one_robot(recorded, servers):
    _, facts = recorded
    server, abi = servers[0], servers[3]
    w3 = server.web3()
    c = _contract(w3, abi)
    voter = _checksum(facts["addresses"][server.robot])
    logs = c.events.VoteCast().get_logs(from_block=0, to_block="latest", argument_filters={"robot": voter})
    sent = _vote_txs(w3, voter, abi)
    assert sent, "robot cast no vote in the run"
    assert [(log.blockNumber, log.transactionHash) for log in logs] == sent
    assert all(log.args.robot == voter for log in logs)
    accepted = sum(1 for log in logs if log.args.code == OK)
    assert accepted == c.functions.vote_count(voter).call()
    assert len(logs) - accepted == c.functions.rejected_count(voter).call()
    # the same question as a raw filter: every vote of the swarm, this robot's among them
    everyone = w3.eth.get_logs({"fromBlock": 0, "toBlock": "latest", "address": CONTRACT,
                                "topics": [w3.keccak(text="VoteCast(address,uint8,uint8,uint256,uint256)")]})
    assert len(everyone) > len(logs)
    assert {bytes(x.transactionHash) for x in logs} <= {bytes(x.transactionHash) for x in everyone}


def test_writes_get_the_standard_error_and_change_nothing(servers):
    server = servers[0]
    w3 = server.web3()
    height = w3.eth.block_number
    with pytest.raises(web3.exceptions.Web3RPCError) as err:
        w3.eth.send_raw_transaction(b"\x02\xf8")
    assert err.value.rpc_response["error"]["code"] == -32601
    assert "read-only" in err.value.rpc_response["error"]["message"]
    for method, params in (("eth_sendTransaction", [{"from": CONTRACT, "to": CONTRACT, "value": "0x1"}]),
                           ("eth_sign", [CONTRACT, "0x68656c6c6f"]), ("personal_sign", ["0x00", CONTRACT])):
        answer = w3.provider.make_request(method, params)
        assert answer["error"]["code"] == -32601 and "read-only" in answer["error"]["message"], answer
    assert w3.eth.block_number == height and server.alive()


def test_two_robots_agree_below_their_fork_and_the_diff_names_it(recorded, servers):
    bag, facts = recorded
    a, b, first, abi = servers
    wa, wb = a.web3(), b.web3()
    for n in range(first):
        ba, bb = wa.eth.get_block(n, full_transactions=True), wb.eth.get_block(n, full_transactions=True)
        assert ba == bb
    ha, hb = wa.eth.get_block(first).hash, wb.eth.get_block(first).hash
    assert ha != hb
    common = first - 1
    ca, cb = _contract(wa, abi), _contract(wb, abi)
    for addr in facts["addresses"]:
        fn = "robot_info"
        assert getattr(ca.functions, fn)(_checksum(addr)).call(block_identifier=common) == \
            getattr(cb.functions, fn)(_checksum(addr)).call(block_identifier=common)
    assert wa.eth.get_logs({"fromBlock": 0, "toBlock": common}) == wb.eth.get_logs({"fromBlock": 0, "toBlock": common})
    proc = subprocess.run([sys.executable, "-m", "experiment_manager.rpc.cli", "--bag", str(bag),
                           "--diff", str(a.robot), str(b.robot)], env=_env(), capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert f"agree on blocks 0..{common}; first differing block #{first}" in proc.stdout
    assert f"robot {a.robot} {ha.to_0x_hex()}" in proc.stdout and f"robot {b.robot} {hb.to_0x_hex()}" in proc.stdout


def test_cli_refuses_what_it_cannot_serve(recorded, tmp_path, capsys):
    from experiment_manager.rpc.cli import main

    bag, _ = recorded
    cases = [
        (["--bag", str(bag), "--robot", "10"], "robot 10 is not in run"),
        (["--bag", str(tmp_path), "--robot", "0"], "not a bag"),
        (["--run", str(tmp_path / "runs" / "x"), "--robot", "0"], "no bag for this run"),
        (["--bag", str(bag), "--robot", "0", "--host", "0.0.0.0"], "not a loopback address"),
        (["--bag", str(bag), "--robot", "0", "--live"], "give exactly one of --run RUN_DIR, --bag BAG or --live"),
        (["--bag", str(bag), "--robot", "0", "--port", "70000"], "expected 0..65535"),
    ]
    for argv, needle in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert needle in err, (argv, err)


# -- the front door ----------------------------------------------------------------------------
def _post(address, body: bytes, length: int = -1):
    """(status, parsed JSON or None) of one raw HTTP POST (``length``: the declared length)."""
    length = len(body) if length < 0 else length
    with socket.create_connection(address, timeout=30) as sock:
        sock.sendall(b"POST / HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n"
                     b"Content-Type: application/json\r\n" + f"Content-Length: {length}\r\n\r\n".encode() + body)
        raw = b""
        while True:
            chunk = sock.recv(65536)
            if not chunk:
                break
            raw += chunk
    head, _, payload = raw.partition(b"\r\n\r\n")
    status = int(head.split(b" ", 2)[1])
    return status, (json.loads(payload) if payload else None)


def _rpc(method: str, params) -> bytes:
    return json.dumps({"jsonrpc": "2.0", "id": 7, "method": method, "params": params}).encode()


BAD_PARAMS = [
    ("eth_getBlockByNumber", ["0x1"]), ("eth_getBlockByNumber", ["latest", "yes"]),
    ("eth_getBlockByNumber", ["0xzz", False]), ("eth_getBlockByNumber", ["0x" + "f" * 65, False]),
    ("eth_getBlockByHash", ["0x12", False]), ("eth_getBlockByHash", [None, False]),
    ("eth_getTransactionByHash", [12]), ("eth_getTransactionReceipt", []),
    ("eth_getBalance", ["0x" + "00" * 19]), ("eth_getBalance", [CONTRACT, "yesterday"]),
    ("eth_getCode", [CONTRACT, {"blockHash": "0x1", "blockNumber": "0x1"}]),
    ("eth_getStorageAt", [CONTRACT]), ("eth_getStorageAt", [CONTRACT, "slot0", "latest"]),
    ("eth_call", ["not an object", "latest"]), ("eth_call", [{"data": "0x"}, "latest"]),
    ("eth_call", [{"to": CONTRACT, "gas": "0x" + "f" * 20}, "latest"]),
    ("eth_call", [{"to": CONTRACT, "data": "0xabc"}, "latest"]),
    ("eth_call", [{"to": CONTRACT, "bogus": 1}, "latest"]),
    ("eth_call", [{"to": CONTRACT, "data": "0x" + "00" * 70_000}, "latest"]),
    ("eth_getLogs", [{"fromBlock": "0x0", "address": ["0x1"]}]), ("eth_getLogs", ["all"]),
    ("eth_getLogs", [{"topics": [["0x" + "00" * 32]] * 5}]),
    ("eth_getLogs", [{"address": [CONTRACT] * 65}]),
    ("eth_getLogs", [{"blockHash": "0x" + "00" * 32, "fromBlock": "0x0"}]),
    ("eth_chainId", [1]), ("eth_blockNumber", {"a": 1}),
]


@pytest.mark.security(
    finding="chain-rpc front door",
    attack="malformed JSON, JSON nested 200 000 levels deep, a body over 256 KiB (declared and chunked), a batch "
           "of 101 requests, an empty batch, unknown methods and 26 malformed parameter lists (wrong types, sizes, "
           "65-digit numbers, 70 KB call data, 65 filter addresses) sent to `chain-rpc`",
    engine="all",
    outcome="-32700 (the deep nesting before it reaches json's C parser, which segfaulted) / -32600 (HTTP 413 for "
            "the body) / -32601 / -32602 naming the parameter, and the server keeps answering",
)
def test_bad_requests_get_standard_errors_and_the_server_keeps_serving(servers):
    server = servers[0]
    addr = server.address
    status, body = _post(addr, b'{"jsonrpc": "2.0", "id": 1, "method": ')
    assert status == 200 and body["error"]["code"] == -32700
    status, body = _post(addr, b"\xff\xfe not utf-8")
    assert body["error"]["code"] == -32700
    status, body = _post(addr, b"[" * 200_000)  # deeper than Python's json parser can recurse
    assert body["error"]["code"] == -32700
    status, body = _post(addr, b"[" + b",".join([_rpc("eth_chainId", [])] * 101) + b"]")
    assert status == 200 and body["error"]["code"] == -32600 and "at most 100" in body["error"]["message"]
    status, body = _post(addr, b"[]")
    assert body["error"]["code"] == -32600
    status, body = _post(addr, b'{"jsonrpc": "2.0", "id": 1, "params": []}')
    assert body["error"]["code"] == -32600
    status, body = _post(addr, b"[" + b",".join([_rpc("eth_chainId", [])] * 100) + b"]")
    assert status == 200 and [r["result"] for r in body] == ["0x539"] * 100
    status, body = _post(addr, b"", length=256 * 1024 + 1)  # refused on its header, before any byte is read
    assert status == 413 and body["error"]["code"] == -32600
    # a chunked body that never says its length is cut off at the bound too (all of it sent
    # before the answer, so the server reads every byte and closes cleanly)
    with socket.create_connection(addr, timeout=30) as sock:
        sock.sendall(b"POST / HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\nConnection: close\r\n\r\n"
                     + b"".join(b"%x\r\n" % len(c) + c + b"\r\n" for c in [b" " * 65536] * 4 + [b" "]))
        reply = sock.recv(65536)
    assert b" 413 " in reply.split(b"\r\n", 1)[0]
    for method in ("eth_newFilter", "debug_traceTransaction", "admin_peers", "x" * 1000):
        status, body = _post(addr, _rpc(method, []))
        assert body["error"]["code"] == -32601, method
    for method, params in BAD_PARAMS:
        status, body = _post(addr, _rpc(method, params))
        assert status == 200 and body["error"]["code"] == -32602, (method, params, body)
        assert len(body["error"]["message"]) < 300
    status, body = _post(addr, _rpc("eth_blockNumber", []))
    assert status == 200 and int(body["result"], 16) > 0 and server.alive()


HOSTILE = [None, 0, -1, 1.5, 10 ** 80, True, "", "0x", "0x0", "latest", "pending", "0x" + "f" * 64, "0x" + "0" * 64,
           "0x" + "00" * 20, "x" * 10_000, [], {}, [None], {"to": None}, {"blockHash": "0x" + "11" * 32},
           {"fromBlock": "0x0", "toBlock": "0x" + "f" * 64}, {"fromBlock": "0x5", "toBlock": "0x1"}, [[[[[]]]]]]


@pytest.mark.security(
    finding="chain-rpc front door",
    attack="every served method called with 1 to 3 hostile parameters (nulls, negatives, 10^80, floats, "
           "10 000-character strings, nested lists, reversed and 256-bit block ranges, unknown hashes)",
    engine="all",
    outcome="each answer a result or a standard JSON-RPC error (-32602, -32000, -32005), never an internal error "
            "or a dropped connection; the server keeps serving",
)
def test_every_method_survives_hostile_parameters(servers):
    import itertools
    import random

    server = servers[0]
    methods = [
        "eth_chainId", "eth_blockNumber", "eth_getBlockByNumber", "eth_getBlockByHash", "eth_getTransactionByHash",
        "eth_getTransactionReceipt", "eth_getBalance", "eth_getTransactionCount", "eth_getCode",
        "eth_getStorageAt", "eth_call", "eth_getLogs", "net_version", "web3_clientVersion", "eth_syncing"]
    rng = random.Random(29)
    batch = []
    for method in methods:
        for count in (1, 2, 3):
            step = 7 ** (count - 1)  # all single values, a sample of the pairs and triples
            for params in itertools.islice(itertools.product(HOSTILE, repeat=count), 0, None, step):
                batch.append((method, list(params)))
        batch += [(method, [rng.choice(HOSTILE) for _ in range(rng.randint(1, 3))]) for _ in range(20)]
    for i in range(0, len(batch), 100):
        chunk = batch[i:i + 100]
        body = json.dumps([{"jsonrpc": "2.0", "id": k, "method": m, "params": p}
                           for k, (m, p) in enumerate(chunk)]).encode()
        status, answers = _post(server.address, body)
        assert status == 200 and len(answers) == len(chunk)
        for answer in answers:
            error = answer.get("error")
            assert error is None or error["code"] in (-32602, -32000, -32005), (chunk[answer["id"]], answer)
    assert server.alive() and _post(server.address, _rpc("eth_chainId", []))[1]["result"] == "0x539"


def test_a_bag_missing_or_altering_a_block_is_refused_naming_it(recorded):
    """The rebuild checks the bag's blocks again: a gap or a changed byte stops it at that block."""
    import dataclasses

    from experiment_manager.rpc.rebuild import RebuildError, read_run_chains, rebuild

    bag, facts = recorded
    run = read_run_chains(bag)
    robot = min(run.finals)
    chain = _canonical(facts, robot)
    gap = dict(run.blocks)
    del gap[chain[2]]
    with pytest.raises(RebuildError, match=f"robot {robot}: block 0x{chain[2].hex()} of its chain .height 3. "
                                           "is not among the bag's sealed blocks"):
        rebuild(dataclasses.replace(run, blocks=gap), robot)
    number, parent, raw = run.blocks[chain[0]]
    forged = dict(run.blocks)
    forged[chain[0]] = (number, parent, raw[:-1] + bytes([raw[-1] ^ 1]))  # one bit of the last transaction
    with pytest.raises(RebuildError, match=f"robot {robot}: block #1 0x[0-9a-f]{{64}} refused on import"):
        rebuild(dataclasses.replace(run, blocks=forged), robot)
    forged[chain[0]] = (number, parent, b"\xc3\x01\x02\x03")  # RLP, but no block
    with pytest.raises(RebuildError, match=f"robot {robot}: block #1 0x{chain[0].hex()} refused on import"):
        rebuild(dataclasses.replace(run, blocks=forged), robot)
    with pytest.raises(RebuildError, match="robot 10 is not in run"):
        rebuild(run, 10)

"""enroll CLI: token / request / keygen, output parses as the Sign request YAML."""
import os
import stat

import pytest
import yaml
from eth_keys import keys

from swarm_controller import enroll_cli
from swarm_controller.controller import SwarmController
from swarm_controller.keystore import load_key
from swarm_controller.request import SignRequestData

CHAIN = 12
SIGN_FIELDS = ["robot_address", "chain_id", "timestamp", "nonce", "signature", "enrollment_token"]


def run(capsys, *argv):
    code = enroll_cli.main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_keygen_creates_0600_key(tmp_path, capsys):
    path = tmp_path / "robot.key"
    code, out, _ = run(capsys, "keygen", "--out", str(path))
    assert code == 0
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert out.strip() == "0x" + load_key(path).public_key.to_canonical_address().hex()
    code, _, err = run(capsys, "keygen", "--out", str(path))
    assert code == 2 and "already exists" in err
    code, out2, _ = run(capsys, "show", "--robot-key", str(path))
    assert out2 == out


def test_request_yaml_and_end_to_end(tmp_path, capsys):
    state = tmp_path / "state"
    controller = SwarmController(state, state / "controller.key", CHAIN, 60)
    key_path = tmp_path / "robot.key"
    run(capsys, "keygen", "--out", str(key_path))
    code, out, err = run(capsys, "token", "--state-dir", str(state), "--uses", "1")
    assert code == 0 and "stored hashed" in err
    token = out.strip()
    code, out, _ = run(capsys, "request", "--robot-key", str(key_path), "--token", token,
                       "--chain-id", str(CHAIN), "--timestamp", "1000", "--nonce", "abc")
    assert code == 0
    assert len(out.strip().splitlines()) == 1 and '"' not in out  # pastes inside "..."
    body = yaml.safe_load(out)
    assert list(body) == SIGN_FIELDS
    assert body["robot_address"] == "0x" + load_key(key_path).public_key.to_canonical_address().hex()
    assert body["chain_id"] == CHAIN and body["timestamp"] == 1000 and body["nonce"] == "abc"
    from swarm_controller.enrollment import hash_token

    assert body["enrollment_token"].startswith(hash_token(token) + ":")  # a proof, not the token
    assert token not in out
    assert isinstance(body["signature"], list) and len(body["signature"]) == 65
    assert all(isinstance(b, int) and 0 <= b < 256 for b in body["signature"])
    req = SignRequestData(**{**body, "signature": bytes(body["signature"])})
    result = controller.sign(req, now_s=1001)
    assert result.ok, result.error


def test_request_hex_key_default_timestamp_and_command(capsys):
    code, out, _ = run(capsys, "request", "--robot-key-hex", "0x" + "11" * 32,
                       "--chain-id", "3", "--command")
    assert code == 0
    assert out.startswith('ros2 service call /swarm_controller/sign poi_interfaces/srv/Sign "')
    import shlex
    argv = shlex.split(out)
    assert argv[:4] == ["ros2", "service", "call", "/swarm_controller/sign"] and len(argv) == 6
    body = yaml.safe_load(argv[5])
    assert body["timestamp"] > 1_600_000_000 and body["enrollment_token"] == ""
    assert len(body["nonce"]) == 32


def test_token_bound_to_address(tmp_path, capsys):
    addr = "0x" + keys.PrivateKey(b"\x05" * 32).public_key.to_canonical_address().hex()
    code, out, err = run(capsys, "token", "--state-dir", str(tmp_path), "--uses", "3",
                         "--address", addr)
    assert code == 0 and addr in err


@pytest.mark.parametrize("argv, message", [
    (["token", "--state-dir", "X", "--uses", "0"], "--uses"),
    (["token", "--state-dir", "X", "--address", "0x12"], "--address"),
    (["request", "--robot-key-hex", "nothex", "--chain-id", "1"], "--robot-key-hex"),
    (["request", "--robot-key", "/nonexistent/key", "--chain-id", "1"], "does not exist"),
    (["request", "--robot-key-hex", "11" * 32, "--chain-id", "1", "--nonce", "bad nonce"], "nonce"),
])
def test_clear_errors(tmp_path, capsys, argv, message):
    argv = [a.replace("X", str(tmp_path)) for a in argv]
    code, _, err = run(capsys, *argv)
    assert code == 2 and message in err and "error" in err


def test_unsafe_robot_key_refused(tmp_path, capsys):
    path = tmp_path / "robot.key"
    run(capsys, "keygen", "--out", str(path))
    os.chmod(path, 0o644)
    code, _, err = run(capsys, "request", "--robot-key", str(path), "--chain-id", "1")
    assert code == 2 and "chmod 600" in err


def test_argparse_usage_errors(capsys):
    with pytest.raises(SystemExit) as exc:
        enroll_cli.main(["request", "--chain-id", "1"])  # no key given
    assert exc.value.code == 2


def test_command_quoting_survives_shell_special_token(capsys):
    import shlex

    code, out, _ = run(capsys, "request", "--robot-key-hex", "11" * 32, "--chain-id", "3",
                       "--token", 'we"ird$tok`en!', "--command")
    assert code == 0
    body = yaml.safe_load(shlex.split(out)[5])
    from swarm_controller.enrollment import hash_token

    assert body["enrollment_token"].startswith(hash_token('we"ird$tok`en!') + ":")
    assert 'we"ird$tok`en!' not in out

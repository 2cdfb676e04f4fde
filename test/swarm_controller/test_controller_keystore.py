"""swarm_controller.keystore and restart behaviour of SwarmController (no ROS graph)."""
import os
import stat

import pytest
from eth_keys import keys

from poi_chain.certificate import verify_certificate
from swarm_controller.controller import SwarmController
from swarm_controller.keystore import (
    KeyFileError,
    derive_key_from_seed,
    load_key,
    load_or_create_key,
    write_new_key,
)
from swarm_controller.request import make_sign_request

CHAIN = 31337
ROBOT = keys.PrivateKey(b"\x42" * 32)


def _mode(path):
    return stat.S_IMODE(os.stat(path).st_mode)


def test_key_created_with_mode_0600_and_reused(tmp_path):
    path = tmp_path / "sub" / "controller.key"
    old = os.umask(0)  # even with a permissive umask
    try:
        key, created = load_or_create_key(path)
    finally:
        os.umask(old)
    assert created and _mode(path) == 0o600
    again, created_again = load_or_create_key(path)
    assert not created_again and again == key
    assert not [p for p in path.parent.iterdir() if p.name != "controller.key"]  # no temp left


@pytest.mark.parametrize("mode", [0o640, 0o604, 0o644, 0o660, 0o601])
def test_group_or_world_accessible_key_refused(tmp_path, mode):
    path = tmp_path / "k"
    load_or_create_key(path)
    os.chmod(path, mode)
    with pytest.raises(KeyFileError, match="chmod 600"):
        load_key(path)
    with pytest.raises(KeyFileError):
        load_or_create_key(path)


def test_malformed_key_files(tmp_path):
    for i, content in enumerate([b"", b"zz", b"0x" + b"00" * 32, b"0x" + b"ab" * 31, b"\xff\xfe"]):
        path = tmp_path / f"k{i}"
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        os.write(fd, content)
        os.close(fd)
        with pytest.raises(KeyFileError):
            load_key(path)
    with pytest.raises(KeyFileError, match="does not exist"):
        load_key(tmp_path / "missing")


def test_write_new_key_never_clobbers(tmp_path):
    path = tmp_path / "k"
    write_new_key(path, ROBOT)
    with pytest.raises(FileExistsError):
        write_new_key(path, keys.PrivateKey(b"\x01" * 32))
    assert load_key(path) == ROBOT


def test_seeded_key_is_deterministic_and_checked(tmp_path):
    k1, _ = load_or_create_key(tmp_path / "a", seed="run-1")
    k2, _ = load_or_create_key(tmp_path / "b", seed="run-1")
    assert k1 == k2 == derive_key_from_seed("run-1")
    assert load_or_create_key(tmp_path / "a", seed="run-1")[0] == k1
    with pytest.raises(KeyFileError, match="different key"):
        load_or_create_key(tmp_path / "a", seed="run-2")


def _controller(tmp_path, **kw):
    args = dict(state_dir=tmp_path / "state", key_file=tmp_path / "state" / "controller.key",
                chain_id=CHAIN, validity_s=100, allow_list=[ROBOT.public_key.to_checksum_address()])
    args.update(kw)
    return SwarmController(**args)


def test_restart_keeps_key_certificates_and_serials(tmp_path):
    c = _controller(tmp_path)
    assert _mode(c.state_dir) == 0o700
    r1 = c.sign(make_sign_request(ROBOT, CHAIN, 10, "n1"), now_s=10)
    # a renewal (less than half of serial 1's 100 s left) gets the next serial
    r2 = c.sign(make_sign_request(ROBOT, CHAIN, 61, "n2"), now_s=61)
    assert r1.ok and r2.ok and (r1.serial, r2.serial) == (1, 2)
    address = c.address
    del c

    c2 = _controller(tmp_path)
    assert c2.address == address and not c2.key_created
    cert = verify_certificate(r1.certificate, c2.address, CHAIN, now_s=50)
    assert cert.serial == 1 and cert.expiry_s == 110
    kept = c2.sign(make_sign_request(ROBOT, CHAIN, 62, "n3"), now_s=62)
    assert kept.ok and (kept.serial, kept.certificate) == (2, r2.certificate)
    r3 = c2.sign(make_sign_request(ROBOT, CHAIN, 112, "n4"), now_s=112)
    assert r3.ok and r3.serial == 3
    # replay cache survives the restart too
    again = c2.sign(make_sign_request(ROBOT, CHAIN, 112, "n1"), now_s=112)
    assert not again.ok and again.code == "replayed_nonce"


def test_state_dir_bound_to_key_and_chain(tmp_path):
    from swarm_controller.storage import StorageError

    _controller(tmp_path)
    with pytest.raises(StorageError, match="chain"):
        _controller(tmp_path, chain_id=CHAIN + 1)
    with pytest.raises(StorageError, match="controller"):
        _controller(tmp_path, key_file=tmp_path / "other.key")


def test_deterministic_given_state_and_inputs(tmp_path):
    outs = []
    for run in ("a", "b"):
        c = SwarmController(tmp_path / run, tmp_path / run / "k", CHAIN, 100,
                            open_enrollment=True, key_seed="same-seed")
        outs.append([c.sign(make_sign_request(ROBOT, CHAIN, t, f"n{t}"), now_s=t).certificate
                     for t in range(3)] + [c.revoke(ROBOT.public_key.to_canonical_address(), 0, "x")])
    assert outs[0] == outs[1]


def test_torn_ledger_tail_is_tolerated(tmp_path):
    c = _controller(tmp_path)
    assert c.sign(make_sign_request(ROBOT, CHAIN, 1, "n1"), now_s=1).ok
    with open(c.ledger.path, "ab") as fh:
        fh.write(b'{"type":"issue","ser')  # crash mid-append
    c2 = _controller(tmp_path)
    assert c2.ledger.next_serial_for(ROBOT.public_key.to_canonical_address()) == 2
    assert c2.sign(make_sign_request(ROBOT, CHAIN, 52, "n2"), now_s=52).serial == 2  # a renewal
    assert _controller(tmp_path).ledger.next_serial_for(ROBOT.public_key.to_canonical_address()) == 3

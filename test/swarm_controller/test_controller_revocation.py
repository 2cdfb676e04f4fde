"""Revocation through the controller: signed list, ledger, rebuild after restart."""
import json

import pytest
from eth_keys import keys

from poi_chain.certificate import CertificateError
from poi_chain.revocation import RevocationError, RevocationList
from swarm_controller.controller import SwarmController
from swarm_controller.request import make_sign_request
from swarm_controller.storage import StorageError

CHAIN = 5
ROBOTS = [keys.PrivateKey(bytes([i + 1]) * 32) for i in range(3)]
ADDRS = [k.public_key.to_canonical_address() for k in ROBOTS]


@pytest.fixture
def make(tmp_path):
    def _make():
        return SwarmController(tmp_path / "s", tmp_path / "s" / "key", CHAIN, 1000,
                               open_enrollment=True)
    return _make


def _enroll(c, i, nonce):
    r = c.sign(make_sign_request(ROBOTS[i], CHAIN, 10, nonce), 10)
    assert r.ok
    return r


def test_revocation_list_signed_and_verifiable(make):
    c = make()
    r0 = _enroll(c, 0, "a")
    r1 = _enroll(c, 1, "a")
    empty = RevocationList.from_bytes(c.revocation_list_bytes(), c.address, CHAIN)
    assert empty.version == 0 and empty.entries == ()
    data = c.revoke(ADDRS[0], r0.serial, "lost", now_s=20)
    rl = RevocationList.from_bytes(data, c.address, CHAIN)
    assert rl.version == 1 and rl.is_revoked(ADDRS[0], r0.serial)
    assert not rl.is_revoked(ADDRS[1], r1.serial)
    data2 = c.revoke("0x" + ADDRS[1].hex(), None, "byzantine", now_s=21)
    rl2 = RevocationList.from_bytes(data2, c.address, CHAIN)
    assert rl2.newer_than(rl) and rl2.is_revoked(ADDRS[1], 12345)
    with pytest.raises(RevocationError):
        RevocationList.from_bytes(data2, ADDRS[2], CHAIN)
    with pytest.raises(CertificateError):
        c.verify(r1.certificate, 30)
    # after a revocation only a token bound to the robot re-admits it (issue 9, finding 6c)
    token = c.issue_token(address=ADDRS[0])
    again = c.sign(make_sign_request(ROBOTS[0], CHAIN, 10, "b", token), 10)
    assert c.verify(again.certificate, 30).serial == 2  # serials count per robot


def test_revoke_is_idempotent(make):
    c = make()
    _enroll(c, 0, "a")
    first = c.revoke(ADDRS[0], None, "x")
    assert c.revoke(ADDRS[0], None, "again") == first
    assert c.revoke(ADDRS[0], 1, "covered by the wildcard") == first
    assert c.revocation_list.version == 1


def test_revoke_rejects_bad_input(make):
    c = make()
    _enroll(c, 0, "a")
    with pytest.raises(ValueError):
        c.revoke(ADDRS[1], 1, "serial 1 belongs to robot 0")
    with pytest.raises(ValueError):
        c.revoke(ADDRS[0], 99, "never issued")
    with pytest.raises(ValueError):
        c.revoke("0xnothex", 0, "")
    res = c.try_revoke(ADDRS[0], 99, "never issued")
    assert not res.ok and "was not issued" in res.error and res.version == 0
    ok = c.try_revoke("0x" + ADDRS[2].hex(), 0, "pre-emptive ban of an unknown robot")
    assert ok.ok and ok.changed and ok.version == 1


def test_rebuilt_after_restart(make):
    c = make()
    r = _enroll(c, 0, "a")
    _enroll(c, 1, "a")
    c.revoke(ADDRS[0], r.serial, "lost")
    c.revoke(ADDRS[1], None, "byzantine")
    before_obj, before_bytes = c.revocation_list, c.revocation_list_bytes()
    c2 = make()
    assert c2.revocation_list == before_obj
    assert c2.revocation_list_bytes() == before_bytes  # deterministic signature
    assert c2.revocation_list.version == 2
    data = c2.revoke(ADDRS[2], None, "later")
    assert RevocationList.from_bytes(data, c2.address, CHAIN).version == 3
    # the ledger records reasons durably
    lines = [json.loads(x) for x in c2.ledger.path.read_text().splitlines()]
    assert [x["reason"] for x in lines if x["type"] == "revoke"] == ["lost", "byzantine", "later"]
    issued = [(x["robot"], x["serial"]) for x in lines if x["type"] == "issue"]
    assert [s for _, s in issued] == [1, 1] and len({r for r, _ in issued}) == 2  # per-robot serials


def test_tampered_ledger_refused(make):
    c = make()
    _enroll(c, 0, "a")
    c.revoke(ADDRS[0], None, "x")
    text = c.ledger.path.read_text().replace('"version":1', '"version":7')
    c.ledger.path.write_text(text)
    with pytest.raises(StorageError, match="out of sequence"):
        make()

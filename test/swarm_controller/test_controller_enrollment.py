"""Enrollment: every refusal with its reason, tokens, allow-list, open enrollment."""
import dataclasses

import pytest
from eth_keys import keys

from poi_chain.certificate import verify_certificate
from swarm_controller.controller import SwarmController
from swarm_controller.enrollment import TokenStore, hash_token
from swarm_controller.request import make_sign_request

CHAIN = 99
ROBOT = keys.PrivateKey(b"\x42" * 32)
ROBOT_ADDR = ROBOT.public_key.to_canonical_address()
OTHER = keys.PrivateKey(b"\x43" * 32)
OTHER_ADDR = OTHER.public_key.to_canonical_address()
THIRD = keys.PrivateKey(b"\x44" * 32)


@pytest.fixture
def make(tmp_path):
    def _make(**kw):
        args = dict(state_dir=tmp_path / "state", key_file=tmp_path / "controller.key",
                    chain_id=CHAIN, validity_s=600, max_clock_skew_s=5)
        args.update(kw)
        return SwarmController(**args)
    return _make


def _req(key=ROBOT, t=100, nonce="n-1", token="", chain=CHAIN):
    return make_sign_request(key, chain, t, nonce, token)


def _refused(result, code, words):
    assert not result.ok, result
    assert result.code == code
    assert result.error.startswith(words + ":"), result.error
    assert result.certificate == b"" and result.serial == 0


def test_allow_listed_robot_gets_valid_certificate(make):
    c = make(allow_list=["0x" + ROBOT_ADDR.hex()])
    r = c.sign(_req(), now_s=100)
    assert r.ok and r.error == "" and r.serial == 1 and r.expiry == 700
    assert r.controller_address == c.address_hex
    cert = verify_certificate(r.certificate, c.address, CHAIN, now_s=699)
    assert cert.robot_address == ROBOT_ADDR and cert.issuer == c.address
    assert c.ledger.certificates_of(ROBOT.public_key.to_canonical_address())[0].credential == "allow-list"


@pytest.mark.security(
    finding="identity",
    attack="robot neither on the allow-list nor holding a token",
    engine="controller",
    outcome="refused: `not_on_allow_list`",
)
def test_closed_by_default(make):
    _refused(make().sign(_req(), 100), "not_on_allow_list", "not on allow-list")
    _refused(make(allow_list=["0x" + OTHER_ADDR.hex()]).sign(_req(nonce="n-2"), 100),
             "not_on_allow_list", "not on allow-list")


def test_open_enrollment_only_when_configured(make):
    assert not make(open_enrollment=False).sign(_req(), 100).ok
    r = make(open_enrollment=True).sign(_req(nonce="n-2"), 100)
    assert r.ok and r.serial == 1


@pytest.mark.security(
    finding="identity",
    attack="enrollment request with tampered fields or another robot's address",
    engine="controller",
    outcome="refused: `address_mismatch`",
)
def test_open_enrollment_still_authenticated(make):
    c = make(open_enrollment=True)
    forged = dataclasses.replace(_req(key=OTHER), robot_address="0x" + ROBOT_ADDR.hex())
    _refused(c.sign(forged, 100), "address_mismatch", "address mismatch")
    _refused(c.sign(_req(t=200), 100), "stale_timestamp", "stale timestamp")


@pytest.mark.security(
    finding="identity",
    attack="enrollment request with a bad signature",
    engine="controller",
    outcome="refused: `bad_signature`",
)
def test_bad_signature(make):
    c = make(open_enrollment=True)
    req = _req()
    sig = bytearray(req.signature)
    sig[64] = 7  # invalid recovery id
    _refused(c.sign(dataclasses.replace(req, signature=bytes(sig)), 100), "bad_signature", "bad signature")
    zero = dataclasses.replace(req, signature=b"\x00" * 65)
    _refused(c.sign(zero, 100), "bad_signature", "bad signature")


@pytest.mark.security(
    finding="identity",
    attack="enrollment request with tampered fields or another robot's address",
    engine="controller",
    outcome="refused: `address_mismatch`",
)
def test_address_mismatch_when_fields_tampered(make):
    c = make(open_enrollment=True)
    req = _req()
    # signature by ROBOT over other fields: recovers some other address
    _refused(c.sign(dataclasses.replace(req, nonce="changed"), 100), "address_mismatch", "address mismatch")
    _refused(c.sign(dataclasses.replace(req, timestamp=101), 100), "address_mismatch", "address mismatch")


def test_asking_again_gets_the_same_certificate_until_half_its_validity_is_gone(make):
    # an answer lost on the way (or a robot restarted): the robot asks with a fresh nonce
    c = make(allow_list=["0x" + ROBOT_ADDR.hex()])  # validity 600 s
    first = c.sign(_req(t=100, nonce="n-1"), 100)
    again = c.sign(_req(t=398, nonce="n-2"), 398)  # 302 s of 600 left
    assert first.ok and again.ok
    assert (again.serial, again.expiry, again.certificate) == (1, 700, first.certificate)
    assert len(c.ledger.certificates_of(ROBOT_ADDR)) == 1 and len(c.nonces) == 2
    renewed = c.sign(_req(t=401, nonce="n-3"), 401)  # 299 s left: a new certificate
    assert renewed.ok and (renewed.serial, renewed.expiry) == (2, 1001)
    assert renewed.certificate != first.certificate
    # a revoked certificate is never handed out again; the robot needs a bound token
    c.revoke(ROBOT_ADDR, 2, "test", now_s=402)
    _refused(c.sign(_req(t=402, nonce="n-4"), 402), "revoked_certificate", "revoked certificate")


@pytest.mark.security(
    finding="identity",
    attack="request stamped ahead of a restarted controller whose clock is not set yet",
    engine="controller",
    outcome="refused: `clock_not_ready` (retryable, nothing kept)",
)
def test_a_controller_without_a_clock_asks_a_later_robot_to_retry(make):
    # restarted mid-run, no /clock heard yet: its clock reads 0 while the run is at 37 s
    c = make(allow_list=["0x" + ROBOT_ADDR.hex()])
    r = c.sign(_req(t=37, nonce="early"), 0, clock_ready=False)
    _refused(r, "clock_not_ready", "clock not ready")
    assert "ask again" in r.error
    assert (ROBOT_ADDR, "early") not in c.nonces and len(c.nonces) == 0
    # nothing was kept: the same nonce is accepted once the clock is set
    ok = c.sign(_req(t=37, nonce="early"), 38)
    assert ok.ok and ok.serial == 1 and ok.expiry == 38 + 600
    # a request at (or before) the unset clock is judged as usual: a run's first enrollments
    assert c.sign(_req(t=0, nonce="start"), 0, clock_ready=False).ok
    _refused(c.sign(_req(t=0, nonce="start"), 0, clock_ready=False), "replayed_nonce", "replayed nonce")
    # once set, a request ahead of the clock is stale again, not "not ready"
    _refused(c.sign(_req(t=37, nonce="late"), 0), "stale_timestamp", "stale timestamp")


@pytest.mark.security(
    finding="identity",
    attack="stale or future-dated enrollment request",
    engine="controller",
    outcome="refused: `stale_timestamp`",
)
def test_stale_timestamp_both_directions(make):
    c = make(open_enrollment=True)
    assert c.sign(_req(t=95, nonce="a"), 100).ok  # exactly at the skew limit
    assert c.sign(_req(t=105, nonce="b"), 100).ok
    _refused(c.sign(_req(t=94, nonce="c"), 100), "stale_timestamp", "stale timestamp")
    r = c.sign(_req(t=106, nonce="d"), 100)
    _refused(r, "stale_timestamp", "stale timestamp")
    assert "ahead" in r.error


@pytest.mark.security(
    finding="identity",
    attack="replayed enrollment request",
    engine="controller",
    outcome="refused: `replayed_nonce`",
)
def test_replayed_nonce(make):
    c = make(open_enrollment=True)
    req = _req()
    assert c.sign(req, 100).ok
    _refused(c.sign(req, 101), "replayed_nonce", "replayed nonce")
    # the same nonce from another robot is a different pair
    assert c.sign(_req(key=OTHER), 100).ok


@pytest.mark.security(
    finding="identity",
    attack="enrollment request for another chain",
    engine="controller",
    outcome="refused: `wrong_chain`",
)
def test_wrong_chain(make):
    _refused(make(open_enrollment=True).sign(_req(chain=CHAIN + 1), 100), "wrong_chain", "wrong chain")


@pytest.mark.parametrize("change", [
    dict(robot_address="0x1234"),
    dict(robot_address="not hex at all"),
    dict(robot_address="0x" + "zz" * 20),
    dict(signature=b"\x01" * 64),
    dict(signature=b""),
    dict(nonce=""),
    dict(nonce="has space"),
    dict(nonce="x" * 65),
    dict(timestamp=-1),
    dict(timestamp=2 ** 64),
    dict(chain_id=-1),
    dict(enrollment_token="bad token with spaces"),
    dict(enrollment_token="x" * 129),
])
@pytest.mark.security(
    finding="identity",
    attack="malformed enrollment request (bad fields, wrong types)",
    engine="controller",
    outcome="refused: `malformed_request`, never raises",
)
def test_malformed_requests(make, change):
    r = make(open_enrollment=True).sign(dataclasses.replace(_req(), **change), 100)
    _refused(r, "malformed_request", "malformed request")


@pytest.mark.security(
    finding="identity",
    attack="used up or never issued enrollment token",
    engine="controller",
    outcome="refused: `token_used` / `unknown_token`",
)
def test_token_lifecycle(make, tmp_path):
    c = make()
    token = c.issue_token(uses=2)
    # stored hashed only
    raw = (tmp_path / "state" / "tokens.jsonl").read_text()
    assert token not in raw and hash_token(token) in raw
    r1 = c.sign(_req(token=token, nonce="a"), 100)
    r2 = c.sign(_req(key=OTHER, token=token, nonce="b"), 100)
    assert r1.ok and r2.ok
    assert c.ledger.certificates_of(ROBOT.public_key.to_canonical_address())[0].credential.startswith("token:")
    _refused(c.sign(_req(key=THIRD, token=token, nonce="c"), 100), "token_used", "token used")
    _refused(c.sign(_req(key=THIRD, token="poi-never-issued", nonce="d"), 100), "unknown_token", "unknown token")
    assert c.tokens.tokens()[hash_token(token)].uses_left == 0
    # a holder asking again gets its certificate back whatever it presents; no use is taken
    again = c.sign(_req(token=token, nonce="e"), 100)
    assert again.ok and (again.serial, again.certificate) == (r1.serial, r1.certificate)


def test_single_use_token_survives_restart(make):
    c = make()
    token = c.issue_token()
    assert c.sign(_req(token=token, nonce="a"), 100).ok
    _refused(make().sign(_req(key=OTHER, token=token, nonce="b"), 100), "token_used", "token used")


@pytest.mark.security(
    finding="identity",
    attack="enrollment token bound to another robot",
    engine="controller",
    outcome="refused: `token_address_mismatch`",
)
def test_token_bound_to_address(make):
    c = make()
    token = c.issue_token(uses=5, address="0x" + ROBOT_ADDR.hex())
    _refused(c.sign(_req(key=OTHER, token=token), 100), "token_address_mismatch",
             "token bound to another address")
    assert c.sign(_req(token=token), 100).ok


def test_token_not_consumed_by_refused_request(make):
    c = make()
    token = c.issue_token(uses=1)
    _refused(c.sign(_req(token=token, t=0), 100), "stale_timestamp", "stale timestamp")
    assert c.sign(_req(token=token, nonce="fresh"), 100).ok


@pytest.mark.security(
    finding="identity",
    attack="used up or never issued enrollment token",
    engine="controller",
    outcome="refused: `token_used` / `unknown_token`",
)
def test_bad_token_refused_even_if_allow_listed(make):
    c = make(allow_list=["0x" + ROBOT_ADDR.hex()])
    _refused(c.sign(_req(token="poi-unknown"), 100), "unknown_token", "unknown token")


def test_token_issued_by_another_process_is_seen(make, tmp_path):
    c = make()
    token = TokenStore(tmp_path / "state").issue(uses=1)  # e.g. the CLI while the node runs
    assert c.sign(_req(token=token), 100).ok


@pytest.mark.security(
    finding="identity",
    attack="revoked robot re-enrolls",
    engine="controller",
    outcome="refused: `revoked_robot`",
)
def test_revoked_robot_cannot_re_enroll(make):
    c = make(open_enrollment=True)
    assert c.sign(_req(nonce="a"), 100).ok
    c.revoke(ROBOT_ADDR, None, "byzantine", now_s=100)
    _refused(c.sign(_req(nonce="b"), 100), "revoked_robot", "revoked robot")
    _refused(make(open_enrollment=True).sign(_req(nonce="c"), 100), "revoked_robot", "revoked robot")


@pytest.mark.security(
    finding="6",
    attack="(c) robot re-enrolls after a per-serial revocation",
    engine="controller",
    outcome="refused: `revoked_certificate`; only a token bound to the robot re-admits it",
)
def test_serial_revocation_does_not_ban_robot(make):
    c = make(open_enrollment=True)
    r = c.sign(_req(nonce="a"), 100)
    c.revoke(ROBOT_ADDR, r.serial, "lost")
    # open enrollment alone does not undo the revocation (issue 9, finding 6c) ...
    _refused(c.sign(_req(nonce="b"), 100), "revoked_certificate", "revoked certificate")
    # ... a token bound to the robot, the operator's explicit decision, does
    r2 = c.sign(_req(nonce="c", token=c.issue_token(address=ROBOT_ADDR)), 100)
    assert r2.ok and r2.serial == 2


def test_same_request_same_bytes_in_fresh_state(tmp_path):
    certs = []
    for run in ("x", "y"):
        c = SwarmController(tmp_path / run, tmp_path / "shared.key", CHAIN, 600, open_enrollment=True)
        certs.append(c.sign(_req(), 100).certificate)
    assert certs[0] == certs[1]


@pytest.mark.security(
    finding="identity",
    attack="malformed enrollment request (bad fields, wrong types)",
    engine="controller",
    outcome="refused: `malformed_request`, never raises",
)
def test_sign_never_raises_on_garbage(make):
    c = make(open_enrollment=True)
    for change in (dict(robot_address=None), dict(nonce=None), dict(signature=None),
                   dict(enrollment_token=None), dict(timestamp="12")):
        r = c.sign(dataclasses.replace(_req(), **change), 100)
        assert not r.ok and r.code == "malformed_request"

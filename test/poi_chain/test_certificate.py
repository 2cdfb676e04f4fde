"""poi_chain.certificate and poi_chain.revocation: encoding, verification, rejection."""
import pytest
import rlp
from eth_keys import keys

from poi_chain.certificate import (
    CERTIFICATE_DOMAIN,
    MAX_CERTIFICATE_BYTES,
    Certificate,
    CertificateBadSignature,
    CertificateError,
    CertificateExpired,
    CertificateMalformed,
    CertificateWrongChain,
    decode_certificate,
    issue_certificate,
    verify_certificate,
)
from poi_chain.revocation import ALL_SERIALS, RevocationError, RevocationList

CTRL = keys.PrivateKey(b"\x11" * 32)
CTRL_ADDR = CTRL.public_key.to_canonical_address()
ROBOT = keys.PrivateKey(b"\x22" * 32)
ROBOT_ADDR = ROBOT.public_key.to_canonical_address()
OTHER = keys.PrivateKey(b"\x33" * 32)
CHAIN = 4242


def _cert(**kw):
    args = dict(robot_address=ROBOT_ADDR, serial=1, expiry_s=1000, chain_id=CHAIN)
    args.update(kw)
    return issue_certificate(CTRL, **args)


def test_round_trip():
    cert = _cert(serial=7)
    c = verify_certificate(cert, CTRL_ADDR, CHAIN, now_s=10)
    assert c == Certificate(ROBOT_ADDR, 7, 1000, CHAIN, CTRL_ADDR)
    with pytest.raises(Exception):
        c.serial = 8  # frozen


def test_deterministic_and_compact():
    assert _cert() == _cert()
    assert _cert(serial=2) != _cert()
    big = issue_certificate(CTRL, ROBOT_ADDR, 2**64 - 1, 2**64 - 1, 2**64 - 1)
    assert len(big) <= MAX_CERTIFICATE_BYTES
    assert len(_cert()) < 130


def test_layout():
    fields = rlp.decode(_cert())
    assert len(fields) == 7
    assert fields[0] == b"\x01"
    assert fields[1] == CERTIFICATE_DOMAIN
    assert fields[3] == ROBOT_ADDR
    assert len(fields[6]) == 65
    assert decode_certificate(_cert())[2] == ROBOT_ADDR


def test_expired():
    cert = _cert(expiry_s=100)
    verify_certificate(cert, CTRL_ADDR, CHAIN, now_s=99)
    with pytest.raises(CertificateExpired):
        verify_certificate(cert, CTRL_ADDR, CHAIN, now_s=100)


def test_wrong_chain():
    with pytest.raises(CertificateWrongChain):
        verify_certificate(_cert(), CTRL_ADDR, CHAIN + 1, now_s=0)


def test_wrong_controller():
    forged = issue_certificate(OTHER, ROBOT_ADDR, 1, 1000, CHAIN)
    with pytest.raises(CertificateBadSignature):
        verify_certificate(forged, CTRL_ADDR, CHAIN, now_s=0)


@pytest.mark.security(
    finding="identity",
    attack="certificate fields tampered (address, serial, expiry)",
    engine="poi",
    outcome="typed `CertificateBadSignature`",
)
def test_tampered_fields_fail_signature():
    fields = list(rlp.decode(_cert()))
    for index, value in ((3, OTHER.public_key.to_canonical_address()), (4, 9), (5, 10**6)):
        tampered = list(fields)
        tampered[index] = value
        with pytest.raises(CertificateBadSignature):
            verify_certificate(rlp.encode(tampered), CTRL_ADDR, CHAIN, now_s=0)


@pytest.mark.security(
    finding="identity",
    attack="malleable (high-s) controller signature on a certificate",
    engine="poi",
    outcome="typed `CertificateBadSignature`",
)
def test_high_s_signature_rejected():
    n = 0xFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFEBAAEDCE6AF48A03BBFD25E8CD0364141
    fields = list(rlp.decode(_cert()))
    sig = fields[6]
    r, s, v = sig[:32], int.from_bytes(sig[32:64], "big"), sig[64]
    fields[6] = r + (n - s).to_bytes(32, "big") + bytes([1 - v])  # the malleable twin
    with pytest.raises(CertificateBadSignature):
        verify_certificate(rlp.encode(fields), CTRL_ADDR, CHAIN, now_s=0)


@pytest.mark.parametrize(
    "mutate",
    [
        lambda c: b"",
        lambda c: c[:-1],
        lambda c: c + b"\x00",
        lambda c: b"\x00" * (MAX_CERTIFICATE_BYTES + 1),
        lambda c: rlp.encode(list(rlp.decode(c))[:6]),
        lambda c: rlp.encode([2] + list(rlp.decode(c))[1:]),
        lambda c: rlp.encode([1, b"POI-SWARM/certificate/v2"] + list(rlp.decode(c))[2:]),
        lambda c: rlp.encode(list(rlp.decode(c))[:3] + [b"\x01" * 19] + list(rlp.decode(c))[4:]),
        lambda c: rlp.encode(list(rlp.decode(c))[:6] + [b"\x00" * 64]),
        lambda c: rlp.encode(list(rlp.decode(c))[:4] + [b"\x00\x01"] + list(rlp.decode(c))[5:]),
        lambda c: rlp.encode(list(rlp.decode(c))[:4] + [0] + list(rlp.decode(c))[5:]),
        lambda c: "not bytes",
    ],
)
@pytest.mark.security(
    finding="identity",
    attack="malformed certificate (12 kinds: truncated, trailing byte, oversized, wrong version, domain or lengths)",
    engine="poi",
    outcome="typed `CertificateMalformed`",
)
def test_malformed(mutate):
    with pytest.raises(CertificateMalformed):
        verify_certificate(mutate(_cert()), CTRL_ADDR, CHAIN, now_s=0)


def test_errors_share_base_class():
    for cls in (CertificateMalformed, CertificateBadSignature, CertificateExpired, CertificateWrongChain):
        assert issubclass(cls, CertificateError)


def test_issue_validates_arguments():
    with pytest.raises(ValueError):
        issue_certificate(CTRL, b"\x00" * 19, 1, 1, 1)
    with pytest.raises(ValueError):
        issue_certificate(CTRL, ROBOT_ADDR, 0, 1, 1)  # serials start at 1
    with pytest.raises(ValueError):
        issue_certificate(CTRL, ROBOT_ADDR, 1, 2**64, 1)


# ---- revocation lists ------------------------------------------------------------------

def test_revocation_round_trip_and_queries():
    rl = RevocationList().revoke(ROBOT_ADDR, 3).revoke(b"\x01" * 20)
    assert rl.version == 2
    data = rl.to_bytes(CTRL, CHAIN)
    got = RevocationList.from_bytes(data, CTRL_ADDR, CHAIN)
    assert got == rl
    assert got.entries == tuple(sorted(got.entries))
    assert got.is_revoked(ROBOT_ADDR, 3)
    assert not got.is_revoked(ROBOT_ADDR, 4)
    assert got.is_revoked(b"\x01" * 20, 12345)  # serial 0 = all
    assert got.is_robot_revoked(b"\x01" * 20) and not got.is_robot_revoked(ROBOT_ADDR)
    assert data == rl.to_bytes(CTRL, CHAIN)  # deterministic


def test_revocation_entries_normalised():
    rl = RevocationList(5, ((b"\x02" * 20, 1, 30), (b"\x01" * 20, 2), (b"\x02" * 20, 1, 20)))
    # (address, serial, effective_s); a 2-tuple is effective from 0; a duplicate keeps the earlier point
    assert rl.entries == ((b"\x01" * 20, 2, 0), (b"\x02" * 20, 1, 20))


def test_revocation_monotonic():
    a = RevocationList()
    b = a.revoke(ROBOT_ADDR, ALL_SERIALS)
    assert b.newer_than(a) and not a.newer_than(b) and not b.newer_than(b)
    assert b.newer_than(None)


@pytest.mark.security(
    finding="identity",
    attack="revocation list forged, for another chain, truncated, re-versioned unsigned, or unsorted",
    engine="poi",
    outcome="typed `RevocationError`",
)
def test_revocation_rejections():
    rl = RevocationList().revoke(ROBOT_ADDR, 1)
    data = rl.to_bytes(CTRL, CHAIN)
    with pytest.raises(RevocationError):
        RevocationList.from_bytes(data, OTHER.public_key.to_canonical_address(), CHAIN)
    with pytest.raises(RevocationError):
        RevocationList.from_bytes(data, CTRL_ADDR, CHAIN + 1)
    with pytest.raises(RevocationError):
        RevocationList.from_bytes(data[:-1], CTRL_ADDR, CHAIN)
    with pytest.raises(RevocationError):
        RevocationList.from_bytes(data + b"\x00", CTRL_ADDR, CHAIN)
    fields = list(rlp.decode(data))
    fields[2] = 9  # bump version without re-signing
    with pytest.raises(RevocationError):
        RevocationList.from_bytes(rlp.encode(fields), CTRL_ADDR, CHAIN)
    # unsorted entries are refused even when correctly signed
    from eth_utils import keccak

    from poi_chain.revocation import REVOCATION_DOMAIN
    entries = [[b"\x02" * 20, 1, 0], [b"\x01" * 20, 1, 0]]
    digest = keccak(rlp.encode([REVOCATION_DOMAIN, CHAIN, 1, entries]))
    sig = CTRL.sign_msg_hash(digest).to_bytes()
    with pytest.raises(RevocationError, match="sorted"):
        RevocationList.from_bytes(
            rlp.encode([REVOCATION_DOMAIN, CHAIN, 1, entries, sig]), CTRL_ADDR, CHAIN
        )


@pytest.mark.security(
    finding="identity",
    attack="certificate bytes offered as a revocation list",
    engine="poi",
    outcome="typed `RevocationError` (domain separation)",
)
def test_certificate_signature_not_valid_as_revocation_list():
    # domain separation: a certificate's bytes never parse as a revocation list
    with pytest.raises(RevocationError):
        RevocationList.from_bytes(_cert(), CTRL_ADDR, CHAIN)


def test_a_certificate_verified_once_is_still_checked_for_expiry_chain_and_controller():
    """verify_certificate memoises the signature check; every other input is still applied."""
    import poi_chain.certificate as certificate

    cert = _cert(expiry_s=500)
    calls = []
    real = certificate.recover_signer
    certificate.recover_signer = lambda *a: calls.append(a) or real(*a)
    try:
        certificate._verify_signed_memo.cache_clear()
        assert verify_certificate(cert, CTRL_ADDR, CHAIN, now_s=10).robot_address == ROBOT_ADDR
        assert verify_certificate(cert, CTRL_ADDR, CHAIN, now_s=499).serial == 1
        assert len(calls) == 1  # the second verification reused the first's signature check
        with pytest.raises(CertificateExpired):
            verify_certificate(cert, CTRL_ADDR, CHAIN, now_s=500)
        with pytest.raises(CertificateWrongChain):
            verify_certificate(cert, CTRL_ADDR, CHAIN + 1, now_s=10)
        other_addr = OTHER.public_key.to_canonical_address()
        with pytest.raises(CertificateBadSignature):
            verify_certificate(cert, other_addr, CHAIN, now_s=10)
    finally:
        certificate.recover_signer = real

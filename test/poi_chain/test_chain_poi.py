"""PoI engine: valid blocks are accepted, each invalid kind is rejected with its typed error."""
import math
from fractions import Fraction

import pytest
import rlp
from eth.vm.forks.london.blocks import LondonBlock

from chain_assertions import rejects
from poi_chain.certificate import issue_certificate
from poi_chain.crypto import SEAL_BYTES, recover_address, seal_hash
from poi_chain.engines.poi import PoIEngine, poi_difficulty, priority_offset
from poi_chain.revocation import RevocationList
from poi_chain.testing import (
    block_rlp,
    forge_header,
    forge_poi_block,
    import_all,
    key_from_seed,
    make_swarm,
    reseal,
)

N = 10


@pytest.fixture
def swarm():
    return make_swarm("poi", 5, seed="poi-tests", engine_params={"n": N})


def test_valid_block_is_accepted_and_author_is_recovered(swarm):
    a, x = swarm.chains[0], swarm.chains[4]
    raw = a.mine(10)
    assert raw is not None and a.height == 1
    res = x.import_block(raw, 10)
    assert res.new_canonical == (a.head_hash,) and not res.reorg
    assert x.head_hash == a.head_hash
    header = x.head
    assert recover_address(seal_hash(header), header.extra_data[-SEAL_BYTES:]) == swarm.addresses[0]
    assert header.coinbase == swarm.addresses[0]
    # plain py-evm decodes it
    assert rlp.decode(raw, sedes=LondonBlock).header.hash == a.head_hash


@pytest.mark.security(
    finding="identity",
    attack="wrong difficulty (PoI priority encoding, PoW target, PoA in-turn)",
    engine="poi",
    outcome="rejected: rule `wrong_difficulty`",
)
def test_error_message_names_rule_field_and_hash(swarm):
    x = swarm.chains[4]
    raw = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=swarm.certificates[swarm.addresses[0]],
                          timestamp=10, difficulty=5)
    exc = rejects(x, raw, 10, "wrong_difficulty")
    assert exc.field == "difficulty" and exc.block_hash.startswith("0x")
    assert "wrong_difficulty" in str(exc) and "difficulty" in str(exc) and exc.block_hash in str(exc)


@pytest.mark.security(
    finding="identity",
    attack="bad seal (zeroed, bad recovery id, high-s twin of a valid one)",
    engine="poi",
    outcome="rejected: rule `bad_seal`",
)
def test_bad_seal(swarm):
    x = swarm.chains[4]
    good = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=swarm.certificates[swarm.addresses[0]],
                           timestamp=10)
    block = rlp.decode(good, sedes=LondonBlock)
    extra = block.header.extra_data
    # high-s twin of a valid signature (malleability) is refused
    n = 0xFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFEBAAEDCE6AF48A03BBFD25E8CD0364141
    sig = extra[-SEAL_BYTES:]
    s = int.from_bytes(sig[32:64], "big")
    twin = sig[:32] + (n - s).to_bytes(32, "big") + bytes([sig[64] ^ 1])
    for bad_sig in (twin, b"\x00" * SEAL_BYTES, sig[:64] + b"\x07"):
        bad = block.copy(header=block.header.copy(extra_data=extra[:-SEAL_BYTES] + bad_sig))
        rejects(x, rlp.encode(bad), 10, "bad_seal")
    x.import_block(good, 10)


@pytest.mark.security(
    finding="identity",
    attack="coinbase names another robot than the sealer",
    engine="poi",
    outcome="rejected: rule `wrong_author`",
)
def test_wrong_author_coinbase_not_sealer(swarm):
    x = swarm.chains[4]
    raw = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=swarm.certificates[swarm.addresses[0]],
                          timestamp=10, coinbase=swarm.addresses[1])
    exc = rejects(x, raw, 10, "wrong_author")
    assert exc.field == "coinbase"


@pytest.mark.security(
    finding="identity",
    attack="copied certificate (another robot's, in a block sealed with another key)",
    engine="poi",
    outcome="rejected: rule `wrong_author`",
)
def test_copied_certificate_is_worthless_without_the_key(swarm):
    """Robot B copies robot A's certificate (seen in A's block) into a block it seals."""
    a, x = swarm.chains[0], swarm.chains[4]
    raw_a = a.mine(10)
    cert_a = rlp.decode(raw_a, sedes=LondonBlock).header.extra_data[32:-SEAL_BYTES]
    assert cert_a == swarm.certificates[swarm.addresses[0]]
    # B seals with its own key, claims A as coinbase, carries A's certificate
    raw = forge_poi_block(x, x.head, key=swarm.keys[1], certificate=cert_a, timestamp=10,
                          coinbase=swarm.addresses[0])
    exc = rejects(x, raw, 10, "wrong_author")
    assert exc.field == "extra_data"
    # ... or with its own coinbase
    raw = forge_poi_block(x, x.head, key=swarm.keys[1], certificate=cert_a, timestamp=10)
    rejects(x, raw, 10, "wrong_author")
    # an outsider with no certificate at all, same trick
    outsider = key_from_seed("outsider")
    raw = forge_poi_block(x, x.head, key=outsider, certificate=cert_a, timestamp=10, coinbase=swarm.addresses[0])
    rejects(x, raw, 10, "wrong_author")


@pytest.mark.security(
    finding="identity",
    attack="replayed seal (coinbase and extra data copied onto another header)",
    engine="poi",
    outcome="rejected: rule `wrong_author`",
)
def test_replayed_extra_data_on_another_header_is_rejected(swarm):
    """The thesis hole: copy coinbase + extra data of A's block onto a new header."""
    a, x = swarm.chains[0], swarm.chains[4]
    raw_a = a.mine(10)
    ha = rlp.decode(raw_a, sedes=LondonBlock).header
    # same parent, different timestamp (and matching difficulty): seal no longer matches
    other = forge_header(x, x.head, timestamp=11, difficulty=poi_difficulty(11, 0),
                         coinbase=ha.coinbase, extra_data=ha.extra_data)
    exc = rejects(x, block_rlp(other), 11, "wrong_author")
    assert "sealed by" in exc.detail
    # on top of A's own block (a "next" block by A, forged from A's first block)
    x.import_block(raw_a, 10)
    nxt = forge_header(x, ha, timestamp=30, difficulty=poi_difficulty(30, ha.timestamp),
                       coinbase=ha.coinbase, extra_data=ha.extra_data)
    rejects(x, block_rlp(nxt), 30, "wrong_author")


@pytest.mark.security(
    finding="identity",
    attack="expired certificate",
    engine="poi",
    outcome="rejected: rule `expired_certificate`",
)
def test_expired_certificate(swarm):
    x = swarm.chains[4]
    cert = issue_certificate(swarm.controller_key, swarm.addresses[0], 77, 5, x.chain_id)
    raw = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=cert, timestamp=10)
    rejects(x, raw, 10, "expired_certificate")
    ok = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=cert, timestamp=4)
    x.import_block(ok, 4)


@pytest.mark.security(
    finding="identity",
    attack="certificate signed by another controller, for another chain, or junk",
    engine="poi",
    outcome="rejected: rule `bad_certificate`",
)
def test_certificate_from_another_controller_or_chain(swarm):
    x = swarm.chains[4]
    rogue = key_from_seed("rogue-controller")
    cert = issue_certificate(rogue, swarm.addresses[0], 1, 10**9, x.chain_id)
    rejects(x, forge_poi_block(x, x.head, key=swarm.keys[0], certificate=cert, timestamp=10), 10, "bad_certificate")
    cert = issue_certificate(swarm.controller_key, swarm.addresses[0], 1, 10**9, x.chain_id + 1)
    rejects(x, forge_poi_block(x, x.head, key=swarm.keys[0], certificate=cert, timestamp=10), 10, "bad_certificate")
    junk = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=b"\x01\x02", timestamp=10)
    rejects(x, junk, 10, "bad_certificate")


@pytest.mark.security(
    finding="identity",
    attack="block without a certificate",
    engine="poi",
    outcome="rejected: rule `no_certificate` (`bad_extra_data` without room for one)",
)
def test_no_certificate(swarm):
    x = swarm.chains[4]
    header = forge_header(x, x.head, timestamp=10, difficulty=poi_difficulty(10, 0),
                          coinbase=swarm.addresses[0], extra_data=b"\x00" * 32 + b"\x00" * SEAL_BYTES)
    rejects(x, block_rlp(reseal(header, swarm.keys[0])), 10, "no_certificate")
    header = forge_header(x, x.head, timestamp=10, difficulty=poi_difficulty(10, 0),
                          coinbase=swarm.addresses[0], extra_data=b"\x00" * 40)
    rejects(x, block_rlp(header), 10, "bad_extra_data")


@pytest.mark.security(
    finding="identity",
    attack="revoked robot keeps sealing",
    engine="poi",
    outcome="rejected: rule `revoked_certificate`; the revoked robot stops sealing",
)
def test_revoked_certificate(swarm):
    a, b, x = swarm.chains[0], swarm.chains[1], swarm.chains[4]
    raw = a.mine(10)
    rl = RevocationList().revoke(swarm.addresses[0]).to_bytes(swarm.controller_key, x.chain_id)
    assert x.apply_revocation_list(rl) is True
    assert x.apply_revocation_list(rl) is False  # not newer
    rejects(x, raw, 10, "revoked_certificate")
    # the revoked robot stops sealing once it has the list; others continue
    a2 = make_swarm("poi", 5, seed="poi-tests", engine_params={"n": N}).chains[0]
    a2.apply_revocation_list(rl)
    assert a2.mine(10) is None
    x.import_block(b.mine(10), 10)
    # revoking only another serial does not hit A's certificate (serial 1)
    rl2 = RevocationList(version=5).revoke(swarm.addresses[2], serial=99).to_bytes(swarm.controller_key, x.chain_id)
    y = swarm.chains[3]
    y.apply_revocation_list(rl2)
    y.import_block(raw, 10)


@pytest.mark.security(
    finding="identity",
    attack="block stamped beyond the allowed clock drift",
    engine="poi",
    outcome="deferred: rule `future_timestamp`",
)
def test_future_block(swarm):
    x = swarm.chains[4]
    raw = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=swarm.certificates[swarm.addresses[0]],
                          timestamp=12)
    rejects(x, raw, 10, "future_timestamp")   # 12 > 10 + drift 1
    x.import_block(raw, 11)                   # within the allowed drift later on


def _slot(x, miner, o):
    """Eq. 6.2 gap validators enforce: ceil(4/5 * o + 1/5 * r), r = 1 + H(seed, miner, parent) mod n."""
    r = x.engine.noise(miner, x.head.hash)
    assert 1 <= r <= N
    return max(1, math.ceil(Fraction(4, 5) * o + Fraction(1, 5) * r))


@pytest.mark.security(
    finding="identity",
    attack="sealing before the engine's time slot (PoI priority slot, PoA period)",
    engine="poi",
    outcome="rejected: rule `timestamp_too_early`",
)
def test_timestamp_priority_lower_bound(swarm):
    x = swarm.chains[4]
    cert = swarm.certificates[swarm.addresses[0]]
    b1 = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=cert, timestamp=10)
    x.import_block(b1, 10)
    # A sealed the parent: o = n/1 = 10, bound = ceil(4/5 * 10 + 1/5 * r) in 9..10 s
    lower = 10 + _slot(x, swarm.addresses[0], 10)
    assert 19 <= lower <= 20
    early = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=cert, timestamp=lower - 1)
    exc = rejects(x, early, lower - 1, "timestamp_too_early")
    assert "o=10" in exc.detail
    ok = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=cert, timestamp=lower)
    x.import_block(ok, lower)
    # somebody else (o = 0) may follow after ceil(r / 5) <= 2 s
    ts = lower + _slot(x, swarm.addresses[1], 0)
    other = forge_poi_block(x, x.head, key=swarm.keys[1], certificate=swarm.certificates[swarm.addresses[1]],
                            timestamp=ts)
    x.import_block(other, ts)


def test_offset_counts_every_recent_block_not_only_the_parent():
    """Thesis Go code used integer 1/i: only i=1 counted.  Exact: n/1 + n/3 for i = 1, 3."""
    me, other = b"\x01" * 20, b"\x02" * 20
    assert priority_offset(me, [me, other, me], 10) == Fraction(10) + Fraction(10, 3)
    assert priority_offset(me, [other, me], 10) == Fraction(5)       # thesis code: 0
    assert priority_offset(me, [other] * 5, 10) == 0
    assert priority_offset(me, [me] * 20, 4) == Fraction(4) * (1 + Fraction(1, 2) + Fraction(1, 3) + Fraction(1, 4))
    eng = PoIEngine(n=10)
    assert eng.min_gap(Fraction(5)) == 4            # ceil(0.8 * 5)
    assert eng.min_gap(Fraction(0)) == 1            # min_gap_s


@pytest.mark.security(
    finding="identity",
    attack="sealing before the engine's time slot (PoI priority slot, PoA period)",
    engine="poi",
    outcome="rejected: rule `timestamp_too_early`",
)
def test_grandparent_sealer_is_slowed_down(swarm):
    x = swarm.chains[4]
    certs = swarm.certificates
    k, a = swarm.keys, swarm.addresses
    x.import_block(forge_poi_block(x, x.head, key=k[0], certificate=certs[a[0]], timestamp=10), 10)
    t1 = 10 + _slot(x, a[1], 0)
    x.import_block(forge_poi_block(x, x.head, key=k[1], certificate=certs[a[1]], timestamp=t1), t1)
    # A sealed block -2: o = 10/2 = 5, bound ceil(4 + r/5) = 5..6 s after the parent
    # (thesis code: o = 0 -> 1 s)
    lower = t1 + _slot(x, a[0], 5)
    assert t1 + 5 <= lower <= t1 + 6
    rejects(x, forge_poi_block(x, x.head, key=k[0], certificate=certs[a[0]], timestamp=lower - 1), lower - 1,
            "timestamp_too_early")
    x.import_block(forge_poi_block(x, x.head, key=k[0], certificate=certs[a[0]], timestamp=lower), lower)


@pytest.mark.security(
    finding="identity",
    attack="sealing more often than the signer limit allows",
    engine="poi",
    outcome="rejected: rule `signer_limit`",
)
def test_signer_limit(swarm):
    x = swarm.chains[4]
    k, a, certs = swarm.keys, swarm.addresses, swarm.certificates
    ts = 0
    for i in (1, 2, 3, 0, 1):  # B C D A B
        ts += 10
        x.import_block(forge_poi_block(x, x.head, key=k[i], certificate=certs[a[i]], timestamp=ts), ts)
    # 4 active signers -> A may seal one of every 3 blocks; A sealed block -2
    ts += 10
    exc = rejects(x, forge_poi_block(x, x.head, key=k[0], certificate=certs[a[0]], timestamp=ts), ts, "signer_limit")
    assert "4 active signers" in exc.detail
    # C (block -4) may
    x.import_block(forge_poi_block(x, x.head, key=k[2], certificate=certs[a[2]], timestamp=ts), ts)


def test_signer_limit_forgets_silent_signers(swarm):
    """Only signers active within active_window_s count, so a partition of one stays live."""
    x = swarm.chains[4]
    k, a, certs = swarm.keys, swarm.addresses, swarm.certificates
    ts = 0
    for i in (1, 2, 3, 0):
        ts += 10
        x.import_block(forge_poi_block(x, x.head, key=k[i], certificate=certs[a[i]], timestamp=ts), ts)
    # A alone, 100 s later: nobody else active in the last 60 s -> allowed
    ts += 100
    x.import_block(forge_poi_block(x, x.head, key=k[0], certificate=certs[a[0]], timestamp=ts), ts)


def test_miner_waits_for_its_priority_slot(swarm):
    a = swarm.chains[0]
    assert a.mine(10) is not None
    # right after sealing, A is not allowed to seal again until its offset passed
    t = 11
    while a.mine(t) is None:
        t += 1
        assert t < 100
    assert t - 10 >= 8  # ceil(0.8 * 10)
    assert a.engine.earliest_time(a.get_header(a.head.parent_hash), a.view) is not None


@pytest.mark.security(
    finding="identity",
    attack="wrong difficulty (PoI priority encoding, PoW target, PoA in-turn)",
    engine="poi",
    outcome="rejected: rule `wrong_difficulty`",
)
def test_wrong_difficulty(swarm):
    x = swarm.chains[4]
    raw = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=swarm.certificates[swarm.addresses[0]],
                          timestamp=10, difficulty=poi_difficulty(11, 0))
    rejects(x, raw, 10, "wrong_difficulty")


def test_earliest_timestamp_wins_equal_height(swarm):
    a, b, x = swarm.chains[0], swarm.chains[1], swarm.chains[4]
    raw_b = b.mine(12)
    raw_a = a.mine(10)
    x.import_block(raw_b, 12)
    res = x.import_block(raw_a, 12)
    assert x.head_hash == a.head_hash and res.reorg
    assert import_all(swarm.chains[3], [raw_a, raw_b], 12) == 2
    assert swarm.chains[3].head_hash == a.head_hash

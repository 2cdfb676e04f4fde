"""The rules a PoI validator computes for a received block, at their exact values and bounds
(worked out from the formulas of the engine's docstrings, thesis Eq. 6.1/6.2): what a mutation
of the engines' verify paths got past the chain tests, which check accept / refuse."""
from fractions import Fraction
from math import ceil, floor
from types import SimpleNamespace

import pytest
import rlp
from eth.vm.forks.london.blocks import LondonBlock

from chain_assertions import rejects
from poi_chain.crypto import address_of, det_int
from poi_chain.engines.poi import PRIORITY_BASE, PoIEngine, poi_difficulty, thesis_code_offset
from poi_chain.errors import BadCertificate, ExpiredCertificate
from poi_chain.revocation import RevocationList
from poi_chain.testing import forge_poi_block, make_swarm

ME, OTHER, THIRD, FOURTH = (bytes([i]) * 20 for i in (1, 2, 3, 4))
PARENTS = [bytes([i]) * 32 for i in range(40)]


def test_the_priority_difficulty_is_the_base_less_the_gap_and_at_least_one():
    assert poi_difficulty(1_000, 990) == PRIORITY_BASE - 10
    assert poi_difficulty(1_001, 1_000) == PRIORITY_BASE - 1
    assert poi_difficulty(1_000 + PRIORITY_BASE - 1, 1_000) == 1
    assert poi_difficulty(1_000 + PRIORITY_BASE, 1_000) == 1
    assert poi_difficulty(1_000 + PRIORITY_BASE + 50, 1_000) == 1


def test_the_noise_is_one_plus_the_seeded_draw_modulo_n():
    e = PoIEngine(n=7, noise_seed=b"swarm")
    seen = set()
    for parent in PARENTS:
        r = e.noise(ME, parent)
        assert r == 1 + det_int(b"poi-noise", b"swarm", ME, parent) % 7
        seen.add(r)
    assert seen == set(range(1, 8))


@pytest.mark.parametrize("rule, slot", [
    ("exact", lambda o, r: ceil(Fraction(4, 5) * o + Fraction(1, 5) * r)),              # r in 1..n
    ("thesis_code", lambda o, r: floor(Fraction(4, 5) * o + Fraction(1, 5) * (r - 1))),  # r in 0..n-1
])
def test_the_slot_of_each_rule_for_every_noise(rule, slot):
    e = PoIEngine(n=10, offset_rule=rule)
    for o in (Fraction(0), Fraction(10), Fraction(15), Fraction(25, 3)):
        for parent in PARENTS:
            r = e.noise(ME, parent)
            assert e.target_gap(ME, o, parent) == max(1, slot(o, r)), (o, r)


def _recent(*pairs):
    return [SimpleNamespace(coinbase=c, timestamp=t) for c, t in pairs]


def test_a_signer_is_active_only_if_it_sealed_within_the_window():
    e = PoIEngine(active_window_s=60)
    # at t = 100, blocks stamped 40 are exactly one window old: their sealers are not active,
    # so ME and OTHER are the only active signers and ME may seal after the grandparent
    recent = _recent((OTHER, 95), (ME, 94), (THIRD, 40), (FOURTH, 40))
    assert e.signer_limit_violation(ME, 100, recent) is None
    # one second younger, they count: 4 active signers, ME must wait 2 blocks
    recent = _recent((OTHER, 95), (ME, 94), (THIRD, 41), (FOURTH, 41))
    assert e.signer_limit_violation(ME, 100, recent) == (
        f"0x{ME.hex()} sealed block -2; with 4 active signers it may seal one of every 3 consecutive blocks")
    assert PoIEngine(active_window_s=60, signer_limit=False).signer_limit_violation(ME, 100, recent) is None


def test_the_code_rule_counts_the_parent_even_when_it_is_the_only_recent_block():
    assert thesis_code_offset(ME, [ME], 10) == 10
    assert thesis_code_offset(ME, [OTHER], 10) == 0


# ---------------------------------------------------------------- a PoI block's identity
@pytest.fixture
def swarm():
    return make_swarm("poi", 5, seed="poi-tests", engine_params={"n": 10})


def _hash_of(raw):
    return "0x" + rlp.decode(raw, sedes=LondonBlock).header.hash.hex()


def test_identity_refusals_name_the_robots_and_the_block(swarm):
    x, me, other = swarm.chains[4], swarm.addresses[0], swarm.addresses[1]
    raw = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=swarm.certificates[me], timestamp=10,
                          coinbase=other)
    exc = rejects(x, raw, 10, "wrong_author")
    assert (exc.detail, exc.block_hash) == (f"coinbase 0x{other.hex()} is not the sealer 0x{me.hex()}",
                                            _hash_of(raw))
    raw = forge_poi_block(x, x.head, key=swarm.keys[1], certificate=swarm.certificates[me], timestamp=10)
    exc = rejects(x, raw, 10, "wrong_author")
    assert (exc.detail, exc.block_hash) == (
        f"block sealed by 0x{other.hex()} but certificate is for 0x{me.hex()}", _hash_of(raw))


def test_a_revoked_certificate_is_refused_naming_serial_list_and_time(swarm):
    a, x, me = swarm.chains[0], swarm.chains[4], swarm.addresses[0]
    raw = a.mine(10)
    rl = RevocationList(version=3).revoke(me, effective_s=7)   # revoking makes the next version
    assert rl.version == 4
    x.apply_revocation_list(rl.to_bytes(swarm.controller_key, x.chain_id))
    exc = rejects(x, raw, 10, "revoked_certificate")
    assert (exc.detail, exc.block_hash) == (
        f"certificate serial 1 of 0x{me.hex()} is revoked from 7 s (list v4); block stamped 10", _hash_of(raw))


def test_a_genesis_without_controller_refuses_every_poi_block(swarm):
    x, me = swarm.chains[4], swarm.addresses[0]
    raw = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=swarm.certificates[me], timestamp=10)
    header = rlp.decode(raw, sedes=LondonBlock).header
    view = SimpleNamespace(controller=None, chain_id=x.chain_id, revocations=None)
    with pytest.raises(BadCertificate) as info:
        PoIEngine().check_header_standalone(header, view, 10)
    assert (info.value.detail, info.value.block_hash) == ("genesis names no PoI controller", _hash_of(raw))


class TokenExpired(Exception):
    """A verifier's own expiry error: recognised by its name, not by its class."""


class TokenBroken(Exception):
    pass


@pytest.mark.parametrize("error, refusal", [(TokenExpired, ExpiredCertificate), (TokenBroken, BadCertificate)])
def test_a_verifiers_error_is_an_expiry_when_its_name_says_so(swarm, error, refusal):
    x, me = swarm.chains[4], swarm.addresses[0]
    raw = forge_poi_block(x, x.head, key=swarm.keys[0], certificate=swarm.certificates[me], timestamp=10)
    header = rlp.decode(raw, sedes=LondonBlock).header

    def verifier(cert, controller, chain_id, at_s):
        raise error(f"at {at_s}")

    view = SimpleNamespace(controller=address_of(swarm.controller_key), chain_id=x.chain_id, revocations=None)
    with pytest.raises(refusal) as info:
        PoIEngine(cert_verifier=verifier).check_header_standalone(header, view, 10)
    assert type(info.value) is refusal
    assert (info.value.detail, info.value.block_hash) == (f"{error.__name__}: at 10", _hash_of(raw))

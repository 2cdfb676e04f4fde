"""strobel.vy with a controller (Proof of Identity chains): only a key holding the controller's
certificate for its own address registers, so one certified robot is one voter (issue 10, Sybil)."""
import eth_abi
import pytest
from eth_keys import keys
from eth_utils import keccak

from contract_chain_fixture import CHAIN_ID, ContractChain
from poi_chain.certificate import issue_certificate
from poi_chain.contract import constants as C

CONTROLLER = keys.PrivateKey(keccak(b"certified-contract-controller"))
CONTROLLER_ADDRESS = CONTROLLER.public_key.to_canonical_address()
GENESIS_TS = 1_700_000_000


def cert_for(ch, i, *, serial=1, expiry=GENESIS_TS + 10**6, chain_id=CHAIN_ID, key=CONTROLLER):
    return issue_certificate(key, ch.addresses[i], serial, expiry, chain_id)


def code_of(ch, mined):
    return [ch.contract.decode_code(o) for o in mined.outputs()]


def certified_chain(n=4, **kw):
    return ContractChain("strobel", n_robots=n, controller=CONTROLLER_ADDRESS, **kw)


def test_the_constructor_sets_the_controller_and_the_plain_code_leaves_it_empty():
    ch = certified_chain()
    assert ch.contract.decode_controller(ch.view(ch.contract.controller_calldata())) == CONTROLLER_ADDRESS
    open_chain = ContractChain("strobel", n_robots=2)
    assert open_chain.contract.decode_controller(open_chain.view(open_chain.contract.controller_calldata())) is None


def test_a_robot_registers_with_its_own_certificate_and_not_without_one():
    ch = certified_chain()
    m = ch.mine([ch.tx(0, "register", C.WHITE), ch.tx(1, "register_certified", C.BLACK, cert_for(ch, 1))])
    assert code_of(ch, m) == [C.REJECT_NOT_CERTIFIED, C.OK]
    assert ch.assignment(0).opinion == C.NO_COLOUR
    assert ch.assignment(1).opinion == C.BLACK
    assert ch.contract.decode_one("robot_count", ch.view(ch.contract.calldata("robot_count"))) == 1
    ev = ch.contract.decode_logs(m.receipts[0].logs)
    assert ev[0].name == "OpinionAssigned" and ev[0].args["code"] == C.REJECT_NOT_CERTIFIED
    # the refused robot's votes are not counted: it has no assignment
    a = ch.assignment(1)
    m = ch.mine([ch.tx(0, "vote", C.WHITE, 9000, a.stable_block, a.stable_hash)])
    assert code_of(ch, m) == [C.REJECT_NO_OPINION]
    assert ch.counts() == (0, 0)


@pytest.mark.parametrize("case", ["another robot's certificate", "another controller", "another chain",
                                  "expired", "expires at the block's timestamp"])
def test_a_certificate_that_is_not_the_senders_on_this_chain_is_refused(case):
    ch = certified_chain()
    cert = {
        "another robot's certificate": lambda: cert_for(ch, 1),
        "another controller": lambda: cert_for(ch, 0, key=keys.PrivateKey(keccak(b"rogue controller"))),
        "another chain": lambda: cert_for(ch, 0, chain_id=CHAIN_ID + 1),
        "expired": lambda: cert_for(ch, 0, expiry=GENESIS_TS),
        "expires at the block's timestamp": lambda: cert_for(ch, 0, expiry=GENESIS_TS + 1),
    }[case]()
    m = ch.mine([ch.tx(0, "register_certified", C.WHITE, cert)])
    assert m.block.header.timestamp == GENESIS_TS + 1
    assert code_of(ch, m) == [C.REJECT_NOT_CERTIFIED]
    assert ch.assignment(0).opinion == C.NO_COLOUR


def test_a_recovery_id_outside_0_and_1_is_refused():
    ch = certified_chain()
    good = ch.contract.register_certified_calldata(C.WHITE, cert_for(ch, 0))
    # the same call with v = 27 (ecrecover's own convention): the contract adds 27 itself
    selector, args = good[:4], eth_abi.decode(["uint8", "uint64", "uint64", "uint8", "bytes32", "bytes32"], good[4:])
    bad = selector + eth_abi.encode(["uint8", "uint64", "uint64", "uint8", "bytes32", "bytes32"],
                                    [args[0], args[1], args[2], args[3] + 27, args[4], args[5]])
    addr = ch.addresses[0]
    raw = ch.contract.signed_tx(bad, nonce=0, chain_id=CHAIN_ID, private_key=ch.keys[0].to_bytes(), gas=250_000,
                                max_fee_per_gas=50 * 10**9, max_priority_fee_per_gas=0)
    ch.nonces[addr] = 1
    m = ch.mine([raw, ch.tx(0, "register_certified", C.WHITE, cert_for(ch, 0))])
    assert code_of(ch, m) == [C.REJECT_NOT_CERTIFIED, C.OK]


@pytest.mark.parametrize("serial,expiry", [
    (1, 100), (127, 127), (128, 128), (255, 256), (2**16, 2**24 - 1), (2**64 - 1, 2**64 - 1)])
def test_the_contract_rebuilds_the_certificate_digest_for_every_integer_length(serial, expiry):
    """Both RLP list forms (payload <= 55 bytes and longer) and every integer width: the
    contract's encoding of the signed fields equals poi_chain.certificate's."""
    ch = certified_chain(genesis_timestamp=0)
    m = ch.mine([ch.tx(0, "register_certified", C.BLACK, cert_for(ch, 0, serial=serial, expiry=expiry))])
    assert code_of(ch, m) == [C.OK]
    assert ch.assignment(0).opinion == C.BLACK


def test_register_certified_on_an_open_contract_is_refused_and_register_still_works():
    ch = ContractChain("strobel", n_robots=2)
    m = ch.mine([ch.tx(0, "register_certified", C.WHITE, cert_for(ch, 0)), ch.tx(1, "register", C.BLACK)])
    assert code_of(ch, m) == [C.REJECT_NOT_CERTIFIED, C.OK]


def test_a_certified_robot_registers_once():
    ch = certified_chain()
    cert = cert_for(ch, 2)
    m = ch.mine([ch.tx(2, "register_certified", C.WHITE, cert), ch.tx(2, "register_certified", C.BLACK, cert)])
    assert code_of(ch, m) == [C.OK, C.REJECT_ALREADY_REGISTERED]
    assert ch.assignment(2).opinion == C.WHITE

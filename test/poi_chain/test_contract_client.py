"""DecisionContract: call data (cross-checked with web3), signed transactions, genesis helpers."""
import pytest
from eth.vm.forks.london import LondonVM
from eth_keys import keys
from eth_utils import to_checksum_address

from poi_chain.contract import (
    DECISION_CONTRACT_ADDRESS,
    DecisionContract,
    constants as C,
    genesis_account,
    genesis_state,
    load_artifact,
)

KEY = keys.PrivateKey(b"\x07" * 32)
STABLE_HASH = bytes(range(32))


@pytest.fixture(scope="module")
def strobel():
    return DecisionContract(load_artifact("strobel"))


@pytest.fixture(scope="module")
def native():
    return DecisionContract("native")


def test_fixed_address():
    assert DECISION_CONTRACT_ADDRESS == to_checksum_address("0x" + "00" * 17 + "0d3c15")
    assert C.DECISION_CONTRACT_ADDRESS_BYTES == bytes.fromhex("00" * 17 + "0d3c15")


def test_calldata_matches_web3(strobel, native):
    from web3 import Web3
    w3 = Web3()
    ws = w3.eth.contract(abi=strobel.artifact.abi)
    wn = w3.eth.contract(abi=native.artifact.abi)
    robot = to_checksum_address(KEY.public_key.to_canonical_address())
    cases = [
        (strobel, ws, "vote", [C.BLACK, 8123, 77, STABLE_HASH]),
        (strobel, ws, "register", [C.WHITE]),
        (strobel, ws, "apply_rule", [C.RULE_DC, 7321]),
        (strobel, ws, "ask", [C.RULE_DMMD, 10_000]),
        (strobel, ws, "ask_for", [robot, C.RULE_DC, 1]),
        (strobel, ws, "robot_info", [robot]),
        (strobel, ws, "assignment", [robot]),
        (native, wn, "publish", [C.WHITE, 10_000]),
        (native, wn, "ask_for", [robot, C.RULE_DMVD]),
        (native, wn, "counts", []),
    ]
    for ours, theirs, fn, args in cases:
        assert "0x" + ours.calldata(fn, *args).hex() == theirs.encode_abi(fn, args=args), fn
    assert strobel.vote_calldata(C.BLACK, 8123, 77, "0x" + STABLE_HASH.hex()) == \
        strobel.calldata("vote", C.BLACK, 8123, 77, STABLE_HASH)
    assert strobel.ask_calldata(3, 42) == strobel.calldata("ask", 3, 42)
    assert strobel.ask_for_calldata(robot, 2, 42) == strobel.calldata("ask_for", robot, 2, 42)
    assert strobel.apply_rule_calldata(2, 42) == strobel.calldata("apply_rule", 2, 42)
    assert native.ask_calldata(3) == native.calldata("ask", 3)


def test_mode_specific_functions(strobel, native):
    with pytest.raises(AttributeError):
        native.vote_calldata(1, 1, 1, STABLE_HASH)
    with pytest.raises(AttributeError):
        strobel.publish_calldata(1, 1)
    with pytest.raises(TypeError):
        strobel.calldata("ask")
    # strobel's rules need the caller's current quality, native's read the published one
    with pytest.raises(TypeError, match="quality"):
        strobel.ask_calldata(C.RULE_DC)
    with pytest.raises(TypeError, match="quality"):
        strobel.ask_for_calldata(STABLE_HASH[:20], C.RULE_DC)
    with pytest.raises(TypeError, match="quality"):
        native.ask_calldata(C.RULE_DC, 5000)
    common = {"ask", "ask_for", "robot_info", "counts", "opinion_of", "is_byzantine", "vote_count", "last_code"}
    assert common <= set(strobel.functions) and common <= set(native.functions)


@pytest.mark.parametrize("fees", [dict(gas_price=7 * 10**9),
                                  dict(max_fee_per_gas=9 * 10**9, max_priority_fee_per_gas=10**9)])
def test_signed_vote_tx_decodes_in_py_evm(strobel, fees):
    raw = strobel.vote_tx(C.WHITE, 5000, 12, STABLE_HASH, nonce=3, chain_id=4242,
                          private_key=KEY.to_bytes(), gas=123_456, **fees)
    tx = LondonVM.get_transaction_builder().decode(raw)
    assert tx.sender == KEY.public_key.to_canonical_address()
    assert tx.to == C.DECISION_CONTRACT_ADDRESS_BYTES
    assert tx.nonce == 3 and tx.gas == 123_456 and tx.chain_id == 4242 and tx.value == 0
    assert tx.data == strobel.vote_calldata(C.WHITE, 5000, 12, STABLE_HASH)
    if "gas_price" in fees:
        assert tx.gas_price == fees["gas_price"]
    else:
        assert tx.max_fee_per_gas == fees["max_fee_per_gas"]
        assert tx.max_priority_fee_per_gas == fees["max_priority_fee_per_gas"]
    with pytest.raises(ValueError):
        strobel.vote_tx(C.WHITE, 5000, 12, STABLE_HASH, nonce=3, chain_id=4242, private_key=KEY.to_bytes())


def test_deploy_tx_is_creation(native):
    raw = native.deploy_tx(nonce=0, chain_id=1, private_key=KEY.to_bytes(), gas_price=10**9)
    tx = LondonVM.get_transaction_builder().decode(raw)
    assert tx.to == b"" and tx.data == native.artifact.bytecode


def test_decoders(strobel, native):
    import eth_abi
    assert strobel.decode_ask(eth_abi.encode(["uint8"], [2])) == 2
    info = strobel.decode_robot_info(eth_abi.encode(["uint8", "uint256", "bool", "uint256", "uint8"],
                                                    [1, 9000, True, 4, 11]))
    assert info == (1, 9000, True, 4, 11) and info.is_byzantine
    a = strobel.decode_assignment(eth_abi.encode(["uint8", "uint256", "bytes32"], [2, 40, STABLE_HASH]))
    assert a.opinion == 2 and a.stable_block == 40 and a.stable_hash == STABLE_HASH
    assert native.decode_counts(eth_abi.encode(["uint256", "uint256"], [3, 4])) == (3, 4)
    assert strobel.decode_log([123], b"") is None


def test_genesis_helpers():
    art = load_artifact("strobel")
    addr, code, storage = genesis_account(art)
    assert addr == C.DECISION_CONTRACT_ADDRESS_BYTES and code == art.runtime_bytecode and storage == {}
    st = genesis_state("native")
    assert st == {addr: {"balance": 0, "nonce": 1, "code": load_artifact("native").runtime_bytecode, "storage": {}}}


def test_quality_fixed_point():
    assert C.quality_to_fixed(0.73456) == 7346
    assert C.quality_to_fixed(1.7) == C.QUALITY_SCALE and C.quality_to_fixed(-1) == 0
    assert C.fixed_to_quality(2500) == 0.25

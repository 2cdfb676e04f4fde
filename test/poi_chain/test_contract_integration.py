"""The decision contract on the project's own RobotChain (genesis placement, add_transaction,
mine, view_call, receipt_of)."""

from poi_chain import genesis, testing
from poi_chain.contract import DecisionContract, constants as C, load_artifact


def test_address_agrees_with_genesis_default():
    assert C.DECISION_CONTRACT_ADDRESS_BYTES == genesis.DECISION_CONTRACT_ADDRESS


def _one_robot_swarm(mode):
    art = load_artifact(mode)
    # one PoA signer may seal every block; the contract's runtime code sits in genesis
    sw = testing.make_swarm("poa", 1, contract_code=art.runtime_bytecode)
    return sw, sw.chains[0], DecisionContract(art, address=genesis.DECISION_CONTRACT_ADDRESS)


class _Robot:
    def __init__(self, sw, ch, dc):
        self.sw, self.ch, self.dc, self.nonce, self.t = sw, ch, dc, 0, 0
        self.addr = sw.addresses[0]
        self.chain_id = sw.genesis.chain_id

    def send(self, kind, *args):
        raw = getattr(self.dc, f"{kind}_tx")(*args, nonce=self.nonce, chain_id=self.chain_id,
                                             private_key=self.sw.keys[0].to_bytes(), max_fee_per_gas=100 * 10**9)
        self.nonce += 1
        return self.ch.add_transaction(raw)

    def block(self):
        self.t += 5
        assert self.ch.mine(self.t) is not None

    def view(self, data, sender=None):
        return self.ch.view_call(genesis.DECISION_CONTRACT_ADDRESS, data, **({"sender": sender} if sender else {}))


def test_strobel_on_robot_chain():
    r = _Robot(*_one_robot_swarm("strobel"))
    for _ in range(8):
        r.block()
    r.send("register", C.BLACK)
    r.block()
    a = r.dc.decode_assignment(r.view(r.dc.assignment_calldata(r.addr)))
    assert a.opinion == C.BLACK and a.stable_hash == r.ch.canonical_hash(a.stable_block)
    tx = r.send("vote", C.BLACK, 9000, a.stable_block, a.stable_hash)
    r.block()
    ev = r.dc.decode_logs(r.ch.receipt_of(tx).logs)
    assert ev[0].name == "VoteCast" and ev[0].args["code"] == C.OK
    info = r.dc.decode_robot_info(r.view(r.dc.robot_info_calldata(r.addr)))
    assert info.vote_count == 1 and info.quality == 9000 and not info.is_byzantine
    # ask needs the caller as sender; ask_for works with view_call's default sender
    assert r.dc.decode_ask(r.view(r.dc.ask_calldata(C.RULE_DMMD, 9000), sender=r.addr)) == C.BLACK
    assert r.dc.decode_ask_for(r.view(r.dc.ask_for_calldata(r.addr, C.RULE_DMVD, 9000))) == C.BLACK
    assert r.dc.decode_ask(r.view(r.dc.ask_calldata(C.RULE_DMMD, 9000))) == C.NO_COLOUR   # zero address: unregistered


def test_native_on_robot_chain():
    r = _Robot(*_one_robot_swarm("native"))
    r.send("publish", C.WHITE, 4200)
    r.block()
    assert r.dc.decode_counts(r.view(r.dc.counts_calldata())) == (1, 0)
    assert r.dc.decode_ask_for(r.view(r.dc.ask_for_calldata(r.addr, C.RULE_DMMD))) == C.WHITE

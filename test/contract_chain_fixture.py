"""A minimal real py-evm chain for the decision-contract tests.

LondonVM with NoProofConsensus on an AtomicDB; genesis holds the decision contract's
runtime code at DECISION_CONTRACT_ADDRESS and funded test accounts; blocks are built by
hand with deterministic timestamps (so block hashes, hence the contracts' pseudo-random
draws, are identical between runs); transactions are signed with eth-account by
DecisionContract.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

from eth import constants as ec
from eth.chains.base import Chain
from eth.consensus.noproof import NoProofConsensus
from eth.db.atomic import AtomicDB
from eth.vm.forks.london import LondonVM
from eth.vm.spoof import SpoofTransaction
from eth_keys import keys
from eth_utils import keccak

from poi_chain.contract import DecisionContract, genesis_state, load_artifact
from poi_chain.contract.client import certified_runtime
from poi_chain.genesis import DECISION_CONTRACT_ADDRESS

CHAIN_ID = 4242
VM = LondonVM.configure(consensus_class=NoProofConsensus)
TestChainClass = Chain.configure(__name__="ContractTestChain", vm_configuration=((0, VM),), chain_id=CHAIN_ID)
GAS_LIMIT = 30_000_000
MAX_FEE = 50 * 10**9


def robot_key(i: int) -> keys.PrivateKey:
    return keys.PrivateKey(keccak(b"contract-test-robot-%d" % i))


@dataclass
class Mined:
    block: object
    receipts: List[object]
    computations: List[object]
    gas_used: List[int]          # per transaction

    def outputs(self) -> List[bytes]:
        return [c.output for c in self.computations]


class ContractChain:
    def __init__(self, mode: str, n_robots: int = 8, deploy_in_genesis: bool = True,
                 genesis_timestamp: int = 1_700_000_000, block_period: int = 1,
                 controller: Optional[bytes] = None):
        self.mode = mode
        self.artifact = load_artifact(mode)
        self.contract = DecisionContract(self.artifact)
        self.keys = [robot_key(i) for i in range(n_robots)]
        self.addresses = [k.public_key.to_canonical_address() for k in self.keys]
        self.nonces: Dict[bytes, int] = {a: 0 for a in self.addresses}
        self.block_period = block_period
        state = {a: {"balance": 10**24, "nonce": 0, "code": b"", "storage": {}} for a in self.addresses}
        if deploy_in_genesis:
            state.update(genesis_state(self.artifact))
        if controller is not None:  # strobel with its constructor run: voters need certificates
            assert mode == "strobel", "only strobel admits voters by certificate"
            state[DECISION_CONTRACT_ADDRESS]["code"] = certified_runtime(controller)
        params = {
            "coinbase": ec.ZERO_ADDRESS, "difficulty": 1, "gas_limit": GAS_LIMIT,
            "timestamp": genesis_timestamp, "extra_data": b"", "nonce": b"\x00" * 8,
        }
        self.chain = TestChainClass.from_genesis(AtomicDB(), params, state)

    # ---------------------------------------------------------------- blocks
    @property
    def head(self):
        return self.chain.get_canonical_head()

    def tx(self, i: int, kind: str, *args, gas: Optional[int] = None) -> bytes:
        """Signed raw tx of robot i calling ``<kind>_tx`` (register, apply_rule, vote, publish, deploy)."""
        addr = self.addresses[i]
        kw = dict(nonce=self.nonces[addr], chain_id=CHAIN_ID, private_key=self.keys[i].to_bytes(),
                  max_fee_per_gas=MAX_FEE, max_priority_fee_per_gas=0)
        if gas is not None:
            kw["gas"] = gas
        raw = getattr(self.contract, f"{kind}_tx")(*args, **kw)
        self.nonces[addr] += 1
        return raw

    def mine(self, raw_txs: Sequence[bytes] = (), timestamp_offset: int = 0) -> Mined:
        parent = self.head
        header = VM.create_header_from_parent(
            parent, timestamp=parent.timestamp + self.block_period + timestamp_offset,
            gas_limit=parent.gas_limit, coinbase=ec.ZERO_ADDRESS)
        vm = self.chain.get_vm(header)
        builder = vm.get_transaction_builder()
        txs = [builder.decode(r) for r in raw_txs]
        new_header, receipts, comps = vm.apply_all_transactions(txs, header)
        block = vm.set_block_transactions_and_withdrawals(vm.get_block(), new_header, txs, receipts)
        block = vm.mine_block(block).block
        self.chain.persist_block(block)
        prev, gas = 0, []
        for r in receipts:
            gas.append(r.gas_used - prev)
            prev = r.gas_used
        return Mined(block, list(receipts), list(comps), gas)

    def mine_empty(self, k: int) -> None:
        for _ in range(k):
            self.mine()

    def mine_until(self, number: int) -> None:
        while self.head.block_number < number:
            self.mine()

    def block_hash(self, number: int) -> bytes:
        return self.chain.get_canonical_block_header_by_number(number).hash

    # ---------------------------------------------------------------- views
    def view(self, data: bytes, sender: Optional[bytes] = None, to: Optional[bytes] = None) -> bytes:
        """eth_call on top of the head (executes as block head+1, like RobotChain.view_call)."""
        sender = sender or self.addresses[0]
        head = self.head
        vm = self.chain.get_vm(head)
        state = vm.state
        unsigned = vm.create_unsigned_transaction(
            nonce=state.get_nonce(sender), gas_price=0, gas=10_000_000,
            to=to or self.contract.address_bytes, value=0, data=data)
        return self.chain.get_transaction_result(SpoofTransaction(unsigned, from_=sender), head)

    def timed_view(self, data: bytes, sender: Optional[bytes] = None, repeat: int = 20) -> Tuple[bytes, float]:
        """(output, mean CPU seconds per view call)."""
        out = self.view(data, sender)
        t0 = time.process_time()
        for _ in range(repeat):
            self.view(data, sender)
        return out, (time.process_time() - t0) / repeat

    def ask(self, i: int, rule: int, quality: Optional[int] = None) -> int:
        """Robot i's ``ask`` view (strobel: with its current ``quality``; native: none)."""
        return self.contract.decode_ask(self.view(self.contract.ask_calldata(rule, quality), self.addresses[i]))

    def info(self, i: int):
        return self.contract.decode_robot_info(self.view(self.contract.robot_info_calldata(self.addresses[i])))

    def assignment(self, i: int):
        return self.contract.decode_assignment(self.view(self.contract.assignment_calldata(self.addresses[i])))

    def counts(self) -> Tuple[int, int]:
        return self.contract.decode_counts(self.view(self.contract.counts_calldata()))

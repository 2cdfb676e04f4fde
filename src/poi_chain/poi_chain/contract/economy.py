"""Python side of the token-economy contract (``economy.vy``), with no RPC.

Its constants are constructor arguments (:class:`EconomyParams`, defaults as Strobel,
Pacheco & Dorigo 2023's ``experiment_volker.sol``); the constructor only sets immutables,
so :func:`economy_runtime` runs it once and the runtime code it returns goes into genesis at
the decision address, like the other contracts. :class:`EconomyContract` builds the call
data and signed transactions and decodes the views.
"""
from __future__ import annotations

import dataclasses
import functools
from typing import Any, Callable, Optional, Tuple, Union

import eth_abi
from eth_utils import to_canonical_address

from . import constants as C
from .build import Artifact, load_artifact
from .client import AddressLike, DecisionContract, _addr

#: ``view(call_data) -> output bytes``, e.g. ``lambda d: chain.view_call(address, d, sender=me)``
ViewFn = Callable[[bytes], bytes]

#: Solidity's and Vyper's ``Error(string)`` revert payload starts with this selector
ERROR_SELECTOR = bytes.fromhex("08c379a0")


@dataclasses.dataclass(frozen=True)
class EconomyParams:
    """The economy's constructor arguments (token amounts in whole tokens; estimates, threshold
    and tau in the estimate's fixed point, ``constants.ESTIMATE_SCALE`` = 10**7 for share 1)."""

    #: tokens at registration. Strobel funds each account with 1 wei in genesis
    #: (argos-blockchain/geth/files/genesis_poa.json_template): no tokens before the income
    initial_balance: int = 0
    #: experiment_volker.sol registerRobot: ticketPrice = 40 (sendVote requires 39 ether)
    ticket_price: int = 40
    #: experiment_volker.sol updateMean: myThreshold = 1000000 (its header comment says 2000000)
    threshold: int = 1_000_000
    #: experiment_volker.sol updateMean: myTau = 20000
    tau: int = 20_000
    #: experiment_volker.sol askForUBI: myValueUBI = 20 per step of myBlocksUBI
    ubi_value: int = 20
    #: len(myBlocksUBI) = 15 steps: [0, 2, 4, ..., 16384]
    ubi_steps: int = 15
    #: chain blocks per blocksUBI block (1: Strobel's; a chain sealing faster can stretch it)
    ubi_block_unit: int = 1
    #: experiment_volker.sol sendVote: a round closes only when robotCount > 4
    min_round_robots: int = 5

    def __post_init__(self) -> None:
        checks = (
            ("initial_balance", self.initial_balance >= 0, "must not be negative"),
            ("ticket_price", self.ticket_price > 0, "must be positive"),
            ("threshold", self.threshold > 0, "must be positive"),
            ("tau", self.tau >= 0, "must not be negative"),
            ("ubi_value", self.ubi_value >= 0, "must not be negative"),
            ("ubi_steps", 2 <= self.ubi_steps <= C.ECONOMY_MAX_UBI_STEPS, f"must be in 2..{C.ECONOMY_MAX_UBI_STEPS}"),
            ("ubi_block_unit", self.ubi_block_unit > 0, "must be positive"),
            ("min_round_robots", 1 <= self.min_round_robots <= C.ECONOMY_MAX_ROBOTS,
             f"must be in 1..{C.ECONOMY_MAX_ROBOTS}"),
        )
        for name, value in dataclasses.asdict(self).items():
            if type(value) is not int:
                raise TypeError(f"economy parameter {name} must be an integer, got {value!r}")
        for name, ok, why in checks:
            if not ok:
                raise ValueError(f"economy parameter {name} {why}, got {getattr(self, name)!r}")

    def constructor_args(self, controller: Optional[AddressLike]) -> Tuple[Any, ...]:
        return (_addr(controller or bytes(20)), self.initial_balance, self.ticket_price, self.threshold, self.tau,
                self.ubi_value, self.ubi_steps, self.ubi_block_unit, self.min_round_robots)


_CONSTRUCTOR_TYPES = ["address", "uint256", "uint256", "int256", "int256", "uint256", "uint256", "uint256", "uint256"]


def economy_init_code(params: EconomyParams = EconomyParams(), controller: Optional[AddressLike] = None) -> bytes:
    """Init code with the constructor arguments (``controller`` None: open registration)."""
    args = list(params.constructor_args(controller))
    return load_artifact("economy").bytecode + eth_abi.encode(_CONSTRUCTOR_TYPES, args)


def economy_runtime(params: EconomyParams = EconomyParams(), controller: Optional[AddressLike] = None) -> bytes:
    """Runtime code with the constructor run for ``params`` (immutables in the code), for genesis."""
    ctl = None if controller is None else bytes(to_canonical_address(controller))
    return _economy_runtime(params, ctl)


@functools.lru_cache(maxsize=16)
def _economy_runtime(params: EconomyParams, controller: Optional[bytes]) -> bytes:
    from ..genesis import run_constructor

    runtime, storage = run_constructor(economy_init_code(params, controller))
    if storage:  # the constructor only sets immutables (kept in the code)
        raise ValueError("the economy's constructor wrote storage; genesis placement would lose it")
    return runtime


def revert_reason(data: bytes) -> Optional[str]:
    """The reason string of an ``Error(string)`` revert payload, None for any other payload."""
    data = bytes(data)
    if data[:4] != ERROR_SELECTOR:
        return None
    try:
        return eth_abi.decode(["string"], data[4:])[0]
    except Exception:
        return None


class EconomyContract(DecisionContract):
    """Call data, signed transactions and view decoding for ``economy.vy``.

    The ABI machinery (``calldata``, ``decode``, ``signed_tx``, ``decode_logs``) is
    :class:`DecisionContract`'s; the decision-contract helpers it also inherits name functions
    this contract does not have and raise ``AttributeError``."""

    def __init__(self, artifact: Union[Artifact, str] = "economy", address: AddressLike = C.DECISION_CONTRACT_ADDRESS):
        super().__init__(artifact, address)
        if self.mode != "economy":
            raise ValueError(f"EconomyContract needs the economy artifact, got mode {self.mode!r}")

    # ------------------------------------------------------------------ transactions
    def register_tx(self, *, gas: int = 150_000, **tx: Any) -> bytes:
        return self.signed_tx(self.calldata("register"), gas=gas, **tx)

    def register_certified_tx(self, certificate: bytes, *, gas: int = 150_000, **tx: Any) -> bytes:
        """Register with the sender's own controller certificate (``poi_chain.certificate`` bytes)."""
        from ..certificate import decode_certificate

        _version, _chain_id, _robot, serial, expiry_s, sig = decode_certificate(certificate)
        data = self.calldata("register_certified", serial, expiry_s, sig[64], sig[0:32], sig[32:64])
        return self.signed_tx(data, gas=gas, **tx)

    def submit_estimate_tx(self, estimate: int, *, gas: int = 1_500_000, **tx: Any) -> bytes:
        """Pay the ticket and submit ``estimate`` (fixed point, ``constants.estimate_to_fixed``).
        The submission that fills a round also closes it (gas grows with the round's size)."""
        return self.signed_tx(self.calldata("submit_estimate", estimate), gas=gas, **tx)

    def submit_vote_tx(self, colour: int, *, gas: int = 1_500_000, **tx: Any) -> bytes:
        """The decision task: pay the ticket and vote ``colour`` (1 white, 2 black)."""
        return self.signed_tx(self.calldata("submit_vote", colour), gas=gas, **tx)

    def claim_income_tx(self, *, gas: int = 100_000, **tx: Any) -> bytes:
        return self.signed_tx(self.calldata("claim_income"), gas=gas, **tx)

    def deploy_tx(self, *, gas: int = 3_000_000, controller: Optional[bytes] = None,
                  params: EconomyParams = EconomyParams(), **tx: Any) -> bytes:
        return self.signed_tx(economy_init_code(params, controller), to=None, gas=gas, **tx)

    # ------------------------------------------------------------------ views
    def read(self, view: ViewFn, name: str, *args: Any) -> Any:
        """Call view ``name`` through ``view`` and decode its single output."""
        return self.decode_one(name, view(self.calldata(name, *args)))

    def balance_of(self, view: ViewFn, robot: AddressLike) -> int:
        """Tokens the robot can spend now (its income due included)."""
        return self.read(view, "balance_of", robot)

    def mean(self, view: ViewFn) -> int:
        """The swarm's estimate (fixed point) after the rounds closed so far."""
        return self.read(view, "mean")

    def round_count(self, view: ViewFn) -> int:
        """The open round: the number of rounds closed."""
        return self.read(view, "round_count")

    def converged(self, view: ViewFn) -> bool:
        return self.read(view, "converged")

    def registered(self, view: ViewFn, robot: AddressLike) -> bool:
        return self.read(view, "registered", robot)

    def round_entry(self, view: ViewFn, round_number: int, index: int) -> Tuple[str, int]:
        return self.decode("round_entry", view(self.calldata("round_entry", round_number, index)))

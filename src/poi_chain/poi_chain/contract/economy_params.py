"""The token economy's constructor arguments and its genesis code (no client: the chain
builders import this without the ABI machinery of :mod:`.client`).

Its constants are constructor arguments (:class:`EconomyParams`, defaults as Strobel,
Pacheco & Dorigo 2023's ``experiment_volker.sol``); the constructor only sets immutables, so
:func:`economy_runtime` runs it once and the runtime code it returns goes into genesis.
"""
from __future__ import annotations

import dataclasses
import functools
from typing import Any, Optional, Tuple, Union

import eth_abi
from eth_utils import to_canonical_address

from . import constants as C
from .build import load_artifact

AddressLike = Union[str, bytes]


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
        ctl = bytes(20) if controller is None else bytes(to_canonical_address(controller))
        return (ctl, self.initial_balance, self.ticket_price, self.threshold, self.tau,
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


__all__ = ["EconomyParams", "economy_init_code", "economy_runtime"]

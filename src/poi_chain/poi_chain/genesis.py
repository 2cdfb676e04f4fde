"""The shared genesis block: a pure, deterministic function of :class:`GenesisConfig`.

Every robot builds its own database from the same config and so arrives at the same genesis
hash.  The genesis carries, in its ``extra_data`` (see ``HEADER_LAYOUT.md``)::

    vanity (32 bytes: b"POI-SWARM/genesis/v1" zero-padded to 24 | chain_id uint64 big-endian)
    | controller address (20 bytes; zero address when there is no controller)
    | PoA signer addresses (20 bytes each, ascending, unique)

so the PoI engine finds the controller and the PoA engine the signer set in block 0, the
same genesis serving all three engines.  Genesis state: every funded account gets
``balance`` wei; the decision contract's *runtime* code (and optional initial storage) is
placed at :data:`DECISION_CONTRACT_ADDRESS`.  Use :func:`run_constructor` to turn init code
(constructor) into runtime code + storage when the contract needs its constructor run.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, Iterable, Mapping, Optional, Sequence, Tuple

from eth.constants import BLANK_ROOT_HASH, ZERO_ADDRESS, ZERO_HASH32
from eth.db.atomic import AtomicDB
from eth.vm.chain_context import ChainContext
from eth.vm.forks.london import LondonVM
from eth.vm.message import Message

__all__ = [
    "DEFAULT_CHAIN_ID",
    "DEFAULT_GAS_LIMIT",
    "DEFAULT_BALANCE",
    "DECISION_CONTRACT_ADDRESS",
    "GENESIS_VANITY",
    "GenesisConfig",
    "Genesis",
    "build_genesis",
    "encode_genesis_extra",
    "decode_genesis_extra",
    "genesis_chain_id",
    "run_constructor",
]

DEFAULT_CHAIN_ID = 1337
#: ~116 first votes of ~137 k gas; London's gas *target* (half the limit) holds ~58, so ~50
#: votes per block do not push the base fee up.
DEFAULT_GAS_LIMIT = 16_000_000
DEFAULT_BALANCE = 10**24  # 1 M ether per robot: gas is never the bottleneck
#: Fixed address of the decision contract injected in genesis.
DECISION_CONTRACT_ADDRESS = bytes.fromhex("00000000000000000000000000000000000d3c15")
GENESIS_TAG = b"POI-SWARM/genesis/v1".ljust(24, b"\x00")
#: vanity without a chain id (kept for reference; the real vanity ends in the chain id)
GENESIS_VANITY = GENESIS_TAG + b"\x00" * 8
GENESIS_DIFFICULTY = 1


def _addr(a: bytes, what: str) -> bytes:
    if isinstance(a, str):
        a = bytes.fromhex(a[2:] if a.startswith("0x") else a)
    a = bytes(a)
    if len(a) != 20:
        raise ValueError(f"{what} must be a 20-byte address, got {len(a)} bytes")
    return a


@dataclass(frozen=True)
class GenesisConfig:
    chain_id: int = DEFAULT_CHAIN_ID
    #: addresses funded with ``balance`` wei each
    accounts: Tuple[bytes, ...] = ()
    balance: int = DEFAULT_BALANCE
    #: PoA (Clique-style) signer set; also harmless for PoI / PoW
    signers: Tuple[bytes, ...] = ()
    #: PoI swarm-controller address (certificates must be signed by it)
    controller: Optional[bytes] = None
    #: runtime bytecode placed at ``contract_address`` (None: no contract)
    contract_code: Optional[bytes] = None
    contract_storage: Mapping[int, int] = field(default_factory=dict)
    contract_address: bytes = DECISION_CONTRACT_ADDRESS
    gas_limit: int = DEFAULT_GAS_LIMIT
    timestamp: int = 0
    #: extra (address, balance) pairs, e.g. a funded account that is not a robot
    extra_balances: Tuple[Tuple[bytes, int], ...] = ()

    def normalised(self) -> "GenesisConfig":
        accounts = tuple(sorted({_addr(a, "account") for a in self.accounts}))
        signers = tuple(sorted({_addr(a, "signer") for a in self.signers}))
        controller = None if self.controller is None else _addr(self.controller, "controller")
        if self.timestamp != 0:
            raise ValueError("genesis timestamp must be 0 (simulated seconds start at 0)")
        if not 0 < self.chain_id < 2**64:
            raise ValueError("chain_id out of range")
        return GenesisConfig(
            chain_id=int(self.chain_id),
            accounts=accounts,
            balance=int(self.balance),
            signers=signers,
            controller=controller,
            contract_code=None if self.contract_code is None else bytes(self.contract_code),
            contract_storage=dict(sorted((int(k), int(v)) for k, v in dict(self.contract_storage).items())),
            contract_address=_addr(self.contract_address, "contract_address"),
            gas_limit=int(self.gas_limit),
            timestamp=0,
            extra_balances=tuple(sorted((_addr(a, "account"), int(b)) for a, b in self.extra_balances)),
        )


def encode_genesis_extra(
    controller: Optional[bytes], signers: Sequence[bytes], chain_id: int = DEFAULT_CHAIN_ID
) -> bytes:
    """The chain id is in the vanity so that the genesis hash differs between chains."""
    return (
        GENESIS_TAG
        + int(chain_id).to_bytes(8, "big")
        + (controller or ZERO_ADDRESS)
        + b"".join(sorted(set(signers)))
    )


def genesis_chain_id(extra: bytes) -> int:
    if len(extra) < 32 or extra[:24] != GENESIS_TAG:
        raise ValueError("not a POI-SWARM genesis extra_data")
    return int.from_bytes(extra[24:32], "big")


def decode_genesis_extra(extra: bytes) -> Tuple[Optional[bytes], Tuple[bytes, ...]]:
    """(controller or None, signers) from a genesis extra_data."""
    if len(extra) < 52 or (len(extra) - 52) % 20 != 0 or extra[:24] != GENESIS_TAG:
        raise ValueError(f"genesis extra_data has bad length {len(extra)} or tag")
    controller = extra[32:52]
    signers = tuple(extra[52 + 20 * i : 72 + 20 * i] for i in range((len(extra) - 52) // 20))
    return (None if controller == ZERO_ADDRESS else controller), signers


@dataclass(frozen=True)
class Genesis:
    """A built genesis: header params + state dict for ``Chain.from_genesis``."""

    config: GenesisConfig
    params: Dict[str, object]
    state: Dict[bytes, Dict[str, object]]

    @property
    def chain_id(self) -> int:
        return self.config.chain_id

    @property
    def controller(self) -> Optional[bytes]:
        return self.config.controller

    @property
    def signers(self) -> Tuple[bytes, ...]:
        return self.config.signers

    @property
    def extra_data(self) -> bytes:
        return self.params["extra_data"]  # type: ignore[return-value]


def build_genesis(config: Optional[GenesisConfig] = None, **kw) -> Genesis:
    """Deterministic genesis from ``config`` (or keyword fields of :class:`GenesisConfig`)."""
    if config is None:
        config = GenesisConfig(**kw)
    elif kw:
        raise TypeError("give either a config or keyword fields, not both")
    cfg = config.normalised()
    extra = encode_genesis_extra(cfg.controller, cfg.signers, cfg.chain_id)
    params = {
        "coinbase": ZERO_ADDRESS,
        "difficulty": GENESIS_DIFFICULTY,
        "extra_data": extra,
        "gas_limit": cfg.gas_limit,
        "mix_hash": ZERO_HASH32,
        "nonce": b"\x00" * 8,
        "timestamp": 0,
    }
    state: Dict[bytes, Dict[str, object]] = {}
    for a in cfg.accounts:
        state[a] = {"balance": cfg.balance, "nonce": 0, "code": b"", "storage": {}}
    for a, bal in cfg.extra_balances:
        entry = state.setdefault(a, {"balance": 0, "nonce": 0, "code": b"", "storage": {}})
        entry["balance"] = int(entry["balance"]) + bal  # type: ignore[arg-type]
    if cfg.contract_code is not None:
        if cfg.contract_address in state:
            raise ValueError("contract address collides with a funded account")
        state[cfg.contract_address] = {
            "balance": 0,
            "nonce": 1,  # EIP-161: contract accounts start at nonce 1
            "code": cfg.contract_code,
            "storage": dict(cfg.contract_storage),
        }
    return Genesis(config=cfg, params=params, state=state)


def run_constructor(
    init_code: bytes,
    *,
    address: bytes = DECISION_CONTRACT_ADDRESS,
    deployer: bytes = ZERO_ADDRESS,
    chain_id: int = DEFAULT_CHAIN_ID,
    gas: int = 30_000_000,
) -> Tuple[bytes, Dict[int, int]]:
    """Run contract init code (constructor + abi-encoded args) in a scratch state.

    Returns ``(runtime_code, storage)`` to put into :class:`GenesisConfig` (``contract_code``,
    ``contract_storage``), so a contract with a constructor can live in genesis at a fixed
    address.  The constructor sees ``msg.sender == deployer``, block number 0, timestamp 0.
    """
    db = AtomicDB()
    header = LondonVM.create_header_from_parent(
        None, difficulty=GENESIS_DIFFICULTY, gas_limit=gas, timestamp=0, state_root=BLANK_ROOT_HASH
    )
    state = LondonVM.build_state(db, header, ChainContext(chain_id), ())
    written: Dict[Tuple[bytes, int], None] = {}
    orig_set = state.set_storage

    def recording_set(address: bytes, slot: int, value: int) -> None:
        written[(bytes(address), int(slot))] = None
        orig_set(address, slot, value)

    state.set_storage = recording_set  # type: ignore[method-assign]
    state.set_nonce(address, 1)
    msg = Message(
        gas=gas,
        to=b"",
        sender=deployer,
        value=0,
        data=b"",
        code=bytes(init_code),
        create_address=address,
    )
    tx_context = state.get_transaction_context_class()(gas_price=0, origin=deployer)
    computation = state.computation_class.apply_create_message(state, msg, tx_context)
    if computation.is_error:
        raise ValueError(f"constructor failed: {computation.error!r}")
    runtime = state.get_code(address)
    storage = {}
    for (addr, slot) in sorted(written):
        if addr == address:
            value = state.get_storage(address, slot)
            if value:
                storage[slot] = value
    return bytes(runtime), storage


def genesis_accounts(addresses: Iterable[bytes]) -> Tuple[bytes, ...]:
    return tuple(sorted({_addr(a, "account") for a in addresses}))


def _canonical(value):
    """A repr-able form of a genesis value whose text does not depend on dict order."""
    if isinstance(value, dict):
        return tuple(sorted(((_canonical(k), _canonical(v)) for k, v in value.items()), key=repr))
    if isinstance(value, (list, tuple)):
        return tuple(_canonical(v) for v in value)
    return value


def genesis_digest(genesis: Genesis) -> bytes:
    """keccak of the header params and state ``Chain.from_genesis`` is given: equal digests,
    equal genesis databases (what :class:`poi_chain.execcache.ExecutionCache` keys them by)."""
    from eth_utils import keccak

    return keccak(text=repr((_canonical(genesis.params), _canonical(genesis.state))))

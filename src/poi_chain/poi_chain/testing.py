"""Helpers for tests, benchmarks and simulations: deterministic keys, transactions, swarms.

Nothing here is used by the protocol itself.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

from eth_keys import keys
from eth_utils import keccak

from .chain import RobotChain
from .engines import make_engine
from .execcache import ExecutionCache
from .genesis import DEFAULT_CHAIN_ID, Genesis, GenesisConfig, build_genesis

_TX_BUILDER = None


def key_from_seed(*parts) -> keys.PrivateKey:
    """Deterministic secp256k1 key from arbitrary parts (e.g. run seed, robot id)."""
    material = b"|".join(p if isinstance(p, bytes) else str(p).encode() for p in parts)
    return keys.PrivateKey(keccak(b"poi-swarm-key|" + material))


def address(key: keys.PrivateKey) -> bytes:
    return key.public_key.to_canonical_address()


def controller_address(seed: str) -> bytes:
    """Address of the controller :func:`make_swarm` builds for ``seed`` (e.g. for
    ``contract.client.certified_runtime``, which must be known before the swarm is made)."""
    return address(key_from_seed(seed, "controller"))


def sign_tx(
    key: keys.PrivateKey,
    *,
    nonce: int,
    to: bytes,
    value: int = 0,
    data: bytes = b"",
    gas: int = 21_000,
    chain_id: int = DEFAULT_CHAIN_ID,
    max_fee_per_gas: int = 100 * 10**9,
    max_priority_fee_per_gas: int = 1,
    legacy: bool = False,
    gas_price: int = 100 * 10**9,
) -> bytes:
    """Raw signed EIP-1559 (or EIP-155 legacy) transaction bytes, via py-evm's builder."""
    global _TX_BUILDER
    if _TX_BUILDER is None:
        from eth.vm.forks.london.blocks import LondonBlock

        _TX_BUILDER = LondonBlock.get_transaction_builder()
    if legacy:
        from eth.vm.forks.london.transactions import LondonLegacyTransaction

        unsigned = LondonLegacyTransaction.create_unsigned_transaction(
            nonce=nonce, gas_price=gas_price, gas=gas, to=to, value=value, data=data
        )
        return unsigned.as_signed_transaction(key, chain_id=chain_id).encode()
    unsigned = _TX_BUILDER.new_unsigned_dynamic_fee_transaction(
        chain_id=chain_id,
        nonce=nonce,
        max_priority_fee_per_gas=max_priority_fee_per_gas,
        max_fee_per_gas=max_fee_per_gas,
        gas=gas,
        to=to,
        value=value,
        data=data,
        access_list=(),
    )
    return unsigned.as_signed_transaction(key).encode()


@dataclass
class Swarm:
    """N robots, each with its own RobotChain over the same genesis."""

    engine: str
    keys: List[keys.PrivateKey]
    genesis: Genesis
    chains: List[RobotChain]
    controller_key: Optional[keys.PrivateKey] = None
    certificates: Dict[bytes, bytes] = field(default_factory=dict)

    @property
    def addresses(self) -> List[bytes]:
        return [address(k) for k in self.keys]


def make_swarm(
    engine: str,
    n_robots: int = 3,
    *,
    seed: str = "test",
    chain_id: int = DEFAULT_CHAIN_ID,
    contract_code: Optional[bytes] = None,
    contract_storage: Optional[dict] = None,
    exec_cache: Optional[ExecutionCache] = None,
    cert_expiry_s: int = 10**9,
    engine_params: Optional[dict] = None,
    chain_params: Optional[dict] = None,
    poa_signers: Optional[Sequence[int]] = None,
) -> Swarm:
    """Build a swarm; for PoI, a controller key issues every robot a certificate (serial i+1)."""
    robot_keys = [key_from_seed(seed, "robot", i) for i in range(n_robots)]
    addrs = [address(k) for k in robot_keys]
    controller_key = key_from_seed(seed, "controller")
    signer_idx = range(n_robots) if poa_signers is None else poa_signers
    genesis = build_genesis(
        GenesisConfig(
            chain_id=chain_id,
            accounts=tuple(addrs),
            signers=tuple(addrs[i] for i in signer_idx),
            controller=address(controller_key),
            contract_code=contract_code,
            contract_storage=contract_storage or {},
        )
    )
    certs: Dict[bytes, bytes] = {}
    if engine == "poi":
        from .certificate import issue_certificate

        for i, k in enumerate(robot_keys):
            certs[addrs[i]] = issue_certificate(controller_key, addrs[i], i + 1, cert_expiry_s, chain_id)
    chains = []
    for i, k in enumerate(robot_keys):
        params = dict(engine_params or {})
        if engine == "poi":
            params.setdefault("key", k)
            params.setdefault("certificate", certs[addrs[i]])
        elif engine == "poa":
            params.setdefault("key", k)
        elif engine == "pow":
            params.setdefault("coinbase", addrs[i])
            params.setdefault("draw_seed", f"{seed}/{i}/pow".encode())
        eng = make_engine(engine, **params)
        chains.append(
            RobotChain(genesis, eng, name=f"r{i}", exec_cache=exec_cache, **(chain_params or {}))
        )
    return Swarm(engine, robot_keys, genesis, chains, controller_key, certs)


# ---------------------------------------------------------------------------------------
# forging blocks (tests, attack scenarios): empty blocks built without the engine's consent
# ---------------------------------------------------------------------------------------
def forge_header(chain: RobotChain, parent, **fields):
    """A London child header of ``parent`` for an *empty* block (state root = parent's,
    which holds with zero block rewards when the coinbase account already exists)."""
    from eth.constants import BLANK_ROOT_HASH

    fields.setdefault("timestamp", parent.timestamp + 1)
    fields.setdefault("difficulty", 1)
    fields.setdefault("gas_limit", parent.gas_limit)
    fields.setdefault("state_root", parent.state_root)
    fields.setdefault("transaction_root", BLANK_ROOT_HASH)
    fields.setdefault("receipt_root", BLANK_ROOT_HASH)
    return chain.vm_class.create_header_from_parent(parent, **fields)


def reseal(header, key: keys.PrivateKey):
    """Replace the last 65 bytes of extra_data by ``key``'s Clique-style seal."""
    from .crypto import SEAL_BYTES, seal_hash, sign_hash

    extra = header.extra_data
    return header.copy(extra_data=extra[:-SEAL_BYTES] + sign_hash(key, seal_hash(header)))


def block_rlp(header, transactions=()) -> bytes:
    import rlp
    from eth.vm.forks.london.blocks import LondonBlock

    return rlp.encode(LondonBlock(header, transactions=list(transactions), uncles=[]))


def forge_poi_block(
    chain: RobotChain,
    parent,
    *,
    key: keys.PrivateKey,
    certificate: bytes,
    timestamp: Optional[int] = None,
    difficulty: Optional[int] = None,
    coinbase: Optional[bytes] = None,
    seal: bool = True,
) -> bytes:
    """Empty PoI block with arbitrary fields, sealed by ``key`` (which need not match)."""
    from .crypto import SEAL_BYTES
    from .engines.poi import POI_VANITY, poi_difficulty

    ts = parent.timestamp + 1 if timestamp is None else timestamp
    header = forge_header(
        chain,
        parent,
        timestamp=ts,
        difficulty=poi_difficulty(ts, parent.timestamp) if difficulty is None else difficulty,
        coinbase=address(key) if coinbase is None else coinbase,
        extra_data=POI_VANITY + certificate + b"\x00" * SEAL_BYTES,
    )
    return block_rlp(reseal(header, key) if seal else header)


def forge_poa_block(
    chain: RobotChain,
    parent,
    *,
    key: keys.PrivateKey,
    timestamp: Optional[int] = None,
    difficulty: Optional[int] = None,
    coinbase: Optional[bytes] = None,
) -> bytes:
    from .crypto import SEAL_BYTES
    from .engines.poa import POA_VANITY

    me = address(key)
    if difficulty is None:
        signers = chain.signers
        difficulty = 2 if signers and signers[(parent.block_number + 1) % len(signers)] == me else 1
    header = forge_header(
        chain,
        parent,
        timestamp=parent.timestamp + 1 if timestamp is None else timestamp,
        difficulty=difficulty,
        coinbase=me if coinbase is None else coinbase,
        extra_data=POA_VANITY + b"\x00" * SEAL_BYTES,
    )
    return block_rlp(reseal(header, key))


def forge_pow_block(
    chain: RobotChain,
    parent,
    *,
    coinbase: bytes,
    difficulty: int,
    timestamp: Optional[int] = None,
    solve: bool = True,
    budget: int = 10**7,
) -> bytes:
    from .engines.pow import POW_VANITY, PoWEngine

    header = forge_header(
        chain,
        parent,
        timestamp=parent.timestamp + 1 if timestamp is None else timestamp,
        difficulty=difficulty,
        coinbase=coinbase,
        extra_data=POW_VANITY,
    )
    if solve:
        sealed = PoWEngine(coinbase, difficulty=difficulty).seal(header, budget)
        if sealed is None:
            raise RuntimeError("no PoW solution within budget")
        header = sealed
    return block_rlp(header)


def import_all(chain: RobotChain, raws, now_s) -> int:
    """Import blocks in the given order, retrying those whose parent is missing; returns the
    number imported."""
    from .errors import UnknownParent

    pending = list(raws)
    done = 0
    progress = True
    while pending and progress:
        progress = False
        rest = []
        for raw in pending:
            try:
                r = chain.import_block(raw, now_s)
            except UnknownParent:
                rest.append(raw)
                continue
            progress = True
            done += 0 if r.known else 1
        pending = rest
    return done


#: Tiny test contract (hand-assembled, London-safe: no PUSH0).  Any call with calldata
#: stores ``calldata[0:32]`` at slot ``caller`` and increments slot 0; a call without
#: calldata returns slot 0.  ~45 k gas for a first "vote".
COUNTER_RUNTIME = bytes.fromhex(
    "3615601457600035335560005460010160005500" "5b60005460005260206000f3"
)

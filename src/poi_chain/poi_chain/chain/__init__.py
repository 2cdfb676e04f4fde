"""One robot's chain: its own py-evm database, a consensus engine, a mempool.

Blocks and transactions travel as standard Ethereum RLP: a block from any robot decodes with
plain ``rlp.decode(raw, sedes=LondonBlock)``.  Timestamps are simulated seconds handed in as
``now_s``; nothing here reads the wall clock (CPU-time counters in :class:`ChainStatus` are
statistics only and never feed back into the protocol).

Receiving a block (:meth:`RobotChain.import_block`), in order, stopping at the first failure
with a typed :class:`~poi_chain.errors.BlockRejected`:

1. size bound, strict/canonical RLP decode with py-evm's ``LondonBlock`` sedes;
2. already known?  parent known?  If not, the block is authenticated without its parent
   (body bound to the header, ``engine.check_header_standalone``: seal and certificate, or
   the PoW target; no equivocation) and only then deferred as ``unknown_parent`` (gossip
   keeps it as an orphan);
3. py-evm header rules (number, gas limit, base fee, timestamp > parent, extra-data size),
   no uncles, transaction root matches the body, every transaction signed for this chain id;
4. the engine's rules (seal, author, certificate, revocation, timestamps, difficulty,
   signer limit); one block per authenticated signer and height (a second one is rule
   ``equivocation`` and both headers are kept as :attr:`RobotChain.evidence`), at most
   ``max_blocks_per_height`` stored blocks per height (``too_many_siblings``); then the
   transactions' signatures (EIP-2 low s, sender recovery) and, under an installed
   revocation list, no transaction of a robot revoked as a whole in a block stamped from
   its revocation time on (``revoked_sender``) -- all before any EVM execution;
5. execution (or a hit in the shared :class:`~poi_chain.execcache.ExecutionCache`) and the
   comparison of state root, receipt root, gas used and bloom with the header;
Deferrals ("not yet": ``unknown_parent``, ``future_timestamp``) are counted in
``deferred_by_rule``, everything else in ``rejected_by_rule``: an honest swarm rejects nothing.

6. persist; fork choice = py-evm total difficulty, ties broken by the engine's
   ``tie_break`` (a value no author can choose), then the lower block hash.  A *late* block
   (``timestamp < now - engine.max_block_age_s`` at receipt) is stored but does not take the
   head from a head received in time unless it is higher (``HEADER_LAYOUT.md``, "Fork
   choice").  On a re-org, transactions of orphaned blocks go back to the mempool and
   included ones leave it; one that cannot go back, or that leaves the pool without reaching
   the chain, is counted in ``txs_lost_by_rule`` with its typed error (nothing is lost
   silently).

Building a block follows the py-evm notes: ``create_header_from_parent`` ->
``apply_transaction`` per candidate -> ``set_block_transactions_and_withdrawals`` ->
``vm.mine_block`` (state root) -> engine seal -> ``persist_block``.
"""
from __future__ import annotations

import time
from collections import OrderedDict, deque
from functools import lru_cache
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Tuple, Union

import rlp
from eth.abc import ConsensusAPI
from eth.chains.base import Chain
from eth.constants import BLANK_ROOT_HASH, EMPTY_UNCLE_HASH, GENESIS_PARENT_HASH, ZERO_ADDRESS
from eth.db.atomic import AtomicDB
from eth.db.chain import ChainDB
from eth.db.chain_gaps import reopen_gap
from eth.db.schema import SchemaV1
from eth.rlp.sedes import chain_gaps
from eth.db.trie import make_trie_root_and_nodes
from eth.exceptions import HeaderNotFound
from eth.validation import validate_header_params_for_configuration
from eth.vm.chain_context import ChainContext
from eth.vm.forks.frontier.validation import validate_frontier_transaction_against_header
from eth.vm.forks.london import LondonVM
from eth.vm.forks.london.blocks import LondonBlock, LondonBlockHeader
from eth.vm.forks.london.headers import create_london_header_from_parent
from eth.vm.spoof import SpoofTransaction
from eth_utils import ValidationError, keccak

from ..crypto import keccak_bytes
from ..engines.base import ConsensusEngine, floor_s, fork_choice_key
from ..errors import (
    BadBlockTransaction,
    BadChainIdInBlock,
    BadChainIdTx,
    BadTransactionRoot,
    BadTransactionSignature,
    BlockRejected,
    BlockTooLarge,
    ChainError,
    InvalidExecution,
    InvalidHeader,
    InvalidReceipts,
    InvalidStateRoot,
    MalformedPayload,
    MalformedRLP,
    MalformedTransaction,
    MempoolFull,
    NonceGap,
    RequeueFailed,
    RevokedCertificate,
    RevokedSender,
    StaleNonce,
    TransactionRejected,
    TransactionTooLarge,
    DEFERRED_RULES,
    Equivocation,
    TooManySiblings,
    TxGasTooHigh,
    UnclesNotAllowed,
    UnknownParent,
)
from ..evidence import EquivocationEvidence
from ..execcache import ExecOutcome, ExecutionCache, RecordingMemoryDB
from ..genesis import (
    Genesis, GenesisConfig, build_genesis, decode_genesis_extra, genesis_chain_id, genesis_digest,
)
from ..mempool import Mempool, PooledTx, fair_order
from .. import wire
from ..revocation import ALL_SERIALS

#: Clock of the per-stage seconds (seal, build, verify, execute). Elapsed time of the calling
#: thread, not a CPU clock: on these VMs a CPU-clock read (``time.thread_time``) costs wall
#: time that grows with the work since the last read -- 0.1-0.5 ms after a millisecond of work
#: (bench/clock_cost.py), against 0.1-0.4 us for ``perf_counter``. A stage runs on one thread
#: without blocking, so the two differ only by preemption.
_stage_clock = time.perf_counter

__all__ = [
    "RobotChain",
    "ImportResult",
    "ChainStatus",
    "PendingBlock",
    "ViewCallFailed",
    "EXTRA_DATA_MAX_BYTES",
    "DEFAULT_MAX_BLOCK_BYTES",
    "decode_block",
    "block_hash_of",
]

#: Raised from py-evm's 32: vanity 32 + certificate <= 160 + seal 65 = 257 for PoI blocks;
#: the genesis holds 52 + 20 per PoA signer (100 signers fit).
EXTRA_DATA_MAX_BYTES = 2100
DEFAULT_MAX_BLOCK_BYTES = 128 * 1024
DEFAULT_MAX_TX_BYTES = 16 * 1024

_TX_BUILDER = LondonBlock.get_transaction_builder()
_HEAD_KEY = SchemaV1.make_canonical_head_hash_lookup_key()


class ViewCallFailed(ChainError):
    """A read-only contract call reverted or ran out of gas."""


# ---------------------------------------------------------------------------------------
# py-evm plumbing: consensus hook and a LondonVM subclass
# ---------------------------------------------------------------------------------------
class EngineConsensus(ConsensusAPI):
    """py-evm ``ConsensusAPI`` adapter; ``engine`` is bound per chain by ``make_vm_class``.

    py-evm only calls this from its own ``validate_block`` path; :class:`RobotChain` runs the
    full engine rules itself before execution (``validate_seal_extension`` would need the
    ancestry view, so it is a no-op here).
    """

    engine: ConsensusEngine = None  # type: ignore[assignment]

    def __init__(self, context) -> None:
        self.context = context

    def validate_seal(self, header) -> None:
        try:
            self.engine.verify_seal(header)
        except BlockRejected as exc:
            raise ValidationError(str(exc)) from exc

    def validate_seal_extension(self, header, parents) -> None:
        return None

    @classmethod
    def get_fee_recipient(cls, header):
        # Every engine requires coinbase == the (recovered) author.
        return header.coinbase


def _unit_difficulty(parent, timestamp) -> int:
    return 1


def _create_header_from_parent(parent_header, **header_params):
    """London header, but never from the wall clock: callers pass timestamp/difficulty; the
    defaults (used by py-evm's view-call helpers) are parent + 1 s and difficulty 1."""
    if parent_header is not None:
        header_params.setdefault("timestamp", parent_header.timestamp + 1)
        header_params.setdefault("gas_limit", parent_header.gas_limit)
        header_params.setdefault("difficulty", 1)
    return create_london_header_from_parent(_unit_difficulty, parent_header, **header_params)


def _configure_header(vm, **header_params):
    """Keep the block's difficulty (engines check it; py-evm must not recompute it)."""
    validate_header_params_for_configuration(header_params)
    with vm.get_header().build_changeset(**header_params) as changeset:
        header = changeset.commit()
    return header


# Memoised by the exact bytes (py-evm transactions are immutable and cache their hash and
# sender): every robot hears every vote, and without this each recovers its signer again.
@lru_cache(maxsize=8192)
def _decode_tx(raw: bytes):
    """Strict decode of a raw transaction (shape, py-evm, canonical re-encoding); the caller
    has checked its size."""
    try:
        wire.check_transaction(raw, max_bytes=len(raw))
    except MalformedPayload as exc:
        raise MalformedTransaction(str(exc)) from None
    try:
        tx = _TX_BUILDER.decode(raw)
    except Exception as exc:
        raise MalformedTransaction(f"{type(exc).__name__}: {exc}") from None
    try:
        if tx.encode() != raw:
            raise MalformedTransaction("non-canonical transaction encoding", tx_hash=tx.hash)
    except TransactionRejected:
        raise
    except Exception as exc:
        raise MalformedTransaction(f"{type(exc).__name__}: {exc}") from None
    return tx


def tx_chain_id(tx) -> Optional[int]:
    return getattr(tx, "chain_id", None)


_SECP256K1_N = 0xFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFEBAAEDCE6AF48A03BBFD25E8CD0364141


def tx_sender(tx) -> bytes:
    """Recover (once; py-evm caches ``tx.sender``) after EIP-2 range checks on the signature.

    One public-key recovery instead of py-evm's ``check_signature_validity`` (recover +
    verify); a signature that recovers is valid for the recovered key by construction.
    """
    y, r, s = tx.y_parity, tx.r, tx.s
    if y not in (0, 1) or not 0 < r < _SECP256K1_N or not 0 < s <= _SECP256K1_N // 2:
        raise ValueError("signature values out of range (EIP-2)")
    return tx.sender


def _ejected_sender_index(transactions, timestamp: int, revocations) -> Optional[int]:
    """Index of the first transaction whose sender the list revokes as a whole at
    ``timestamp`` (senders already recovered: by the signature check or at import)."""
    for i, tx in enumerate(transactions):
        if revocations.is_revoked(tx.sender, ALL_SERIALS, at_s=timestamp):
            return i
    return None


def _validate_tx_against_header(vm, base_header, transaction) -> None:
    cid = tx_chain_id(transaction)
    if cid != vm.chain_context.chain_id:
        # py-evm 0.12.1b1 does not check this itself.
        raise ValidationError(
            f"transaction chain id {cid} does not match chain {vm.chain_context.chain_id}"
        )
    validate_frontier_transaction_against_header(vm, base_header, transaction)


def make_vm_class(engine: ConsensusEngine, extra_data_max_bytes: int = EXTRA_DATA_MAX_BYTES):
    consensus = type(f"EngineConsensus_{engine.name}", (EngineConsensus,), {"engine": engine})
    return LondonVM.configure(
        __name__=f"RobotLondonVM_{engine.name}",
        consensus_class=consensus,
        extra_data_max_bytes=extra_data_max_bytes,
        create_header_from_parent=staticmethod(_create_header_from_parent),
        configure_header=_configure_header,
        validate_transaction_against_header=_validate_tx_against_header,
        # no block rewards: identity / authority chains; PoW keeps it simple too
        get_block_reward=staticmethod(lambda: 0),
        get_uncle_reward=staticmethod(lambda block_number, uncle: 0),
        get_nephew_reward=classmethod(lambda cls: 0),
    )


# ---------------------------------------------------------------------------------------
# results / status
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ImportResult:
    block_hash: bytes
    number: int
    new_canonical: Tuple[bytes, ...] = ()
    old_canonical: Tuple[bytes, ...] = ()
    reorg: bool = False
    known: bool = False
    exec_cached: bool = False
    #: older than ``engine.max_block_age_s`` at receipt (stored; see fork choice)
    late: bool = False
    #: transactions that left the pool without reaching the chain in this import, each as
    #: the typed error saying why (also counted in ``ChainStatus.txs_lost_by_rule``)
    lost_transactions: Tuple[TransactionRejected, ...] = ()

    @property
    def head_changed(self) -> bool:
        return bool(self.new_canonical)


@dataclass
class ChainStatus:
    height: int
    head_hash: str
    forks_seen: int
    reorgs: int
    orphaned_blocks: int
    #: blocks that failed validation, by rule (deferrals are in ``deferred_by_rule``)
    rejected_by_rule: Dict[str, int]
    mempool_size: int
    blocks_sealed_by_me: int
    seal_cpu_s: float
    verify_cpu_s: float
    #: seconds executing transactions of blocks this robot built (seal_cpu_s: engine seal only)
    build_cpu_s: float = 0.0
    #: seconds executing received blocks (verify_cpu_s: every check before execution)
    exec_cpu_s: float = 0.0
    blocks_imported: int = 0
    exec_cache_hits: int = 0
    txs_accepted: int = 0
    tx_rejected_by_rule: Dict[str, int] = field(default_factory=dict)
    head_timestamp: int = 0
    engine: str = ""
    #: "not yet" outcomes (unknown parent, future timestamp), by rule: not failures
    deferred_by_rule: Dict[str, int] = field(default_factory=dict)
    #: blocks rejected as a second block of one signer at one height
    equivocations: int = 0
    #: signers with equivocation evidence kept
    equivocators: int = 0
    #: blocks older than ``max_block_age_s`` when received (stored, may not steal the head)
    late_blocks: int = 0
    #: late blocks that fork choice alone would have made head but that were kept beside it
    late_heads_refused: int = 0
    #: transactions that left the pool without reaching the chain (orphaned and not
    #: re-queued, evicted, superseded), by the rule of the typed error that says why
    txs_lost_by_rule: Dict[str, int] = field(default_factory=dict)
    #: most canonical blocks one re-org took off the chain
    max_reorg_depth: int = 0

    @property
    def rejected_blocks(self) -> int:
        return sum(self.rejected_by_rule.values())

    @property
    def deferred_blocks(self) -> int:
        return sum(self.deferred_by_rule.values())


@dataclass
class PendingBlock:
    """A built (executed) but unsealed block."""

    block: object
    parent_hash: bytes
    parent_state_root: bytes
    outcome: ExecOutcome
    built_at_s: int
    tx_hashes: Tuple[bytes, ...]


def decode_block(raw: bytes, max_bytes: int = DEFAULT_MAX_BLOCK_BYTES):
    """Strict decode with plain py-evm LondonBlock sedes (typed errors)."""
    if not isinstance(raw, (bytes, bytearray, memoryview)):
        raise MalformedRLP("block payload must be bytes")
    raw = bytes(raw)
    if len(raw) > max_bytes:
        raise BlockTooLarge(f"{len(raw)} bytes > limit {max_bytes}")
    return _decode_block_bytes(raw)


# Memoised by the exact bytes (py-evm blocks are immutable; lru_cache keeps no failure): in a
# composed run every robot decodes every block.
@lru_cache(maxsize=512)
def _decode_block_bytes(raw: bytes):
    _check_block_shape(raw, len(raw))
    try:
        block = rlp.decode(raw, sedes=LondonBlock)
    except Exception as exc:
        raise MalformedRLP(f"not a London block: {type(exc).__name__}: {exc}") from None
    if not isinstance(block.header, LondonBlockHeader):
        raise MalformedRLP("pre-London header (15 fields)", block_hash=block.header.hash)
    # pyrlp's strict decoder already refuses trailing bytes, long-form prefixes for short
    # items and integers with leading zeros, so one block has one accepted encoding.
    return block


def _check_block_shape(raw: bytes, max_bytes: int) -> None:
    """Refuse a wrong structure before rlp recurses into it (nested lists crash the process)."""
    try:
        wire.check_block(raw, max_bytes=max_bytes)
    except MalformedPayload as exc:
        raise MalformedRLP(str(exc)) from None


def block_hash_of(raw: bytes) -> bytes:
    """Block hash from raw block RLP: keccak of the header's bytes, found without decoding
    the transactions (most blocks a robot hears it already has; this is all it does then).
    A non-canonical header encoding hashes to no real block's hash; ``decode_block`` refuses it."""
    return _block_hash_of_bytes(bytes(raw))


# Memoised by the exact bytes: a robot hears each block from every neighbour that relays it
# (about 20 times at 100 robots), and in a composed run every robot hears the same bytes.
@lru_cache(maxsize=1024)
def _block_hash_of_bytes(raw: bytes) -> bytes:
    try:
        start, end = wire.block_header_span(raw)
    except MalformedPayload as exc:
        raise MalformedRLP(str(exc)) from None
    return keccak(raw[start:end])


# ---------------------------------------------------------------------------------------
# the chain
# ---------------------------------------------------------------------------------------
class _View:
    """ChainView handed to the engine."""

    def __init__(self, chain: "RobotChain") -> None:
        self._c = chain
        self.chain_id = chain.chain_id
        self.controller = chain.controller
        self.signers = chain.signers

    @property
    def revocations(self):
        return self._c.revocations

    def recent_headers(self, header, count: int) -> list:
        out = []
        h = header
        get = self._c.get_header
        while h is not None and len(out) < count and h.block_number > 0:
            out.append(h)
            h = get(h.parent_hash)
        return out


class RobotChain:
    def __init__(
        self,
        genesis: Union[Genesis, GenesisConfig],
        engine: ConsensusEngine,
        *,
        name: str = "",
        max_block_bytes: int = DEFAULT_MAX_BLOCK_BYTES,
        max_tx_bytes: int = DEFAULT_MAX_TX_BYTES,
        mempool_max: int = 1024,
        max_txs_per_block: int = 128,
        nonce_window: int = 64,
        exec_cache: Optional[ExecutionCache] = None,
        seal_empty: bool = True,
        check_cached_nodes: bool = True,
        max_blocks_per_height: int = 32,
        max_evidence: int = 256,
    ) -> None:
        if isinstance(genesis, GenesisConfig):
            genesis = build_genesis(genesis)
        self.genesis = genesis
        self.engine = engine
        self.name = name
        self.chain_id = genesis.chain_id
        self.controller, self.signers = decode_genesis_extra(genesis.extra_data)
        if genesis_chain_id(genesis.extra_data) != self.chain_id:
            raise ValueError("genesis extra_data names another chain id")
        self.revocations = None
        self.max_block_bytes = int(max_block_bytes)
        self.max_tx_bytes = int(max_tx_bytes)
        self.max_txs_per_block = int(max_txs_per_block)
        self.nonce_window = int(nonce_window)
        self.exec_cache = exec_cache
        self.seal_empty = bool(seal_empty)
        self.check_cached_nodes = bool(check_cached_nodes)
        self.max_blocks_per_height = int(max_blocks_per_height)
        self.max_evidence = int(max_evidence)

        self._vm_class = make_vm_class(engine)
        chain_class = Chain.configure(
            __name__="RobotPyEvmChain",
            vm_configuration=((0, self._vm_class),),
            chain_id=self.chain_id,
        )
        self._kv = RecordingMemoryDB()
        self._db = AtomicDB(self._kv)
        self._chain = self._chain_from_genesis(chain_class, genesis)
        self._chaindb: ChainDB = self._chain.chaindb
        self.genesis_hash: bytes = self._chaindb.get_canonical_head().hash
        self._chain_context = ChainContext(self.chain_id)
        self._view = _View(self)
        #: stored blocks without a stored child (fork choice picks among their ancestors)
        self._tips = {self.genesis_hash}
        #: stored blocks a revocation list invalidated after import, and their descendants
        self._revoked_out: set = set()

        self.mempool = Mempool(mempool_max)
        self._headers: "OrderedDict[bytes, object]" = OrderedDict()
        self._raw: "OrderedDict[bytes, bytes]" = OrderedDict()
        self._head_state = None  # (head hash, state)
        self._children: Dict[bytes, int] = {}
        self._pending: Optional[PendingBlock] = None
        self._idle_until: Optional[Tuple[bytes, int]] = None  # (head, first second of my slot on it)
        # equivocation / side-block bookkeeping over every stored block
        self._signed_at: Dict[Tuple[int, bytes], bytes] = {}  # (number, author) -> block hash
        self._blocks_at: Dict[int, int] = {}  # number -> stored blocks at that height
        #: first evidence per equivocating signer (bounded by ``max_evidence``)
        self.evidence: "OrderedDict[bytes, EquivocationEvidence]" = OrderedDict()
        self._evidence_outbox: List[EquivocationEvidence] = []

        # statistics
        self.forks_seen = 0
        self.reorgs = 0
        #: most canonical blocks one re-org took off the chain
        self.max_reorg_depth = 0
        #: senders whose transactions this robot's blocks include (None: all); see build_block
        self.tx_filter: Optional[Callable[[bytes], bool]] = None
        self.orphaned_blocks = 0
        self.rejected_by_rule: Dict[str, int] = {}
        self.deferred_by_rule: Dict[str, int] = {}
        #: blocks received late (bounded, newest last): a head among them is not protected
        self._late: "OrderedDict[bytes, None]" = OrderedDict()
        self.late_blocks = 0
        self.late_heads_refused = 0
        self.txs_lost_by_rule: Dict[str, int] = {}
        #: the most recent lost-transaction errors, oldest first (bounded)
        self.lost_transactions: "deque[TransactionRejected]" = deque(maxlen=64)
        self.equivocations = 0
        self.tx_rejected_by_rule: Dict[str, int] = {}
        self.blocks_sealed_by_me = 0
        self.blocks_imported = 0
        self.exec_cache_hits = 0
        self.txs_accepted = 0
        self.seal_cpu_s = 0.0
        self.build_cpu_s = 0.0
        self.verify_cpu_s = 0.0
        self.exec_cpu_s = 0.0

    # -- basic queries -------------------------------------------------------------------
    @property
    def view(self) -> _View:
        return self._view

    @property
    def vm_class(self):
        return self._vm_class

    @property
    def head(self):
        h = self.get_header(self._db[_HEAD_KEY])
        return h if h is not None else self._chaindb.get_canonical_head()

    @property
    def head_hash(self) -> bytes:
        return self.head.hash

    @property
    def height(self) -> int:
        return self.head.block_number

    def get_header(self, block_hash: bytes):
        h = self._headers.get(block_hash)
        if h is not None:
            self._headers.move_to_end(block_hash)
            return h
        try:
            h = self._chaindb.get_block_header_by_hash(block_hash)
        except (HeaderNotFound, KeyError, ValidationError):
            return None
        self._headers[block_hash] = h
        if len(self._headers) > 2048:
            self._headers.popitem(last=False)
        return h

    def has_block(self, block_hash: bytes) -> bool:
        return self.get_header(bytes(block_hash)) is not None

    def get_block(self, block_hash: bytes):
        return self._chain.get_block_by_hash(block_hash)

    def get_block_rlp(self, block_hash: bytes) -> Optional[bytes]:
        block_hash = bytes(block_hash)
        raw = self._raw.get(block_hash)
        if raw is not None:
            return raw
        if not self.has_block(block_hash):
            return None
        raw = rlp.encode(self._chain.get_block_by_hash(block_hash))
        self._remember_raw(block_hash, raw)
        return raw

    def _remember_raw(self, block_hash: bytes, raw: bytes) -> None:
        self._raw[block_hash] = raw
        if len(self._raw) > 256:
            self._raw.popitem(last=False)

    def canonical_hash(self, number: int) -> Optional[bytes]:
        try:
            return self._chaindb.get_canonical_block_hash(number)
        except HeaderNotFound:
            return None

    def ancestor_hashes(self, block_hash: bytes, count: int) -> List[bytes]:
        """``block_hash`` and up to ``count - 1`` ancestors (newest first, genesis excluded)."""
        h = self.get_header(bytes(block_hash))
        return [x.hash for x in self._view.recent_headers(h, count)] if h is not None else []

    def score(self, block_hash: bytes) -> int:
        return self._chaindb.get_score(block_hash)

    def _state(self):
        head = self.head
        cached = self._head_state
        if cached is None or cached[0] != head.hash:
            state = self._vm_class.build_state(self._db, head, self._chain_context, ())
            self._head_state = cached = (head.hash, state)
        return cached[1]

    def nonce_of(self, address: bytes) -> int:
        address = bytes(address)
        cache = self.exec_cache
        if cache is None:
            return self._state().get_nonce(address)
        # a pure function of (state root, address): robots sharing the cache and the head
        # read each account once (a trie walk each otherwise)
        key = (b"nonce", self.head.state_root, address)
        nonce = cache.get_read(key)
        if nonce is None:
            nonce = self._state().get_nonce(address)
            cache.put_read(key, nonce)
        return nonce

    def balance_of(self, address: bytes) -> int:
        return self._state().get_balance(bytes(address))

    def code_of(self, address: bytes) -> bytes:
        return self._state().get_code(bytes(address))

    def storage_of(self, address: bytes, slot: int) -> int:
        return self._state().get_storage(bytes(address), slot)

    def view_call(self, to: bytes, data: bytes, *, sender: bytes = ZERO_ADDRESS, gas: int = 10_000_000, at_hash: Optional[bytes] = None) -> bytes:
        """Read-only call against the head (or ``at_hash``) state; returns the output bytes.

        The call runs in a block context of timestamp ``head.timestamp + 1`` (never the wall
        clock), so results are deterministic.
        """
        header = self.head if at_hash is None else self.get_header(at_hash)
        if header is None:
            raise ChainError("unknown block for view call")
        cache = self.exec_cache
        if cache is None:
            return self._view_call(header, bytes(to), bytes(data), bytes(sender), gas)
        # the header pins state and block context: robots sharing the cache share the answer
        key = (b"view", self._chain_context.chain_id, header.hash, bytes(to), bytes(data), bytes(sender), gas)
        out = cache.get_read(key)
        if out is None:
            out = self._view_call(header, bytes(to), bytes(data), bytes(sender), gas)
            cache.put_read(key, out)
        return out

    def _view_call(self, header, to: bytes, data: bytes, sender: bytes, gas: int) -> bytes:
        state = self._vm_class.build_state(self._db, header, self._chain_context, ())
        nonce = state.get_nonce(bytes(sender))
        unsigned = self._vm_class.create_unsigned_transaction(
            nonce=nonce, gas_price=0, gas=gas, to=bytes(to), value=0, data=bytes(data)
        )
        tx = SpoofTransaction(unsigned, from_=bytes(sender))
        try:
            return self._chain.get_transaction_result(tx, header)
        except Exception as exc:
            raise ViewCallFailed(f"{type(exc).__name__}: {exc}") from exc

    def tx_location(self, tx_hash: bytes) -> Optional[Tuple[int, int]]:
        """(block number, index) of a transaction on the canonical chain, or None."""
        try:
            return self._chaindb.get_transaction_index(bytes(tx_hash))
        except Exception:
            return None

    def receipt_of(self, tx_hash: bytes):
        """py-evm receipt of a canonical transaction (``.state_root`` holds the status), or None."""
        loc = self.tx_location(tx_hash)
        if loc is None:
            return None
        number, index = loc
        header = self._chaindb.get_canonical_block_header_by_number(number)
        return self._chaindb.get_receipt_by_index(
            number, index, self._vm_class.get_receipt_builder()
        ) if header is not None else None

    def _chain_from_genesis(self, chain_class, genesis: Genesis):
        """``Chain.from_genesis`` into this chain's (empty) database, or a copy of the database
        another chain sharing ``exec_cache`` built from the same genesis and VM."""
        cache = self.exec_cache
        key = None if cache is None else (
            self._vm_class.fork, self._vm_class.extra_data_max_bytes, genesis_digest(genesis))
        built = None if key is None else cache.get_genesis(key)
        if built is not None:
            self._kv.kv_store.update(built)
            return chain_class(self._db)
        chain = chain_class.from_genesis(self._db, dict(genesis.params), genesis.state)
        if key is not None:
            cache.put_genesis(key, self._kv.kv_store)
        return chain

    # -- revocation ----------------------------------------------------------------------
    def apply_revocation_list(self, data: bytes) -> bool:
        """Install a controller-signed revocation list if it verifies and is newer.

        Raises ``poi_chain.revocation.RevocationError`` for a bad list; returns whether it was
        installed.  Each entry takes effect from the time it carries, for every robot alike:
        stored blocks stamped at or after that time by a revoked certificate leave the chain
        with their descendants (the head moves to the best block left), exactly the blocks a
        robot that receives the list first would have rejected.
        """
        from ..revocation import RevocationList

        if self.controller is None:
            raise ChainError("genesis has no controller: cannot verify revocation lists")
        rl = RevocationList.from_bytes(data, self.controller, self.chain_id)
        if not rl.newer_than(self.revocations):
            return False
        before = set(self.revocations.entries) if self.revocations is not None else set()
        self.revocations = rl
        added = [e for e in rl.entries if e not in before]
        if added:
            self._drop_revoked_blocks(rl, min(e[2] for e in added))
        return True

    def _drop_revoked_blocks(self, rl, since_s: int) -> None:
        """Mark stored blocks the list invalidates (only those stamped >= ``since_s`` can
        be) and their descendants; move the head off them.  Tips are walked in sorted order
        and every block is visited once, so the cost is the number of blocks after
        ``since_s``."""
        verdict: Dict[bytes, bool] = {}
        for tip in sorted(self._tips):
            path = []
            h = self.get_header(tip)
            while (h is not None and h.block_number > 0 and h.timestamp >= since_s
                   and h.hash not in verdict and h.hash not in self._revoked_out):
                path.append(h)
                h = self.get_header(h.parent_hash)
            bad = h is not None and (h.hash in self._revoked_out or verdict.get(h.hash, False))
            for hdr in reversed(path):  # oldest first: a bad parent makes every child bad
                own = None
                if not bad and self.engine.violates_revocations(hdr, rl):
                    own = "revoked_certificate"
                elif not bad and self._carries_ejected_sender(hdr, rl):
                    own = "revoked_sender"
                if own is not None:
                    self.rejected_by_rule[own] = self.rejected_by_rule.get(own, 0) + 1
                bad = bad or own is not None
                verdict[hdr.hash] = bad
        self._revoked_out.update(bh for bh, is_bad in verdict.items() if is_bad)
        if self.head_hash in self._revoked_out:
            self._move_head_off_revoked()

    def _move_head_off_revoked(self) -> None:
        """Head := the best stored block outside ``_revoked_out`` (fork choice: score, then
        the lower hash), i.e. the head a robot that never accepted those blocks holds."""
        best = None
        for tip in sorted(self._tips):
            h = self.get_header(tip)
            while h is not None and h.hash in self._revoked_out:
                h = self.get_header(h.parent_hash)
            if h is None:
                continue
            key = self.fork_key(h)
            if best is None or key > best[0]:
                best = (key, h)
        target = best[1]  # genesis is never revoked, so some block is left
        old_path, new_path = [], []
        a, b = self.head, target
        while a.hash != b.hash:  # walk both back to the common ancestor
            if a.block_number >= b.block_number:
                old_path.append(a.hash)
                a = self.get_header(a.parent_hash)
            else:
                new_path.append(b.hash)
                b = self.get_header(b.parent_hash)
        if new_path:
            self._force_head(target)  # py-evm also de-canonicalises the old blocks above it
        else:
            self._rewind_head(target, len(old_path))
        self._pending = None
        self._on_head_change(None, tuple(reversed(new_path)), tuple(old_path))

    def _rewind_head(self, ancestor, dropped: int) -> None:
        """Make the canonical ``ancestor`` the head: py-evm never shortens a chain itself, so
        the number -> hash entries above it go as its own de-canonicalisation does."""
        from eth.db.chain_gaps import reopen_gap
        from eth.db.header import HeaderDB
        from eth.rlp.sedes import chain_gaps

        with self._db.atomic_batch() as db:
            gaps = start = HeaderDB._get_header_chain_gaps(db)
            for number in range(ancestor.block_number + 1, ancestor.block_number + 1 + dropped):
                db.delete(SchemaV1.make_block_number_to_hash_lookup_key(number))
                gaps = reopen_gap(number, gaps)
            if gaps != start:
                db.set(SchemaV1.make_header_chain_gaps_lookup_key(), rlp.encode(gaps, sedes=chain_gaps))
            db.set(_HEAD_KEY, ancestor.hash)

    # -- transactions --------------------------------------------------------------------
    def _count_tx(self, exc: TransactionRejected) -> None:
        self.tx_rejected_by_rule[exc.rule] = self.tx_rejected_by_rule.get(exc.rule, 0) + 1

    def decode_transaction(self, raw: bytes):
        raw = bytes(raw)
        if len(raw) > self.max_tx_bytes:
            raise TransactionTooLarge(f"{len(raw)} bytes > limit {self.max_tx_bytes}")
        return _decode_tx(raw)

    def _check_tx(self, tx) -> bytes:
        """Chain id, signature, intrinsic validity; returns the sender."""
        h = tx.hash
        cid = tx_chain_id(tx)
        if cid != self.chain_id:
            raise BadChainIdTx(f"signed for chain id {cid}, this chain is {self.chain_id}", tx_hash=h)
        try:
            sender = tx_sender(tx)
        except Exception as exc:
            raise BadTransactionSignature(f"{type(exc).__name__}: {exc}", tx_hash=h) from None
        try:
            tx.validate()
        except Exception as exc:
            raise MalformedTransaction(f"{type(exc).__name__}: {exc}", tx_hash=h) from None
        return sender

    def add_transaction(self, raw: bytes) -> bytes:
        """Validate and pool a raw (EIP-2718 / legacy EIP-155) transaction; returns its hash.

        A transaction already pooled returns its hash again without error.
        """
        try:
            tx = self.decode_transaction(raw)
            h = tx.hash
            if h in self.mempool:
                return h
            sender = self._check_tx(tx)
            if tx.gas > self.head.gas_limit:
                raise TxGasTooHigh(f"gas {tx.gas} > block gas limit {self.head.gas_limit}", tx_hash=h)
            n = self.nonce_of(sender)
            if tx.nonce < n:
                raise StaleNonce(f"nonce {tx.nonce} < account nonce {n}", tx_hash=h)
            if tx.nonce >= n + self.nonce_window:
                raise NonceGap(f"nonce {tx.nonce} >= account nonce {n} + window {self.nonce_window}", tx_hash=h)
            ptx = PooledTx(tx_hash=h, sender=sender, nonce=tx.nonce, gas=tx.gas, raw=bytes(raw), tx=tx)
            inserted, evicted = self.mempool.add(ptx)
            if not inserted:
                raise MempoolFull(f"pool holds {len(self.mempool)} transactions", tx_hash=h)
        except TransactionRejected as exc:
            self._count_tx(exc)
            raise
        if evicted is not None:
            self._count_lost(self._evicted_error(evicted, h))
        self.txs_accepted += 1
        return h

    def has_transaction(self, tx_hash: bytes) -> bool:
        return bytes(tx_hash) in self.mempool

    def _requeue_tx(self, tx) -> List[TransactionRejected]:
        """Put a transaction of an orphaned block back into the pool, under the rules of
        :meth:`add_transaction` against the new head.  Returns the typed errors of what was
        lost: this transaction (why it could not go back) and/or one it evicted."""
        h = tx.hash
        try:
            sender = self._check_tx(tx)
            if tx.gas > self.head.gas_limit:
                raise TxGasTooHigh(f"gas {tx.gas} > block gas limit {self.head.gas_limit}", tx_hash=h)
            n = self.nonce_of(sender)
            if tx.nonce < n:
                raise StaleNonce(
                    f"orphaned; nonce {tx.nonce} < account nonce {n}: another transaction of "
                    "its sender took that nonce on the new canonical chain",
                    tx_hash=h,
                )
            if tx.nonce >= n + self.nonce_window:
                raise NonceGap(f"orphaned; nonce {tx.nonce} >= account nonce {n} + window {self.nonce_window}",
                               tx_hash=h)
            inserted, evicted = self.mempool.add(PooledTx(h, sender, tx.nonce, tx.gas, tx.encode(), tx))
            if not inserted:
                raise MempoolFull(f"orphaned; pool full ({len(self.mempool)}) and it sorts after every "
                                  "pooled transaction", tx_hash=h)
        except TransactionRejected as exc:
            return [exc]
        except Exception as exc:  # not a known rule: still typed and counted, never dropped quietly
            return [RequeueFailed(f"{type(exc).__name__}: {exc}", tx_hash=h)]
        return [] if evicted is None else [self._evicted_error(evicted, h)]

    @staticmethod
    def _evicted_error(evicted: PooledTx, by: bytes) -> MempoolFull:
        return MempoolFull(f"evicted from the full pool by 0x{bytes(by).hex()}", tx_hash=evicted.tx_hash)

    def _drop_superseded(self) -> List[TransactionRejected]:
        """Remove pooled transactions whose nonce the new head already used (another
        transaction of the same sender is on the chain); returns them as errors."""
        out: List[TransactionRejected] = []
        nonces: Dict[bytes, int] = {}
        for ptx in list(self.mempool):
            n = nonces.get(ptx.sender)
            if n is None:
                n = nonces[ptx.sender] = self.nonce_of(ptx.sender)
            if ptx.nonce < n:
                self.mempool.remove(ptx.tx_hash)
                out.append(StaleNonce(
                    f"superseded: nonce {ptx.nonce} < account nonce {n} on the new head", tx_hash=ptx.tx_hash))
        return out

    def _count_lost(self, exc: TransactionRejected) -> None:
        self.txs_lost_by_rule[exc.rule] = self.txs_lost_by_rule.get(exc.rule, 0) + 1
        self.lost_transactions.append(exc)

    # -- building / sealing --------------------------------------------------------------
    def build_block(self, now_s, *, allow_empty: Optional[bool] = None) -> Optional[PendingBlock]:
        """Execute a new block on the head if the engine allows it now; unsealed result."""
        allow_empty = self.seal_empty if allow_empty is None else allow_empty
        parent = self.head
        if self.sealed_at(parent.block_number + 1):
            return None  # a second block at this height would be an equivocation
        tpl = self.engine.prepare(parent, now_s, self._view)
        if tpl is None:
            return None
        candidates = fair_order(self.mempool.candidates(self.nonce_of), own=tpl.coinbase)
        rl = self.revocations
        if rl is not None:  # no votes from a robot revoked as a whole, even before its time (policy)
            candidates = [ptx for ptx in candidates if not rl.is_robot_revoked(ptx.sender)]
        if self.tx_filter is not None:  # a builder's own inclusion policy (e.g. a censoring attacker)
            candidates = [ptx for ptx in candidates if self.tx_filter(ptx.sender)]
        if not candidates and not allow_empty:
            return None
        t0 = _stage_clock()
        header = self._child_header(parent, tpl, gas_limit=parent.gas_limit)
        vm = self._chain.get_vm(header)
        applied, receipts, drop = [], [], []
        blocked = set()
        self._kv.start()
        try:
            cur = header
            for ptx in candidates:
                if len(applied) >= self.max_txs_per_block:
                    break
                if ptx.sender in blocked:
                    continue
                if cur.gas_used + ptx.gas > cur.gas_limit:
                    blocked.add(ptx.sender)
                    continue
                try:
                    receipt, _computation = vm.apply_transaction(cur, ptx.tx)
                except ValidationError:
                    # fails *validation* (fee, balance, nonce): no state was touched
                    drop.append(ptx.tx_hash)
                    blocked.add(ptx.sender)
                    continue
                cur = vm.add_receipt_to_header(cur, receipt)
                applied.append(ptx.tx)
                receipts.append(receipt)
            if not applied and not allow_empty:
                block = None
            else:
                block = vm.set_block_transactions_and_withdrawals(vm.get_block(), cur, applied, receipts)
                block = vm.mine_block(block).block
        finally:
            writes = self._kv.stop()
            self.build_cpu_s += _stage_clock() - t0
        for h in drop:
            self.mempool.remove(h)
        if block is None:
            return None
        hdr = block.header
        outcome = ExecOutcome(
            state_root=hdr.state_root,
            receipt_root=hdr.receipt_root,
            gas_used=hdr.gas_used,
            bloom=hdr.bloom,
            transaction_root=hdr.transaction_root,
            writes=tuple(sorted(writes.items())),
        )
        return PendingBlock(
            block=block,
            parent_hash=parent.hash,
            parent_state_root=parent.state_root,
            outcome=outcome,
            built_at_s=floor_s(now_s),
            tx_hashes=tuple(tx.hash for tx in applied),
        )

    def seal(self, pending: PendingBlock, budget: Optional[int] = None) -> Optional[bytes]:
        """Seal ``pending`` with the engine; on success persist it and return its raw RLP."""
        t0 = _stage_clock()
        try:
            sealed = self.engine.seal(pending.block.header, budget)
        finally:
            self.seal_cpu_s += _stage_clock() - t0
        if sealed is None:
            return None
        block = pending.block.copy(header=sealed)
        raw = rlp.encode(block)
        if self.exec_cache is not None:
            self.exec_cache.put(pending.parent_state_root, block.hash, pending.outcome)
        self._persist(block, raw)
        self.blocks_sealed_by_me += 1
        return raw

    def mine(self, now_s, budget: Optional[int] = None) -> Optional[bytes]:
        """One mining tick: (re)build on the current head when needed, then seal.

        Keeps a PoW block across ticks (the nonce search resumes) until the head moves or
        executable transactions arrive for an empty pending block.  Returns the raw sealed block or None.
        """
        p = self._pending = self._resumable_pending()
        if p is None:
            head = self.head_hash
            idle = self._idle_until
            if idle is not None and idle[0] == head and now_s < idle[1]:
                return None  # before my slot on this head: building would be refused anyway
            p = self._pending = self.build_block(now_s)
            if p is None:
                self._idle_until = None
                if self.engine.slot_is_exact:
                    slot = self.engine.earliest_time(self.head, self._view)
                    if slot is not None and now_s < slot:
                        self._idle_until = (head, slot)
                return None
        raw = self.seal(p, budget)
        if raw is not None:
            self._pending = None
        return raw

    def slot_wait_s(self) -> Optional[int]:
        """The first second of my slot on the current head while :meth:`mine` is waiting for it
        with nothing pending: until then (or a new head) every ``mine`` call returns None
        untouched. None when ``mine`` would do work, or when the engine cannot say when."""
        idle = self._idle_until
        if self._pending is not None or idle is None or idle[0] != self.head_hash:
            return None
        return idle[1]

    def _resumable_pending(self) -> Optional[PendingBlock]:
        """The pending block :meth:`mine` would go on sealing unchanged (same head; not an
        empty one that executable transactions would replace)."""
        p = self._pending
        if p is None or p.parent_hash != self.head_hash:
            return None
        if not p.tx_hashes and next(self.mempool.candidates(self.nonce_of), None) is not None:
            return None
        return p

    def seals_needed(self, budget: Optional[int], max_calls: int, max_keccaks: int) -> Optional[int]:
        """The first of my next :meth:`mine` calls (nothing else changing) that must run
        (:meth:`PoWEngine.seals_needed`), for an engine that can tell; None otherwise."""
        p = self._resumable_pending()
        ahead = getattr(self.engine, "seals_needed", None)
        if p is None or ahead is None:
            return None
        return ahead(p.block.header, budget, max_calls, max_keccaks)

    def skip_seals(self, calls: int, budget: Optional[int]) -> None:
        """Account for ``calls`` :meth:`mine` calls that would each have sealed nothing."""
        if calls > 0:
            self.engine.skip_seals(self._pending.block.header, calls, budget)

    # -- importing -----------------------------------------------------------------------
    def _reject(self, exc: BlockRejected) -> None:
        counts = self.deferred_by_rule if exc.rule in DEFERRED_RULES else self.rejected_by_rule
        counts[exc.rule] = counts.get(exc.rule, 0) + 1

    # -- equivocation / side blocks ------------------------------------------------------
    def sealed_at(self, number: int) -> bool:
        """Whether this robot already signed a stored block at height ``number``."""
        miner = self.engine.miner
        return self.engine.authenticates_author and miner is not None and (number, miner) in self._signed_at

    def _check_height_slot(self, header, author: bytes) -> None:
        """One block per authenticated signer and height; a bounded number per height."""
        number, bh = header.block_number, header.hash
        if self.engine.authenticates_author:
            first = self._signed_at.get((number, author))
            if first is not None and first != bh:
                self._keep_evidence(author, number, first, header)
                raise Equivocation(
                    f"0x{author.hex()} already sealed 0x{first.hex()} at #{number}", block_hash=bh
                )
        if self._blocks_at.get(number, 0) >= self.max_blocks_per_height:
            raise TooManySiblings(
                f"{self.max_blocks_per_height} blocks already stored at #{number}", block_hash=bh
            )

    def _keep_evidence(self, signer: bytes, number: int, first_hash: bytes, header) -> None:
        self.equivocations += 1
        if signer in self.evidence or len(self.evidence) >= self.max_evidence:
            return
        first = self.get_header(first_hash)
        if first is None:
            return
        ev = EquivocationEvidence(signer=signer, number=number, header_a=rlp.encode(first),
                                  header_b=rlp.encode(header))
        self.evidence[signer] = ev
        self._evidence_outbox.append(ev)

    def take_new_evidence(self) -> List[EquivocationEvidence]:
        """Evidence gathered since the last call (for the controller), oldest first."""
        out, self._evidence_outbox = self._evidence_outbox, []
        return out

    def _index_stored(self, header) -> None:
        number = header.block_number
        self._blocks_at[number] = self._blocks_at.get(number, 0) + 1
        # every engine requires coinbase == the authenticated author
        self._signed_at.setdefault((number, header.coinbase), header.hash)

    def _check_orphan(self, block, now_s) -> bytes:
        """A block whose parent is unknown is authenticated before anyone keeps it: the body
        binds to the header (else a copied header with a junk body would squat its hash), the
        header passes the engine's parent-free rules and is no equivocation.  Returns the author."""
        header = block.header
        self._check_binding(block)
        author = self.engine.check_header_standalone(header, self._view, now_s)
        self._check_height_slot(header, author)
        return author

    def _check_body(self, block, parent) -> None:
        """Header rules and body binding: cheap, no public-key recovery."""
        header = block.header
        bh = header.hash
        try:
            self._vm_class.validate_header(header, parent)
        except ValidationError as exc:
            raise InvalidHeader(str(exc).splitlines()[0], block_hash=bh) from None
        self._check_binding(block)

    def _check_binding(self, block) -> None:
        """No uncles, the transaction root commits to the body, chain id of every transaction."""
        header = block.header
        bh = header.hash
        if block.uncles or header.uncles_hash != EMPTY_UNCLE_HASH:
            raise UnclesNotAllowed("uncles are not used on this chain", block_hash=bh)
        tx_root, _ = make_trie_root_and_nodes(block.transactions)
        if tx_root != header.transaction_root:
            raise BadTransactionRoot("transaction_root does not match the block body", block_hash=bh)
        for i, tx in enumerate(block.transactions):
            cid = tx_chain_id(tx)
            if cid != self.chain_id:
                raise BadChainIdInBlock(
                    f"transaction {i} (0x{tx.hash.hex()}) signed for chain id {cid}, not {self.chain_id}",
                    field=f"transactions[{i}].chain_id",
                    block_hash=bh,
                )

    @staticmethod
    def _check_tx_signatures(block) -> None:
        bh = block.header.hash
        for i, tx in enumerate(block.transactions):
            try:
                tx_sender(tx)
            except Exception as exc:
                raise BadBlockTransaction(
                    f"transaction {i}: bad signature ({type(exc).__name__})",
                    field=f"transactions[{i}].signature",
                    block_hash=bh,
                ) from None

    def _check_no_ejected_sender(self, block) -> None:
        """Rule ``revoked_sender``: no transaction of a robot revoked as a whole in a block
        stamped at or after its revocation time (judged by the installed list)."""
        if not self._ejects_anyone():
            return
        header = block.header
        i = _ejected_sender_index(block.transactions, header.timestamp, self.revocations)
        if i is not None:
            tx = block.transactions[i]
            raise RevokedSender(
                f"transaction {i} (0x{tx.hash.hex()}) is from 0x{tx.sender.hex()}, revoked as a whole from "
                f"{self.revocations.revoked_from(tx.sender, ALL_SERIALS)} s (list v{self.revocations.version}); "
                f"the block is stamped {header.timestamp}",
                field=f"transactions[{i}]",
                block_hash=header.hash,
            )

    def _ejects_anyone(self) -> bool:
        return self.revocations is not None and self.revocations.ejects_anyone

    def _carries_ejected_sender(self, header, rl) -> bool:
        """Whether a stored block breaks ``revoked_sender`` under a newly installed list."""
        return rl.ejects_anyone and _ejected_sender_index(self._block_txs(header.hash), header.timestamp, rl) is not None

    def _child_header(self, parent, fields, gas_limit: int):
        """A child of ``parent`` with the engine's fields (from a template or a received header)."""
        return self._vm_class.create_header_from_parent(
            parent,
            timestamp=fields.timestamp,
            difficulty=fields.difficulty,
            coinbase=fields.coinbase,
            gas_limit=gas_limit,
            extra_data=fields.extra_data,
            mix_hash=fields.mix_hash,
            nonce=fields.nonce,
        )

    def _run_vm(self, block, parent) -> ExecOutcome:
        h = block.header
        base = self._child_header(parent, h, gas_limit=h.gas_limit)
        vm = self._chain.get_vm(base)
        self._kv.start()
        error = None
        try:
            res = vm.import_block(block).block.header
        except ValidationError as exc:
            error = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        except Exception as exc:  # an EVM/py-evm failure must not take the robot down
            error = f"{type(exc).__name__}: {exc}"
        finally:
            writes = self._kv.stop()
        if error is not None:
            return ExecOutcome(error=error)
        return ExecOutcome(
            state_root=res.state_root,
            receipt_root=res.receipt_root,
            gas_used=res.gas_used,
            bloom=res.bloom,
            transaction_root=res.transaction_root,
            writes=tuple(sorted(writes.items())),
        )

    def _apply_cached(self, outcome: ExecOutcome, bh: bytes) -> None:
        if self.check_cached_nodes:
            for k, v in outcome.writes:
                if len(k) != 32 or keccak_bytes(v) != k:
                    raise InvalidExecution("cached execution write is not content-addressed", block_hash=bh)
        self._kv.kv_store.update(outcome.writes)

    def _execute(self, block, parent, outcome: Optional[ExecOutcome] = None) -> bool:
        """Execute (or use the cached ``outcome``) and compare with the header; returns hit."""
        h = block.header
        bh = h.hash
        cache = self.exec_cache
        hit = outcome is not None
        t0 = _stage_clock()
        try:
            if hit:
                if outcome.error is None:
                    self._apply_cached(outcome, bh)
            else:
                outcome = self._run_vm(block, parent)
                if cache is not None:
                    cache.put(parent.state_root, bh, outcome)
        finally:
            self.exec_cpu_s += _stage_clock() - t0
        if outcome.error is not None:
            raise InvalidExecution(outcome.error, block_hash=bh)
        if outcome.state_root != h.state_root:
            raise InvalidStateRoot(
                f"header claims 0x{h.state_root.hex()}, execution gives 0x{outcome.state_root.hex()}",
                block_hash=bh,
            )
        for name in ("receipt_root", "gas_used", "bloom"):
            if getattr(outcome, name) != getattr(h, name):
                raise InvalidReceipts(
                    f"{name}: header {getattr(h, name)!r} != execution {getattr(outcome, name)!r}",
                    field=name,
                    block_hash=bh,
                )
        if h.state_root != BLANK_ROOT_HASH and not self._db.exists(h.state_root):
            raise InvalidStateRoot("state root node missing after execution", block_hash=bh)
        return hit

    def import_block(self, raw: bytes, now_s) -> ImportResult:
        """Validate, execute and persist a block received as raw RLP (see module doc)."""
        t0 = _stage_clock()
        try:
            block = decode_block(raw, self.max_block_bytes)
            header = block.header
            bh = header.hash
            if self.has_block(bh):
                return ImportResult(block_hash=bh, number=header.block_number, known=True)
            parent = self.get_header(header.parent_hash)
            if parent is None:
                author = self._check_orphan(block, now_s)
                raise UnknownParent(
                    f"parent 0x{header.parent_hash.hex()} of #{header.block_number} not known",
                    parent_hash=header.parent_hash,
                    number=header.block_number,
                    author=author,
                    block_hash=bh,
                )
            if parent.hash in self._revoked_out:
                raise RevokedCertificate(
                    f"parent 0x{parent.hash.hex()} was sealed under a revoked certificate "
                    "(or descends from such a block)",
                    block_hash=bh,
                )
            cached = None
            if self.exec_cache is not None:
                cached = self.exec_cache.get(parent.state_root, bh)
            self._check_body(block, parent)
            author = self.engine.verify(header, parent, self._view, now_s)
            self._check_height_slot(header, author)
            # With a successful cached execution of exactly this body (the transaction root
            # was just checked, and the block hash commits to it) the senders were already
            # recovered by that execution; chain ids were still checked by this robot.
            if cached is None or cached.error is not None or self._ejects_anyone():
                self._check_tx_signatures(block)
            self._check_no_ejected_sender(block)
        except BlockRejected as exc:
            self._reject(exc)
            raise
        finally:
            self.verify_cpu_s += _stage_clock() - t0
        try:
            hit = self._execute(block, parent, cached)
        except BlockRejected as exc:
            self._reject(exc)
            raise
        if hit:
            self.exec_cache_hits += 1
        result = self._persist(block, bytes(raw), exec_cached=hit,
                               timely=self.engine.is_timely(header, now_s))
        self.blocks_imported += 1
        return result

    # -- persisting / fork choice --------------------------------------------------------
    def _force_head(self, header) -> Tuple[Tuple[bytes, ...], Tuple[bytes, ...]]:
        with self._db.atomic_batch() as db:
            new_h, old_h = ChainDB._set_as_canonical_chain_head(db, header, GENESIS_PARENT_HASH)
            for hh in new_h:
                for idx, txh in enumerate(ChainDB._get_block_transaction_hashes(db, hh)):
                    ChainDB._add_transaction_to_canonical_chain(db, txh, hh, idx)
        return tuple(x.hash for x in new_h), tuple(x.hash for x in old_h)

    def fork_key(self, header, score: Optional[int] = None) -> Tuple[int, int, int]:
        """Fork choice, bigger is better: total difficulty, then the engine's tie-break
        (lower wins; no author can choose it), then the lower hash."""
        score = self.score(header.hash) if score is None else score
        return fork_choice_key(score, header.hash, self.engine.tie_break(header))

    def _takes_head(self, header, prev_head, timely: bool) -> Tuple[bool, bool]:
        """(wins fork choice, becomes head).  A late block that wins is kept beside the head
        when the head came in time and the late block is not higher: publishing a
        back-dated block late cannot orphan a tip the robot already holds.  A late block
        still takes a head that itself came late (a robot syncing old blocks reaches the
        swarm's head) and a lower head (old blocks with descendants are fine)."""
        score = self.score(header.parent_hash) + header.difficulty  # py-evm's score rule
        if self.fork_key(header, score) <= self.fork_key(prev_head):
            return False, False
        protected = prev_head.hash not in self._late
        return True, timely or not protected or header.block_number > prev_head.block_number

    def _reopen_gaps_above_head(self, number: int) -> None:
        """py-evm marks the number of every block it persists as held in its chain gaps, head
        or not; a side block above the head (a longer chain of less total difficulty: PoA's
        out-of-turn blocks, PoI's priorities) leaves numbers marked held with no canonical
        block, and the next block persisted at such a number fails in py-evm's gap check
        (HeaderNotFound: one valid side block crashed the robot). Mark them missing again."""
        head_number = self._chaindb.get_canonical_head().block_number
        if number <= head_number:
            return
        cls = type(self._chaindb)
        with self._db.atomic_batch() as db:
            for key, read in ((SchemaV1.make_chain_gaps_lookup_key(), cls._get_chain_gaps),
                              (SchemaV1.make_header_chain_gaps_lookup_key(), cls._get_header_chain_gaps)):
                gaps = before = read(db)
                for n in range(head_number + 1, number + 1):
                    gaps = reopen_gap(n, gaps)
                if gaps != before:
                    db.set(key, rlp.encode(gaps, sedes=chain_gaps))

    def _store_beside_head(self, block) -> None:
        """Persist a block without making it canonical: header and score, as py-evm stores
        any side block (its state and transactions were written by execution)."""
        header = block.header
        cls = type(self._chaindb)
        with self._db.atomic_batch() as db:
            db.set(header.hash, rlp.encode(header))
            cls._set_hash_scores_to_db(db, header, cls._get_score(db, header.parent_hash))

    def _remember_late(self, block_hash: bytes) -> None:
        self._late[block_hash] = None
        if len(self._late) > 4096:
            self._late.popitem(last=False)

    def _persist(self, block, raw: bytes, exec_cached: bool = False, *, timely: bool = True) -> ImportResult:
        header = block.header
        bh = header.hash
        parent_hash = header.parent_hash
        siblings = self._children.get(parent_hash, 0)
        if siblings:
            self.forks_seen += 1
        self._children[parent_hash] = siblings + 1

        prev_head = self.head
        wins, takes = self._takes_head(header, prev_head, timely)
        if wins and not takes:
            self._store_beside_head(block)
            new_hashes, old_hashes = (), ()
            self.late_heads_refused += 1
        else:
            new_hashes, old_hashes = self._chaindb.persist_block(block)
            new_hashes, old_hashes = tuple(new_hashes), tuple(old_hashes)
            if takes and not new_hashes:  # equal score: py-evm keeps the old head
                new_hashes, old_hashes = self._force_head(header)
            if not new_hashes:
                self._reopen_gaps_above_head(header.block_number)
        if not timely:
            self.late_blocks += 1
            self._remember_late(bh)
        self._index_stored(header)
        self._tips.discard(parent_hash)
        self._tips.add(bh)
        self._headers[bh] = header
        self._remember_raw(bh, raw)

        lost: Tuple[TransactionRejected, ...] = ()
        if new_hashes:
            lost = self._on_head_change(block, new_hashes, old_hashes)
        return ImportResult(
            block_hash=bh,
            number=header.block_number,
            new_canonical=new_hashes,
            old_canonical=old_hashes,
            reorg=bool(old_hashes),
            exec_cached=exec_cached,
            late=not timely,
            lost_transactions=lost,
        )

    def _block_txs(self, block_hash: bytes, known_block=None):
        if known_block is not None and known_block.hash == block_hash:
            return known_block.transactions
        raw = self._raw.get(block_hash)
        if raw is not None:  # decoded already in this process, most likely (decode_block)
            return decode_block(raw, len(raw)).transactions
        return self._chain.get_block_by_hash(block_hash).transactions

    def _on_head_change(self, block, new_hashes, old_hashes) -> Tuple[TransactionRejected, ...]:
        """Pool bookkeeping after the head moved; returns (and counts) what was lost."""
        included = set()
        for nh in new_hashes:
            for tx in self._block_txs(nh, block):
                included.add(tx.hash)
                self.mempool.remove(tx.hash)
        lost: List[TransactionRejected] = []
        if old_hashes:
            self.reorgs += 1
            self.orphaned_blocks += len(old_hashes)
            self.max_reorg_depth = max(self.max_reorg_depth, len(old_hashes))
            for oh in old_hashes:
                for tx in self._block_txs(oh):
                    if tx.hash not in included:
                        lost.extend(self._requeue_tx(tx))
        lost.extend(self._drop_superseded())
        for exc in lost:
            self._count_lost(exc)
        return tuple(lost)

    # -- status --------------------------------------------------------------------------
    def tip_hashes(self) -> List[bytes]:
        """Stored blocks without a stored child, sorted."""
        return sorted(self._tips)

    def canonical_authors(self) -> Dict[bytes, int]:
        """Canonical blocks (genesis excluded) per author, from the head back."""
        counts: Dict[bytes, int] = {}
        header = self.head
        while header.block_number > 0:
            author = self.engine.author(header)
            counts[author] = counts.get(author, 0) + 1
            header = self.get_header(header.parent_hash)
        return dict(sorted(counts.items()))

    def status(self) -> ChainStatus:
        head = self.head
        return ChainStatus(
            height=head.block_number,
            head_hash="0x" + head.hash.hex(),
            forks_seen=self.forks_seen,
            reorgs=self.reorgs,
            max_reorg_depth=self.max_reorg_depth,
            orphaned_blocks=self.orphaned_blocks,
            rejected_by_rule=dict(sorted(self.rejected_by_rule.items())),
            mempool_size=len(self.mempool),
            blocks_sealed_by_me=self.blocks_sealed_by_me,
            seal_cpu_s=self.seal_cpu_s,
            verify_cpu_s=self.verify_cpu_s,
            build_cpu_s=self.build_cpu_s,
            exec_cpu_s=self.exec_cpu_s,
            blocks_imported=self.blocks_imported,
            exec_cache_hits=self.exec_cache_hits,
            txs_accepted=self.txs_accepted,
            tx_rejected_by_rule=dict(sorted(self.tx_rejected_by_rule.items())),
            head_timestamp=head.timestamp,
            engine=self.engine.name,
            deferred_by_rule=dict(sorted(self.deferred_by_rule.items())),
            equivocations=self.equivocations,
            equivocators=len(self.evidence),
            late_blocks=self.late_blocks,
            late_heads_refused=self.late_heads_refused,
            txs_lost_by_rule=dict(sorted(self.txs_lost_by_rule.items())),
        )

    def __repr__(self) -> str:
        return f"RobotChain({self.name or '?'}, {self.engine.name}, height={self.height})"

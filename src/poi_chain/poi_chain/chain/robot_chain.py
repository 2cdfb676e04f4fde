"""The robot chain: one robot's own py-evm database, a consensus engine and a mempool, put
together from one mixin per concern.  Each mixin owns the attributes its ``_init_*`` sets;
this class owns the configuration and the py-evm objects every mixin reads."""
from __future__ import annotations

from typing import Optional, Union

from eth.chains.base import Chain
from eth.db.atomic import AtomicDB
from eth.db.chain import ChainDB
from eth.vm.chain_context import ChainContext

from ..engines.base import ConsensusEngine
from ..execcache import ExecutionCache, RecordingMemoryDB
from ..genesis import Genesis, GenesisConfig, build_genesis, decode_genesis_extra, genesis_chain_id, genesis_digest
from .decode import DEFAULT_MAX_BLOCK_BYTES, DEFAULT_MAX_TX_BYTES
from .equivocation import EquivocationGuard
from .evm import make_vm_class
from .execution import BlockExecutor
from .forkchoice import ForkChoice
from .produce import BlockProducer
from .reader import ChainReader, _View
from .results import ChainStatus
from .revocation import ChainRevocation
from .stats import ChainStats
from .txpool import ChainTxPool
from .validator import BlockValidator


class RobotChain(ChainReader, ChainTxPool, BlockProducer, BlockValidator, BlockExecutor, EquivocationGuard,
                 ForkChoice, ChainRevocation):
    """One robot's chain.  Timestamps are simulated seconds handed in as ``now_s``; nothing
    here reads the wall clock (the stage seconds in ``stats`` are statistics only)."""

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
        #: counters for status reports and benchmarks (never read by the protocol)
        self.stats = ChainStats()
        self._init_reader()
        self._init_txpool(mempool_max)
        self._init_producer()
        self._init_equivocation()
        self._init_forkchoice(self.genesis_hash)
        self._init_revocation()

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

    def status(self) -> ChainStatus:
        head = self.head
        st = self.stats
        return ChainStatus(
            height=head.block_number,
            head_hash="0x" + head.hash.hex(),
            forks_seen=st.forks_seen,
            reorgs=st.reorgs,
            max_reorg_depth=st.max_reorg_depth,
            orphaned_blocks=st.orphaned_blocks,
            rejected_by_rule=dict(sorted(st.rejected_by_rule.items())),
            mempool_size=len(self.mempool),
            blocks_sealed_by_me=st.blocks_sealed_by_me,
            seal_cpu_s=st.seal_cpu_s,
            verify_cpu_s=st.verify_cpu_s,
            build_cpu_s=st.build_cpu_s,
            exec_cpu_s=st.exec_cpu_s,
            blocks_imported=st.blocks_imported,
            exec_cache_hits=st.exec_cache_hits,
            txs_accepted=st.txs_accepted,
            tx_rejected_by_rule=dict(sorted(st.tx_rejected_by_rule.items())),
            head_timestamp=head.timestamp,
            engine=self.engine.name,
            deferred_by_rule=dict(sorted(st.deferred_by_rule.items())),
            equivocations=st.equivocations,
            equivocators=len(self.evidence),
            late_blocks=st.late_blocks,
            late_heads_refused=st.late_heads_refused,
            txs_lost_by_rule=dict(sorted(st.txs_lost_by_rule.items())),
        )

    def __repr__(self) -> str:
        return f"RobotChain({self.name or '?'}, {self.engine.name}, height={self.height})"

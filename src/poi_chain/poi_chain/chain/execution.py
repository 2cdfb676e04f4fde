"""Executing a received block (step 5 of the import): run it in py-evm on its parent's state,
or apply a shared :class:`~poi_chain.execcache.ExecutionCache` outcome of exactly this block
on this parent state, then compare state root, receipt root, gas used and bloom with the
header."""
from __future__ import annotations

from typing import Optional

from eth.constants import BLANK_ROOT_HASH
from eth_utils import ValidationError

from ..crypto import keccak_bytes
from ..errors import InvalidExecution, InvalidReceipts, InvalidStateRoot
from ..execcache import ExecOutcome
from .stats import stage_clock


def executed_outcome(header, writes) -> ExecOutcome:
    """What executing a block gave (its header as py-evm completed it, the database writes):
    the entry a robot shares through the execution cache."""
    return ExecOutcome(
        state_root=header.state_root,
        receipt_root=header.receipt_root,
        gas_used=header.gas_used,
        bloom=header.bloom,
        transaction_root=header.transaction_root,
        writes=tuple(sorted(writes.items())),
    )


class BlockExecutor:
    """Execution for a :class:`~poi_chain.chain.RobotChain` (its ``_chain``, ``_kv`` and
    ``exec_cache``); holds no state of its own."""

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
        return executed_outcome(res, writes)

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
        t0 = stage_clock()
        try:
            if hit:
                if outcome.error is None:
                    self._apply_cached(outcome, bh)
            else:
                outcome = self._run_vm(block, parent)
                if cache is not None:
                    cache.put(parent.state_root, bh, outcome)
        finally:
            self.stats.exec_cpu_s += stage_clock() - t0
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

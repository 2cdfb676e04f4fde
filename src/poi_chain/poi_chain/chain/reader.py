"""State queries: headers and blocks by hash, the head, account state and read-only contract
calls.  Reads only; the one cache it fills (recent headers and raw blocks, bounded) changes
no answer."""
from __future__ import annotations

from collections import OrderedDict
from typing import Dict, List, Optional, Tuple

import rlp
from eth.constants import ZERO_ADDRESS
from eth.exceptions import HeaderNotFound
from eth.vm.spoof import SpoofTransaction
from eth_utils import ValidationError

from ..errors import ChainError
from .decode import decode_block
from .evm import HEAD_KEY


class ViewCallFailed(ChainError):
    """A read-only contract call reverted or ran out of gas."""


class _View:
    """ChainView handed to the engine."""

    def __init__(self, chain: "ChainReader") -> None:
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


class ChainReader:
    """Queries of a :class:`~poi_chain.chain.RobotChain`.  Uses the py-evm objects the chain
    owns (``_chain``, ``_chaindb``, ``_db``, ``_vm_class``) and owns the bounded caches
    ``_headers`` and ``_raw`` and the head state ``_head_state``."""

    def _init_reader(self) -> None:
        self._headers: "OrderedDict[bytes, object]" = OrderedDict()
        self._raw: "OrderedDict[bytes, bytes]" = OrderedDict()
        self._head_state = None  # (head hash, state)

    @property
    def view(self) -> _View:
        return self._view

    @property
    def vm_class(self):
        return self._vm_class

    @property
    def head(self):
        h = self.get_header(self._db[HEAD_KEY])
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

    def view_call(self, to: bytes, data: bytes, *, sender: bytes = ZERO_ADDRESS, gas: int = 10_000_000,
                  at_hash: Optional[bytes] = None) -> bytes:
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

    def _block_txs(self, block_hash: bytes, known_block=None):
        if known_block is not None and known_block.hash == block_hash:
            return known_block.transactions
        raw = self._raw.get(block_hash)
        if raw is not None:  # decoded already in this process, most likely (decode_block)
            return decode_block(raw, len(raw)).transactions
        return self._chain.get_block_by_hash(block_hash).transactions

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

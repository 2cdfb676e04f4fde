"""Strict decoding of received bytes: blocks (plain py-evm ``LondonBlock`` sedes) and
transactions, each with a typed error, each memoised by the exact bytes because in a composed
run every robot decodes the same payloads."""
from __future__ import annotations

from functools import lru_cache

import rlp
from eth.vm.forks.london.blocks import LondonBlock, LondonBlockHeader
from eth_utils import keccak

from .. import wire
from ..errors import BlockTooLarge, MalformedPayload, MalformedRLP, MalformedTransaction, TransactionRejected

DEFAULT_MAX_BLOCK_BYTES = 128 * 1024


DEFAULT_MAX_TX_BYTES = 16 * 1024

_TX_BUILDER = LondonBlock.get_transaction_builder()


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

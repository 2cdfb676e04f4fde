"""Typed rejections of blocks and transactions.

Every rule a robot applies to a received block has its own exception class with a short,
stable snake_case ``rule`` string (used as the key of ``ChainStatus.rejected_by_rule`` and in
logs/metrics).  All block rejections subclass :class:`BlockRejected`; all transaction
rejections subclass :class:`TransactionRejected`.  Both carry ``rule``, ``field`` (the header
or transaction field that broke the rule, or None) and ``block_hash`` / ``tx_hash`` (hex with
0x prefix, or None when the payload did not even decode), and their message names all three.
"""
from __future__ import annotations

from typing import Optional, Union

__all__ = [
    "ChainError",
    "MalformedPayload",
    "BlockRejected",
    "MalformedRLP",
    "BlockTooLarge",
    "UnknownParent",
    "InvalidHeader",
    "BadExtraData",
    "BadVanity",
    "BadSeal",
    "WrongAuthor",
    "BadCertificate",
    "ExpiredCertificate",
    "RevokedCertificate",
    "RevokedSender",
    "NoCertificate",
    "FutureTimestamp",
    "TimestampTooEarly",
    "SignerLimit",
    "WrongDifficulty",
    "PowTargetNotMet",
    "NotASigner",
    "Equivocation",
    "TooManySiblings",
    "UnclesNotAllowed",
    "BadTransactionRoot",
    "BadBlockTransaction",
    "BadChainIdInBlock",
    "InvalidExecution",
    "InvalidStateRoot",
    "InvalidReceipts",
    "TransactionRejected",
    "MalformedTransaction",
    "TransactionTooLarge",
    "BadTransactionSignature",
    "BadChainIdTx",
    "StaleNonce",
    "NonceGap",
    "MempoolFull",
    "TxGasTooHigh",
    "RequeueFailed",
    "BLOCK_RULES",
    "DEFERRED_RULES",
    "TX_RULES",
    "to_hex",
]


def to_hex(value: Union[bytes, str, None]) -> Optional[str]:
    if value is None:
        return None
    if isinstance(value, str):
        return value if value.startswith("0x") else "0x" + value
    return "0x" + bytes(value).hex()


class ChainError(Exception):
    """Base of everything this package raises on purpose."""


class MalformedPayload(ChainError):
    """Hostile bytes of the wrong RLP shape, refused before any recursive decoding.

    Raised by :mod:`poi_chain.wire`; each entry point re-raises it as its own typed
    rejection.  ``what`` names the message kind, ``offset`` the byte where the walk stopped.
    """

    rule = "malformed_payload"

    def __init__(self, what: str, reason: str, *, offset: Optional[int] = None) -> None:
        self.what = what
        self.reason = reason
        self.offset = offset
        where = "" if offset is None else f" at byte {offset}"
        super().__init__(f"malformed {what}{where}: {reason}")


class BlockRejected(ChainError):
    """A block broke rule ``rule`` (see subclasses); nothing of it was persisted."""

    rule = "block_rejected"
    default_field: Optional[str] = None

    def __init__(
        self,
        detail: str = "",
        *,
        field: Optional[str] = None,
        block_hash: Union[bytes, str, None] = None,
    ) -> None:
        self.field = field if field is not None else self.default_field
        self.block_hash = to_hex(block_hash)
        self.detail = detail
        super().__init__(
            f"block rejected [rule={self.rule}, field={self.field}, "
            f"block={self.block_hash}]: {detail}"
        )


# -- transport / structure -----------------------------------------------------------------
class MalformedRLP(BlockRejected):
    rule = "malformed_rlp"


class BlockTooLarge(BlockRejected):
    rule = "too_large"


class UnknownParent(BlockRejected):
    """The parent is not in this robot's database (gossip keeps such blocks as orphans)."""

    rule = "unknown_parent"
    default_field = "parent_hash"

    def __init__(self, detail: str = "", *, parent_hash: bytes = b"", number: int = 0,
                 author: Optional[bytes] = None, **kw):
        self.parent_hash = bytes(parent_hash)
        self.number = number
        #: the header's authenticated author (seal/certificate or PoW target checked)
        self.author = author
        super().__init__(detail, **kw)


class InvalidHeader(BlockRejected):
    """py-evm's own header rules (number, gas limit, base fee, timestamp > parent, ...)."""

    rule = "invalid_header"


class BadExtraData(BlockRejected):
    rule = "bad_extra_data"
    default_field = "extra_data"


class BadVanity(BadExtraData):
    """The 32 vanity bytes are not the engine's fixed value (free bytes would let an author
    grind its block hash)."""

    rule = "bad_vanity"


class UnclesNotAllowed(BlockRejected):
    rule = "uncles_not_allowed"
    default_field = "uncles_hash"


# -- seal / identity -----------------------------------------------------------------------
class BadSeal(BlockRejected):
    rule = "bad_seal"
    default_field = "extra_data"


class WrongAuthor(BlockRejected):
    """The key that sealed the block is not the one the block claims (coinbase/certificate)."""

    rule = "wrong_author"
    default_field = "coinbase"


class BadCertificate(BlockRejected):
    rule = "bad_certificate"
    default_field = "extra_data"


class ExpiredCertificate(BadCertificate):
    rule = "expired_certificate"


class RevokedCertificate(BadCertificate):
    rule = "revoked_certificate"


class NoCertificate(BadCertificate):
    rule = "no_certificate"


class NotASigner(BlockRejected):
    rule = "not_a_signer"
    default_field = "extra_data"


class Equivocation(BlockRejected):
    """A second block by the same authenticated signer at the same height (evidence kept)."""

    rule = "equivocation"
    default_field = "extra_data"


class TooManySiblings(BlockRejected):
    """The per-height bound on stored blocks (side-block storage) is reached."""

    rule = "too_many_siblings"
    default_field = "number"


class PowTargetNotMet(BlockRejected):
    rule = "pow_target"
    default_field = "nonce"


# -- timing / fork-choice fields -----------------------------------------------------------
class FutureTimestamp(BlockRejected):
    rule = "future_timestamp"
    default_field = "timestamp"


class TimestampTooEarly(BlockRejected):
    rule = "timestamp_too_early"
    default_field = "timestamp"


class SignerLimit(BlockRejected):
    rule = "signer_limit"
    default_field = "extra_data"


class WrongDifficulty(BlockRejected):
    rule = "wrong_difficulty"
    default_field = "difficulty"


# -- body / execution ----------------------------------------------------------------------
class BadTransactionRoot(BlockRejected):
    rule = "bad_tx_root"
    default_field = "transaction_root"


class BadBlockTransaction(BlockRejected):
    rule = "bad_block_tx"
    default_field = "transactions"


class RevokedSender(BadBlockTransaction):
    """The block, stamped at or after a robot's ejection (revoked as a whole), carries a
    transaction of that robot: an ejected robot's votes stop counting from that time on."""

    rule = "revoked_sender"


class BadChainIdInBlock(BadBlockTransaction):
    rule = "bad_chain_id_tx"


class InvalidExecution(BlockRejected):
    """A transaction could not be applied (nonce, balance, gas) while executing the block."""

    rule = "invalid_execution"
    default_field = "transactions"


class InvalidStateRoot(BlockRejected):
    rule = "invalid_state_root"
    default_field = "state_root"


class InvalidReceipts(BlockRejected):
    rule = "invalid_receipts"
    default_field = "receipt_root"


# -- transactions --------------------------------------------------------------------------
class TransactionRejected(ChainError):
    rule = "tx_rejected"
    default_field: Optional[str] = None

    def __init__(
        self,
        detail: str = "",
        *,
        field: Optional[str] = None,
        tx_hash: Union[bytes, str, None] = None,
    ) -> None:
        self.field = field if field is not None else self.default_field
        self.tx_hash = to_hex(tx_hash)
        self.block_hash = None
        self.detail = detail
        super().__init__(
            f"transaction rejected [rule={self.rule}, field={self.field}, "
            f"tx={self.tx_hash}]: {detail}"
        )


class MalformedTransaction(TransactionRejected):
    rule = "malformed_tx"


class TransactionTooLarge(TransactionRejected):
    rule = "tx_too_large"


class BadTransactionSignature(TransactionRejected):
    rule = "bad_tx_signature"
    default_field = "signature"


class BadChainIdTx(TransactionRejected):
    rule = "bad_chain_id_tx"
    default_field = "chain_id"


class StaleNonce(TransactionRejected):
    rule = "stale_nonce"
    default_field = "nonce"


class NonceGap(TransactionRejected):
    rule = "nonce_gap"
    default_field = "nonce"


class MempoolFull(TransactionRejected):
    rule = "mempool_full"


class TxGasTooHigh(TransactionRejected):
    rule = "tx_gas_too_high"
    default_field = "gas"


class RequeueFailed(TransactionRejected):
    """A transaction of an orphaned block could not go back to the pool for a reason no
    other rule names (the original exception type and message are in the detail)."""

    rule = "requeue_failed"


def _rules(base: type) -> frozenset:
    out = set()
    stack = [base]
    while stack:
        cls = stack.pop()
        out.add(cls.rule)
        stack.extend(cls.__subclasses__())
    return frozenset(out)


BLOCK_RULES = _rules(BlockRejected)
#: rules that say "not yet", not "invalid": the block may import later (counted apart from
#: rejections, as ``deferred_blocks``)
DEFERRED_RULES = frozenset({UnknownParent.rule, FutureTimestamp.rule})
TX_RULES = _rules(TransactionRejected)

"""Shape guard for hostile RLP: reject a payload of the wrong structure before decoding it.

pyrlp decodes and encodes recursively, and py-evm (via py_ecc) raises Python's recursion
limit to 100000, so a packet of a few thousand nested lists overflows the C stack and kills
the process (SIGSEGV) when the block hash is computed; its Rust backend (rusty-rlp, which
the lock installs) recurses too and segfaults at about 100000 levels.  Every decoder that sees radio,
topic or service bytes therefore calls :func:`check_shape` (or :func:`check_transaction`)
first.  The guard walks only the length prefixes, iteratively (an explicit stack, no
recursion), visits each byte at most twice (once more inside an embedded typed
transaction), and checks:

* total size (``max_bytes``), nesting depth (``max_depth``), number of items (``max_items``);
* the expected shape of the message kind: which items are byte strings and which are lists,
  and how many items each list holds (:class:`Fields`, :class:`ListOf`);
* that every length prefix stays inside its enclosing list and the payload has no trailing
  bytes, with the canonical-prefix rules of strict RLP.

Decoding itself stays with the ``rlp`` library and py-evm's sedes; field contents (byte
lengths, integer ranges) are their job.  A failure raises
:class:`poi_chain.errors.MalformedPayload`, which each entry point turns into its own typed
rejection (``malformed_rlp``, ``malformed_tx``, ``malformed_get_blocks``, ...).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, List, Optional, Tuple

from .errors import MalformedPayload

__all__ = [
    "Shape",
    "Bytes",
    "Fields",
    "ListOf",
    "Either",
    "BYTES",
    "DEFAULT_MAX_DEPTH",
    "DEFAULT_MAX_ITEMS",
    "MAX_BLOCK_TRANSACTIONS",
    "MAX_BLOCKS_PER_REPLY",
    "HEADER_SHAPE",
    "LEGACY_TX_SHAPE",
    "TYPED_TX_SHAPES",
    "BLOCK_SHAPE",
    "GET_BLOCKS_SHAPE",
    "MAX_GET_BLOCKS_BYTES",
    "BLOCKS_SHAPE",
    "check_shape",
    "check_transaction",
    "check_block",
    "block_header_span",
]

#: Deeper than any message of this project (the deepest, an access list inside a typed
#: transaction inside a block, is 5 levels including the embedding).
DEFAULT_MAX_DEPTH = 8
#: Item budget of one payload: 1024 typed transactions of 13 items plus access-list items
#: of >= 21 bytes in a 128 KB block stay under it.
DEFAULT_MAX_ITEMS = 32768
#: Transactions in one block: a 16 M gas block holds at most 761 (21000 gas each).
MAX_BLOCK_TRANSACTIONS = 1024
#: Blocks in one KIND_BLOCKS reply (robots ask for ``Gossip.request_batch`` = 16).
MAX_BLOCKS_PER_REPLY = 64

_SHORT_STRING = 0x80
_LONG_STRING = 0xB8
_SHORT_LIST = 0xC0
_LONG_LIST = 0xF8


# ---------------------------------------------------------------------------------------
# shapes
# ---------------------------------------------------------------------------------------
class Shape:
    """What one RLP item must look like.

    ``list_shape`` is the shape to use when the item is a list (None: a list is wrong here);
    ``accepts_bytes`` says whether a byte string is allowed; ``check_bytes`` may look inside
    a byte string that embeds another encoding (a typed transaction in a block).
    """

    name = "item"
    accepts_bytes = False

    @property
    def list_shape(self) -> Optional["Shape"]:
        return None

    def check_bytes(self, data: bytes, start: int, end: int, budget: "_Budget") -> None:
        return None

    # list shapes override these two
    def child(self, index: int) -> "Shape":  # pragma: no cover - only list shapes are asked
        raise NotImplementedError

    def check_count(self, count: int) -> Optional[str]:  # pragma: no cover
        raise NotImplementedError


@dataclass(frozen=True)
class Bytes(Shape):
    """A byte string (never a list) of ``length`` bytes if given; ``embedded`` checks an
    encoding carried inside it."""

    name: str = "bytes"
    embedded: Optional[Callable[[bytes, int, int, "_Budget"], None]] = None
    length: Optional[int] = None
    accepts_bytes = True

    def check_bytes(self, data: bytes, start: int, end: int, budget: "_Budget") -> None:
        if self.length is not None and end - start != self.length:
            raise _ShapeError(f"{self.name} is {end - start} bytes, expected {self.length}", start)
        if self.embedded is not None:
            self.embedded(data, start, end, budget)


BYTES = Bytes()


class _ListShape(Shape):
    @property
    def list_shape(self) -> Optional[Shape]:
        return self


class Fields(_ListShape):
    """A list of exactly ``len(items)`` items, item ``i`` of shape ``items[i]``."""

    def __init__(self, name: str, *items: Shape) -> None:
        self.name = name
        self.items: Tuple[Shape, ...] = tuple(items)

    def child(self, index: int) -> Shape:
        if index >= len(self.items):
            raise _ShapeError(f"{self.name} has more than {len(self.items)} items")
        return self.items[index]

    def check_count(self, count: int) -> Optional[str]:
        if count != len(self.items):
            return f"{self.name} has {count} items, expected {len(self.items)}"
        return None


class _Payload(Fields):
    """The whole input: exactly one item."""

    def __init__(self, item: Shape) -> None:
        super().__init__("payload", item)

    def child(self, index: int) -> Shape:
        if index >= 1:
            raise _ShapeError("trailing bytes after the payload")
        return self.items[0]


class ListOf(_ListShape):
    """A list of ``min_len`` .. ``max_len`` items, all of shape ``item``."""

    def __init__(self, name: str, item: Shape, *, max_len: int, min_len: int = 0) -> None:
        self.name = name
        self.item = item
        self.min_len = int(min_len)
        self.max_len = int(max_len)

    def child(self, index: int) -> Shape:
        if index >= self.max_len:
            raise _ShapeError(f"{self.name} has more than {self.max_len} items")
        return self.item

    def check_count(self, count: int) -> Optional[str]:
        if count < self.min_len:
            return f"{self.name} has {count} items, expected at least {self.min_len}"
        return None


class Either(Shape):
    """A byte string of shape ``as_bytes`` or a list of shape ``as_list``."""

    def __init__(self, name: str, as_bytes: Bytes, as_list: Shape) -> None:
        self.name = name
        self._bytes = as_bytes
        self._list = as_list
        self.accepts_bytes = True

    @property
    def list_shape(self) -> Optional[Shape]:
        return self._list

    def check_bytes(self, data: bytes, start: int, end: int, budget: "_Budget") -> None:
        self._bytes.check_bytes(data, start, end, budget)


class _ShapeError(Exception):
    """Internal: carries a reason up to :func:`check_shape`, which adds kind and offset."""

    def __init__(self, reason: str, offset: Optional[int] = None) -> None:
        self.reason = reason
        self.offset = offset
        super().__init__(reason)


class _Budget:
    def __init__(self, max_items: int, max_depth: int) -> None:
        self.items_left = max_items
        self.max_items = max_items
        self.max_depth = max_depth

    def take_item(self, offset: int) -> None:
        self.items_left -= 1
        if self.items_left < 0:
            raise _ShapeError(f"more than {self.max_items} RLP items", offset)


# ---------------------------------------------------------------------------------------
# the walk
# ---------------------------------------------------------------------------------------
def _prefix(data: bytes, pos: int, limit: int) -> Tuple[bool, int, int]:
    """(is_list, payload_start, payload_end) of the item at ``pos``, inside ``[pos, limit)``."""
    if pos >= limit:
        raise _ShapeError("truncated item", pos)
    b0 = data[pos]
    if b0 < _SHORT_STRING:
        return False, pos, pos + 1
    if b0 < _LONG_STRING:
        start, length = pos + 1, b0 - _SHORT_STRING
        if length == 1 and (start >= limit or data[start] < _SHORT_STRING):
            raise _ShapeError("single byte encoded as a string", pos)
        is_list = False
    elif b0 < _SHORT_LIST:
        start, length = _long_length(data, pos, limit, b0 - _LONG_STRING + 1)
        is_list = False
    elif b0 < _LONG_LIST:
        start, length, is_list = pos + 1, b0 - _SHORT_LIST, True
    else:
        start, length = _long_length(data, pos, limit, b0 - _LONG_LIST + 1)
        is_list = True
    end = start + length
    if end > limit:
        raise _ShapeError(f"item of {length} bytes overruns its container", pos)
    return is_list, start, end


def _long_length(data: bytes, pos: int, limit: int, n_len: int) -> Tuple[int, int]:
    start = pos + 1 + n_len
    if start > limit:
        raise _ShapeError("truncated length prefix", pos)
    if data[pos + 1] == 0:
        raise _ShapeError("length prefix starts with a zero byte", pos)
    length = int.from_bytes(data[pos + 1:start], "big")
    if length < 56:
        raise _ShapeError("long-form prefix for a short item", pos)
    return start, length


def _walk(data: bytes, start: int, end: int, shape: Shape, budget: _Budget) -> None:
    """Check that ``data[start:end]`` is exactly one item of ``shape`` (iteratively)."""
    root = _Payload(shape)
    # each frame: [list shape, next item offset, end offset, items seen]
    stack: List[list] = [[root, start, end, 0]]
    while stack:
        frame = stack[-1]
        shape_here, pos, limit, index = frame
        if pos == limit:
            problem = shape_here.check_count(index)
            if problem is not None:
                raise _ShapeError(problem, pos)
            stack.pop()
            continue
        try:
            child = shape_here.child(index)
        except _ShapeError as exc:
            exc.offset = pos
            raise
        budget.take_item(pos)
        is_list, p_start, p_end = _prefix(data, pos, limit)
        frame[1], frame[3] = p_end, index + 1
        if is_list:
            sub = child.list_shape
            if sub is None:
                raise _ShapeError(f"{shape_here.name} item {index} must be a byte string, got a list", pos)
            if len(stack) > budget.max_depth:
                raise _ShapeError(f"nested deeper than {budget.max_depth} lists", pos)
            stack.append([sub, p_start, p_end, 0])
        else:
            if not child.accepts_bytes:
                raise _ShapeError(f"{shape_here.name} item {index} must be a list, got a byte string", pos)
            child.check_bytes(data, p_start, p_end, budget)


def _as_bytes(data, what: str) -> bytes:
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise MalformedPayload(what, f"payload must be bytes, got {type(data).__name__}")
    return bytes(data)


def check_shape(
    data: bytes,
    shape: Shape,
    *,
    what: str,
    max_bytes: int,
    max_items: int = DEFAULT_MAX_ITEMS,
    max_depth: int = DEFAULT_MAX_DEPTH,
) -> bytes:
    """Raise :class:`MalformedPayload` unless ``data`` is one RLP item of ``shape``.

    ``what`` names the message kind in the error.  Returns ``data`` as ``bytes``.
    """
    data = _as_bytes(data, what)
    if len(data) > max_bytes:
        raise MalformedPayload(what, f"{len(data)} bytes > limit {max_bytes}")
    if not data:
        raise MalformedPayload(what, "empty payload", offset=0)
    try:
        _walk(data, 0, len(data), shape, _Budget(max_items, max_depth))
    except _ShapeError as exc:
        raise MalformedPayload(what, exc.reason, offset=exc.offset) from None
    return data


# ---------------------------------------------------------------------------------------
# py-evm London formats and the gossip messages
# ---------------------------------------------------------------------------------------
# exact lengths here keep an access list at >= 21 bytes per item
_ACCESS_ENTRY = Fields("access list entry", Bytes("address", length=20),
                       ListOf("storage keys", Bytes("storage key", length=32), max_len=DEFAULT_MAX_ITEMS))
_ACCESS_LIST = ListOf("access list", _ACCESS_ENTRY, max_len=DEFAULT_MAX_ITEMS)

#: EIP-155 legacy transaction: nonce, gas_price, gas, to, value, data, v, r, s
LEGACY_TX_SHAPE = Fields("legacy transaction", *([BYTES] * 9))
#: typed transactions London knows, by type byte (EIP-2930 and EIP-1559)
TYPED_TX_SHAPES = {
    1: Fields("access-list transaction", *([BYTES] * 7), _ACCESS_LIST, BYTES, BYTES, BYTES),
    2: Fields("dynamic-fee transaction", *([BYTES] * 8), _ACCESS_LIST, BYTES, BYTES, BYTES),
}


def _typed_tx(data: bytes, start: int, end: int, budget: _Budget) -> None:
    """``type byte || RLP(fields)``: an encoding embedded in a byte string."""
    if start >= end:
        raise _ShapeError("empty typed transaction", start)
    shape = TYPED_TX_SHAPES.get(data[start])
    if shape is None:
        raise _ShapeError(f"unknown transaction type {data[start]}", start)
    _walk(data, start + 1, end, shape, budget)


#: London header (16 fields); 15 (pre-London) passes the guard and is refused by decode_block
HEADER_SHAPE = ListOf("header", BYTES, min_len=15, max_len=16)
_BLOCK_TX = Either("transaction", Bytes("typed transaction", embedded=_typed_tx), LEGACY_TX_SHAPE)
BLOCK_SHAPE = Fields(
    "block",
    HEADER_SHAPE,
    ListOf("transactions", _BLOCK_TX, max_len=MAX_BLOCK_TRANSACTIONS),
    ListOf("uncles", HEADER_SHAPE, max_len=2),
)
#: KIND_GET_BLOCKS: [block_hash, count]
GET_BLOCKS_SHAPE = Fields("get-blocks request", BYTES, BYTES)
#: a 32-byte hash and a count of at most 8 bytes fit in 45 bytes
MAX_GET_BLOCKS_BYTES = 64
#: KIND_BLOCKS: [raw_block, ...] (each raw block is checked again when it is imported)
BLOCKS_SHAPE = ListOf("blocks reply", BYTES, max_len=MAX_BLOCKS_PER_REPLY)


def check_block(data: bytes, *, max_bytes: int) -> bytes:
    """Shape of a raw London block ``[header, transactions, uncles]``."""
    return check_shape(data, BLOCK_SHAPE, what="block", max_bytes=max_bytes)


def block_header_span(data: bytes) -> Tuple[int, int]:
    """``(start, end)`` of the header item of a raw block, prefix included, without walking
    the transactions: the block hash is the keccak of these bytes.  Checks the outer list
    (no trailing bytes) and the header's own shape; the body is checked when the block is
    decoded (``check_block``).  Raises :class:`MalformedPayload`."""
    data = _as_bytes(data, "block")
    if not data:
        raise MalformedPayload("block", "empty payload", offset=0)
    try:
        is_list, header_start, block_end = _prefix(data, 0, len(data))  # the header is item 0
        if not is_list:
            raise _ShapeError("block must be a list, got a byte string", 0)
        if block_end != len(data):
            raise _ShapeError(f"{len(data) - block_end} bytes after the block", block_end)
        is_list, _fields_start, header_end = _prefix(data, header_start, block_end)
        if not is_list:
            raise _ShapeError("block item 0 must be a list, got a byte string", header_start)
        _walk(data, header_start, header_end, HEADER_SHAPE, _Budget(DEFAULT_MAX_ITEMS, DEFAULT_MAX_DEPTH))
    except _ShapeError as exc:
        raise MalformedPayload("block", exc.reason, offset=exc.offset) from None
    return header_start, header_end


def check_transaction(data: bytes, *, max_bytes: int) -> bytes:
    """Shape of a raw transaction: a legacy RLP list, or ``type || RLP(fields)``."""
    data = _as_bytes(data, "transaction")
    if len(data) > max_bytes:
        raise MalformedPayload("transaction", f"{len(data)} bytes > limit {max_bytes}")
    if not data:
        raise MalformedPayload("transaction", "empty payload", offset=0)
    budget = _Budget(DEFAULT_MAX_ITEMS, DEFAULT_MAX_DEPTH)
    try:
        if data[0] >= _SHORT_LIST:
            _walk(data, 0, len(data), LEGACY_TX_SHAPE, budget)
        else:
            _typed_tx(data, 0, len(data), budget)
    except _ShapeError as exc:
        raise MalformedPayload("transaction", exc.reason, offset=exc.offset) from None
    return data

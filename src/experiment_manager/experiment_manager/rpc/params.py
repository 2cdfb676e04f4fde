"""Strict parsing of Ethereum JSON-RPC parameters: every bad value is an :class:`InvalidParams`
naming the parameter, what it got and what it wanted (answered as -32602)."""
from __future__ import annotations

import re
from typing import Any, Optional

__all__ = ["InvalidParams", "quantity", "data", "address", "hash32", "boolean", "BLOCK_TAGS"]

BLOCK_TAGS = ("latest", "earliest", "pending", "safe", "finalized")
#: longest data a parameter may carry (eth_call input): far above the contract's calls
MAX_DATA_BYTES = 64 * 1024
_QUANTITY = re.compile(r"0x[0-9a-fA-F]{1,64}")
_DATA = re.compile(r"0x(?:[0-9a-fA-F]{2})*")


class InvalidParams(ValueError):
    """A parameter is missing, of the wrong type or out of range."""


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def quantity(value: Any, name: str) -> int:
    """A hex quantity (``0x1f``), at most 256 bits."""
    if not isinstance(value, str) or not _QUANTITY.fullmatch(value):
        raise InvalidParams(f"{name}: expected a hex quantity such as 0x1f, got {_shown(value)}")
    return int(value, 16)


def data(value: Any, name: str, size: Optional[int] = None, max_bytes: int = MAX_DATA_BYTES) -> bytes:
    """Hex bytes (``0x`` + an even number of hex digits), of exactly ``size`` bytes when given."""
    if not isinstance(value, str) or len(value) > 2 + 2 * max_bytes or not _DATA.fullmatch(value):
        raise InvalidParams(f"{name}: expected 0x-prefixed hex bytes (at most {max_bytes}), got {_shown(value)}")
    raw = bytes.fromhex(value[2:])
    if size is not None and len(raw) != size:
        raise InvalidParams(f"{name}: expected {size} bytes, got {len(raw)} ({_shown(value)})")
    return raw


def address(value: Any, name: str) -> bytes:
    return data(value, name, size=20)


def hash32(value: Any, name: str) -> bytes:
    return data(value, name, size=32)


def boolean(value: Any, name: str) -> bool:
    if not isinstance(value, bool):
        raise InvalidParams(f"{name}: expected true or false, got {_shown(value)}")
    return value

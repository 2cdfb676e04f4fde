"""Hostile RLP built by hand (never through rlp.encode, which recurses): the nested-list
attack of issue 9 finding 1, placed wherever a payload carries a list."""
from __future__ import annotations

import rlp


def list_prefix(length: int) -> bytes:
    if length < 56:
        return bytes([0xC0 + length])
    n = length.to_bytes((length.bit_length() + 7) // 8, "big")
    return bytes([0xF7 + len(n)]) + n


def as_list(*encoded_items: bytes) -> bytes:
    body = b"".join(encoded_items)
    return list_prefix(len(body)) + body


def nested_lists(depth: int, core: bytes = b"\xc0") -> bytes:
    """``depth`` lists, one inside the other, around ``core`` (itself one list): O(depth)."""
    prefixes = []
    length = len(core)
    for _ in range(depth - 1):
        p = list_prefix(length)
        prefixes.append(p)
        length += len(p)
    return b"".join(reversed(prefixes)) + core


EMPTY = b"\x80"  # RLP of b""


def attack_payloads(depth: int, header_rlp: bytes) -> dict:
    """Name -> (target, payload) with a ``depth``-deep nest wherever a list may go.

    ``header_rlp`` is a valid header's RLP (so only the nest is wrong).  Targets:
    ``block`` (a raw block), ``tx`` (a raw transaction), ``certificate``, ``blocks``,
    ``get_blocks``, ``revocation``.
    """
    nest = nested_lists(depth)
    legacy_with_nest = as_list(nest, *[EMPTY] * 8)
    access_list_with_nest = as_list(*[EMPTY] * 8, as_list(nest), EMPTY, EMPTY, EMPTY)
    typed_with_nest = b"\x02" + access_list_with_nest
    return {
        "block_as_header": ("block", as_list(nest, b"\xc0", b"\xc0")),
        "block_header_field": ("block", as_list(as_list(*[EMPTY] * 15, nest), b"\xc0", b"\xc0")),
        "block_tx_list": ("block", as_list(header_rlp, as_list(nest), b"\xc0")),
        "block_legacy_tx_field": ("block", as_list(header_rlp, as_list(legacy_with_nest), b"\xc0")),
        "block_typed_tx_access_list": (
            "block", as_list(header_rlp, as_list(rlp.encode(typed_with_nest)), b"\xc0")),
        "block_uncles": ("block", as_list(header_rlp, b"\xc0", as_list(nest))),
        "tx_legacy": ("tx", legacy_with_nest),
        "tx_typed_access_list": ("tx", typed_with_nest),
        "certificate": ("certificate", as_list(nest, *[EMPTY] * 6)),
        "blocks_reply": ("blocks", as_list(nest)),
        "get_blocks": ("get_blocks", as_list(nest, b"\x01")),
        "revocation": ("revocation", as_list(EMPTY, EMPTY, EMPTY, as_list(nest), EMPTY)),
    }

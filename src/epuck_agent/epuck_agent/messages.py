"""Radio payloads.

Opinion packet (``KIND_OPINION``): 9 bytes, big-endian ``struct`` format ``>Bd``:
``opinion`` (uint8, 0 white / 1 black) then ``quality`` (IEEE-754 float64 in [0, 1]).
The float is sent exactly (Strobel's range-and-bearing packet quantised it to 1e-4) so
that the direct-comparison rule compares the very numbers the senders measured.

Kinds 2.. are reserved for the blockchain backend's traffic.
"""
from __future__ import annotations

import math
import struct
from typing import NamedTuple

KIND_OPINION = 1
KIND_TX = 2
KIND_BLOCK = 3
KIND_GET_BLOCKS = 4

_OPINION = struct.Struct(">Bd")
OPINION_PAYLOAD_LEN = _OPINION.size  # 9


class MalformedPacket(ValueError):
    """A payload does not decode to a valid message."""


class OpinionMessage(NamedTuple):
    opinion: int
    quality: float


def _check(opinion, quality) -> None:
    if isinstance(opinion, bool) or not isinstance(opinion, int) or opinion not in (0, 1):
        raise MalformedPacket(f"opinion must be 0 or 1, got {opinion!r}")
    if isinstance(quality, bool) or not isinstance(quality, (int, float)):
        raise MalformedPacket(f"quality must be a number, got {quality!r}")
    if not (math.isfinite(quality) and 0.0 <= quality <= 1.0):
        raise MalformedPacket(f"quality must be in [0, 1], got {quality!r}")


def encode_opinion(opinion: int, quality: float) -> bytes:
    """Pack an opinion and its quality; invalid values raise :class:`MalformedPacket`."""
    _check(opinion, quality)
    return _OPINION.pack(opinion, float(quality))


def decode_opinion(payload: bytes) -> OpinionMessage:
    """Unpack an opinion payload, rejecting wrong length, opinion not in {0,1}, quality
    outside [0, 1] or not finite."""
    if not isinstance(payload, (bytes, bytearray, memoryview)):
        raise MalformedPacket(f"payload must be bytes, got {type(payload).__name__}")
    payload = bytes(payload)
    if len(payload) != OPINION_PAYLOAD_LEN:
        raise MalformedPacket(f"opinion payload must be {OPINION_PAYLOAD_LEN} bytes, got {len(payload)}")
    opinion, quality = _OPINION.unpack(payload)
    _check(opinion, quality)
    return OpinionMessage(opinion, quality)


__all__ = [
    "KIND_OPINION", "KIND_TX", "KIND_BLOCK", "KIND_GET_BLOCKS", "OPINION_PAYLOAD_LEN",
    "MalformedPacket", "OpinionMessage", "encode_opinion", "decode_opinion",
]

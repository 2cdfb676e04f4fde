"""Opinion payload encoding (epuck_agent.messages)."""
import math
import struct

import pytest
from hypothesis import given, strategies as st

from epuck_agent.messages import (
    KIND_BLOCK,
    KIND_GET_BLOCKS,
    KIND_OPINION,
    KIND_TX,
    OPINION_PAYLOAD_LEN,
    MalformedPacket,
    decode_opinion,
    encode_opinion,
)


def test_kinds_are_distinct_and_as_specified():
    assert (KIND_OPINION, KIND_TX, KIND_BLOCK, KIND_GET_BLOCKS) == (1, 2, 3, 4)


@given(st.sampled_from([0, 1]), st.floats(min_value=0.0, max_value=1.0, allow_nan=False))
def test_round_trip_exact(opinion, quality):
    payload = encode_opinion(opinion, quality)
    assert isinstance(payload, bytes) and len(payload) == OPINION_PAYLOAD_LEN
    msg = decode_opinion(payload)
    assert msg.opinion == opinion and msg.quality == quality
    op, q = msg  # also a plain tuple
    assert (op, q) == (opinion, quality)


def test_known_layout():
    assert encode_opinion(1, 0.5) == b"\x01" + struct.pack(">d", 0.5)


@pytest.mark.parametrize("payload", [
    b"", b"\x01", encode_opinion(1, 0.5)[:-1], encode_opinion(1, 0.5) + b"\x00",
    b"\x02" + struct.pack(">d", 0.5),            # opinion 2
    b"\xff" + struct.pack(">d", 0.5),
    b"\x00" + struct.pack(">d", 1.5),            # quality > 1
    b"\x00" + struct.pack(">d", -0.1),           # quality < 0
    b"\x00" + struct.pack(">d", math.nan),
    b"\x00" + struct.pack(">d", math.inf),
])
def test_malformed_rejected(payload):
    with pytest.raises(MalformedPacket):
        decode_opinion(payload)


def test_non_bytes_rejected():
    with pytest.raises(MalformedPacket):
        decode_opinion("\x01" * 9)


@pytest.mark.parametrize("opinion,quality", [(2, 0.5), (-1, 0.5), (True, 0.5), (0, 1.01), (1, -0.5),
                                             (0, math.nan), (0, "0.5")])
def test_encode_rejects_bad_values(opinion, quality):
    with pytest.raises(MalformedPacket):
        encode_opinion(opinion, quality)


def test_malformed_is_a_value_error():
    assert issubclass(MalformedPacket, ValueError)

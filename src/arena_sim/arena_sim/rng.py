"""Named, seeded random streams.

Each consumer (tile layout, robot placement, radio loss) draws from its own stream so that
adding draws to one never shifts another; the stream key is hashed with SHA-256 rather than
``hash()``, which is salted per process and would break run-to-run determinism.
"""
from __future__ import annotations

import hashlib

import numpy as np


def stream_rng(seed: int, stream: str) -> np.random.Generator:
    """Return a PCG64 generator determined only by ``(seed, stream)``."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed={seed!r}: must be a non-negative int")
    digest = hashlib.sha256(stream.encode("utf-8")).digest()
    words = [int.from_bytes(digest[i:i + 4], "little") for i in range(0, 16, 4)]
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, *words])))

"""poi_chain: per-robot py-evm chains, consensus engines (PoI, PoW, Clique-style PoA),
the decision contract and gossip.  Pure Python, no rclpy.

Importing the package selects eth-hash's ``pysha3`` backend (``ETH_HASH_BACKEND``) when
available and nothing chose a backend yet: same digests, ~3x faster than the pycryptodome
fallback for py-evm's trie hashing.
"""
import os as _os

try:  # pragma: no cover - depends on the environment
    import sha3 as _sha3  # noqa: F401  (safe-pysha3)

    _os.environ.setdefault("ETH_HASH_BACKEND", "pysha3")
except ImportError:  # pragma: no cover
    pass

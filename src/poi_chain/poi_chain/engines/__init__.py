"""Consensus engines: ``make_engine('poi'|'pow'|'poa', **params)``."""
from __future__ import annotations

from .base import ChainView, ConsensusEngine, HeaderTemplate, fork_choice_key
from .poa import PoAEngine
from .poi import PoIEngine, priority_offset
from .pow import PoWEngine

__all__ = [
    "ChainView",
    "ConsensusEngine",
    "HeaderTemplate",
    "PoAEngine",
    "PoIEngine",
    "PoWEngine",
    "ENGINES",
    "make_engine",
    "fork_choice_key",
    "priority_offset",
]

ENGINES = {"poi": PoIEngine, "pow": PoWEngine, "poa": PoAEngine}


def make_engine(name: str, **params) -> ConsensusEngine:
    """Build an engine.

    * ``poi``: ``key`` (eth_keys PrivateKey), ``certificate`` (bytes), ``n``, ``alpha``,
      ``min_gap_s``, ``active_window_s``, ``allowed_drift_s``, ``noise_seed``
    * ``pow``: ``coinbase`` (20 bytes), ``difficulty``, ``hash_budget``, ``work_scale``, ``allowed_drift_s``
      (``key`` is accepted and turned into ``coinbase``)
    * ``poa``: ``key``, ``period_s``, ``allowed_drift_s``, ``wiggle_seed``
    """
    try:
        cls = ENGINES[name]
    except KeyError:
        raise ValueError(f"unknown engine {name!r}; choose from {sorted(ENGINES)}") from None
    if name == "pow" and "key" in params:
        key = params.pop("key")
        if key is not None and "coinbase" not in params:
            params["coinbase"] = key.public_key.to_canonical_address()
    return cls(**params)

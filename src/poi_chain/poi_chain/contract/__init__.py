"""The decision contract: Vyper source, build-time compilation and a no-RPC client.

Three modes, one contract each, all placed in genesis at ``DECISION_CONTRACT_ADDRESS``:

* ``strobel`` (``strobel.vy``): Strobel et al. 2018 ``Byzantine.sol`` semantics -- votes
  checked against the contract-assigned colour, read back from the stable block.
* ``native`` (``native.vy``): each robot publishes (opinion, quality) once per
  dissemination phase; rules read every robot's current opinion.
* ``economy`` (``economy.vy``): Strobel, Pacheco & Dorigo 2023's token economy -- a ticket
  per estimate (or vote), rounds, the running mean, payouts, basic income
  (:class:`EconomyContract`, :class:`EconomyParams`).

``load_artifact(mode)`` gives the compiled :class:`Artifact`; :class:`DecisionContract`
builds call data and signed transactions and decodes outputs and logs; the numbers both
contracts share are in :mod:`poi_chain.contract.constants`.
"""
from .build import MODES, Artifact, compile_contract, load_artifact
from .constants import DECISION_CONTRACT_ADDRESS

_ECONOMY_NAMES = frozenset({"EconomyContract", "EconomyParams", "economy_runtime", "revert_reason"})


def __getattr__(name):  # lazy: the client pulls in eth-abi / eth-account (~0.8 s)
    if name.startswith("__"):
        raise AttributeError(name)
    import importlib
    client = importlib.import_module(__name__ + (".economy" if name in _ECONOMY_NAMES else ".client"))
    try:
        return getattr(client, name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


__all__ = [
    "MODES", "Artifact", "compile_contract", "load_artifact", "DECISION_CONTRACT_ADDRESS",
    "DecisionContract", "Assignment", "RobotInfo", "genesis_account", "genesis_state",
    "strobel_draw", "strobel_rule", "native_pick", "native_rule",
    "EconomyContract", "EconomyParams", "economy_runtime", "revert_reason",
]

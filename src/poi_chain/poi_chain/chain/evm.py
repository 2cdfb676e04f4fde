"""py-evm glue: the ``ConsensusAPI`` hook and the LondonVM subclass each robot's chain runs.

The VM never reads the wall clock (timestamps are simulated seconds handed in by callers),
keeps the difficulty an engine chose, checks the chain id py-evm itself does not, and pays
no block rewards (identity / authority chains; PoW keeps it simple too).
"""
from __future__ import annotations

from typing import Optional

from eth.abc import ConsensusAPI
from eth.db.schema import SchemaV1
from eth.validation import validate_header_params_for_configuration
from eth.vm.forks.frontier.validation import validate_frontier_transaction_against_header
from eth.vm.forks.london import LondonVM
from eth.vm.forks.london.headers import create_london_header_from_parent
from eth_utils import ValidationError

from ..engines.base import ConsensusEngine
from ..errors import BlockRejected

#: Raised from py-evm's 32: vanity 32 + certificate <= 160 + seal 65 = 257 for PoI blocks;
#: the genesis holds 52 + 20 per PoA signer (100 signers fit).
EXTRA_DATA_MAX_BYTES = 2100

#: py-evm database key of the canonical head hash (read directly: cheaper than ChainDB)
HEAD_KEY = SchemaV1.make_canonical_head_hash_lookup_key()


class EngineConsensus(ConsensusAPI):
    """py-evm ``ConsensusAPI`` adapter; ``engine`` is bound per chain by ``make_vm_class``.

    py-evm only calls this from its own ``validate_block`` path; :class:`RobotChain` runs the
    full engine rules itself before execution (``validate_seal_extension`` would need the
    ancestry view, so it is a no-op here).
    """

    engine: ConsensusEngine = None  # type: ignore[assignment]

    def __init__(self, context) -> None:
        self.context = context

    def validate_seal(self, header) -> None:
        try:
            self.engine.verify_seal(header)
        except BlockRejected as exc:
            raise ValidationError(str(exc)) from exc

    def validate_seal_extension(self, header, parents) -> None:
        return None

    @classmethod
    def get_fee_recipient(cls, header):
        # Every engine requires coinbase == the (recovered) author.
        return header.coinbase


def _unit_difficulty(parent, timestamp) -> int:
    return 1


def _create_header_from_parent(parent_header, **header_params):
    """London header, but never from the wall clock: callers pass timestamp/difficulty; the
    defaults (used by py-evm's view-call helpers) are parent + 1 s and difficulty 1."""
    if parent_header is not None:
        header_params.setdefault("timestamp", parent_header.timestamp + 1)
        header_params.setdefault("gas_limit", parent_header.gas_limit)
        header_params.setdefault("difficulty", 1)
    return create_london_header_from_parent(_unit_difficulty, parent_header, **header_params)


def _configure_header(vm, **header_params):
    """Keep the block's difficulty (engines check it; py-evm must not recompute it)."""
    validate_header_params_for_configuration(header_params)
    with vm.get_header().build_changeset(**header_params) as changeset:
        header = changeset.commit()
    return header


def tx_chain_id(tx) -> Optional[int]:
    return getattr(tx, "chain_id", None)


_SECP256K1_N = 0xFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFEBAAEDCE6AF48A03BBFD25E8CD0364141


def tx_sender(tx) -> bytes:
    """Recover (once; py-evm caches ``tx.sender``) after EIP-2 range checks on the signature.

    One public-key recovery instead of py-evm's ``check_signature_validity`` (recover +
    verify); a signature that recovers is valid for the recovered key by construction.
    """
    y, r, s = tx.y_parity, tx.r, tx.s
    if y not in (0, 1) or not 0 < r < _SECP256K1_N or not 0 < s <= _SECP256K1_N // 2:
        raise ValueError("signature values out of range (EIP-2)")
    return tx.sender


def _validate_tx_against_header(vm, base_header, transaction) -> None:
    cid = tx_chain_id(transaction)
    if cid != vm.chain_context.chain_id:
        # py-evm 0.12.1b1 does not check this itself.
        raise ValidationError(
            f"transaction chain id {cid} does not match chain {vm.chain_context.chain_id}"
        )
    validate_frontier_transaction_against_header(vm, base_header, transaction)


def make_vm_class(engine: ConsensusEngine, extra_data_max_bytes: int = EXTRA_DATA_MAX_BYTES):
    consensus = type(f"EngineConsensus_{engine.name}", (EngineConsensus,), {"engine": engine})
    return LondonVM.configure(
        __name__=f"RobotLondonVM_{engine.name}",
        consensus_class=consensus,
        extra_data_max_bytes=extra_data_max_bytes,
        create_header_from_parent=staticmethod(_create_header_from_parent),
        configure_header=_configure_header,
        validate_transaction_against_header=_validate_tx_against_header,
        # no block rewards: identity / authority chains; PoW keeps it simple too
        get_block_reward=staticmethod(lambda: 0),
        get_uncle_reward=staticmethod(lambda block_number, uncle: 0),
        get_nephew_reward=classmethod(lambda cls: 0),
    )

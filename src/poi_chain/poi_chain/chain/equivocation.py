"""One block per signer and height: the index of stored blocks by (height, author), the
bound on blocks per height, and the evidence kept when a signer seals two blocks at one
height."""
from __future__ import annotations

from collections import OrderedDict
from typing import Dict, List, Tuple

import rlp

from ..errors import Equivocation, TooManySiblings
from ..evidence import EquivocationEvidence


class EquivocationGuard:
    """Equivocation bookkeeping of a :class:`~poi_chain.chain.RobotChain` over every stored
    block; owns ``_signed_at``, ``_blocks_at``, ``evidence`` and ``_evidence_outbox``."""

    def _init_equivocation(self) -> None:
        self._signed_at: Dict[Tuple[int, bytes], bytes] = {}  # (number, author) -> block hash
        self._blocks_at: Dict[int, int] = {}  # number -> stored blocks at that height
        #: first evidence per equivocating signer (bounded by ``max_evidence``)
        self.evidence: "OrderedDict[bytes, EquivocationEvidence]" = OrderedDict()
        self._evidence_outbox: List[EquivocationEvidence] = []

    def sealed_at(self, number: int) -> bool:
        """Whether this robot already signed a stored block at height ``number``."""
        miner = self.engine.miner
        return self.engine.authenticates_author and miner is not None and (number, miner) in self._signed_at

    def _check_height_slot(self, header, author: bytes) -> None:
        """One block per authenticated signer and height; a bounded number per height."""
        number, bh = header.block_number, header.hash
        if self.engine.authenticates_author:
            first = self._signed_at.get((number, author))
            if first is not None and first != bh:
                self._keep_evidence(author, number, first, header)
                raise Equivocation(
                    f"0x{author.hex()} already sealed 0x{first.hex()} at #{number}", block_hash=bh
                )
        if self._blocks_at.get(number, 0) >= self.max_blocks_per_height:
            raise TooManySiblings(
                f"{self.max_blocks_per_height} blocks already stored at #{number}", block_hash=bh
            )

    def _keep_evidence(self, signer: bytes, number: int, first_hash: bytes, header) -> None:
        self.stats.equivocations += 1
        if signer in self.evidence or len(self.evidence) >= self.max_evidence:
            return
        first = self.get_header(first_hash)
        if first is None:
            return
        ev = EquivocationEvidence(signer=signer, number=number, header_a=rlp.encode(first),
                                  header_b=rlp.encode(header))
        self.evidence[signer] = ev
        self._evidence_outbox.append(ev)

    def take_new_evidence(self) -> List[EquivocationEvidence]:
        """Evidence gathered since the last call (for the controller), oldest first."""
        out, self._evidence_outbox = self._evidence_outbox, []
        return out

    def _index_stored(self, header) -> None:
        number = header.block_number
        self._blocks_at[number] = self._blocks_at.get(number, 0) + 1
        # every engine requires coinbase == the authenticated author
        self._signed_at.setdefault((number, header.coinbase), header.hash)

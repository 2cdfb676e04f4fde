"""The chain's use of controller-signed revocation lists (the lists themselves live in
:mod:`poi_chain.revocation`): installing one, dropping the stored blocks it invalidates with
their descendants, and the ``revoked_sender`` rule on received blocks."""
from __future__ import annotations

from typing import Dict, Optional

import rlp
from eth.db.chain_gaps import reopen_gap
from eth.db.header import HeaderDB
from eth.db.schema import SchemaV1
from eth.rlp.sedes import chain_gaps

from ..errors import ChainError, RevokedSender
from ..revocation import ALL_SERIALS, RevocationList
from .evm import HEAD_KEY


def _ejected_sender_index(transactions, timestamp: int, revocations) -> Optional[int]:
    """Index of the first transaction whose sender the list revokes as a whole at
    ``timestamp`` (senders already recovered: by the signature check or at import)."""
    for i, tx in enumerate(transactions):
        if revocations.is_revoked(tx.sender, ALL_SERIALS, at_s=timestamp):
            return i
    return None


class ChainRevocation:
    """Revocation handling of a :class:`~poi_chain.chain.RobotChain`; owns ``revocations``
    (the installed list, None before the first) and ``_revoked_out``."""

    def _init_revocation(self) -> None:
        self.revocations = None
        #: stored blocks a revocation list invalidated after import, and their descendants
        self._revoked_out: set = set()

    def apply_revocation_list(self, data: bytes) -> bool:
        """Install a controller-signed revocation list if it verifies and is newer.

        Raises ``poi_chain.revocation.RevocationError`` for a bad list; returns whether it was
        installed.  Each entry takes effect from the time it carries, for every robot alike:
        stored blocks stamped at or after that time by a revoked certificate leave the chain
        with their descendants (the head moves to the best block left), exactly the blocks a
        robot that receives the list first would have rejected.
        """
        if self.controller is None:
            raise ChainError("genesis has no controller: cannot verify revocation lists")
        rl = RevocationList.from_bytes(data, self.controller, self.chain_id)
        if not rl.newer_than(self.revocations):
            return False
        before = set(self.revocations.entries) if self.revocations is not None else set()
        self.revocations = rl
        added = [e for e in rl.entries if e not in before]
        if added:
            self._drop_revoked_blocks(rl, min(e[2] for e in added))
        return True

    def _drop_revoked_blocks(self, rl, since_s: int) -> None:
        """Mark stored blocks the list invalidates (only those stamped >= ``since_s`` can
        be) and their descendants; move the head off them.  Tips are walked in sorted order
        and every block is visited once, so the cost is the number of blocks after
        ``since_s``."""
        verdict: Dict[bytes, bool] = {}
        for tip in sorted(self._tips):
            path = []
            h = self.get_header(tip)
            while (h is not None and h.block_number > 0 and h.timestamp >= since_s
                   and h.hash not in verdict and h.hash not in self._revoked_out):
                path.append(h)
                h = self.get_header(h.parent_hash)
            bad = h is not None and (h.hash in self._revoked_out or verdict.get(h.hash, False))
            for hdr in reversed(path):  # oldest first: a bad parent makes every child bad
                own = None
                if not bad and self.engine.violates_revocations(hdr, rl):
                    own = "revoked_certificate"
                elif not bad and self._carries_ejected_sender(hdr, rl):
                    own = "revoked_sender"
                if own is not None:
                    self.stats.count_stored_block_dropped(own)
                bad = bad or own is not None
                verdict[hdr.hash] = bad
        self._revoked_out.update(bh for bh, is_bad in verdict.items() if is_bad)
        if self.head_hash in self._revoked_out:
            self._move_head_off_revoked()

    def _move_head_off_revoked(self) -> None:
        """Head := the best stored block outside ``_revoked_out`` (fork choice: score, then
        the lower hash), i.e. the head a robot that never accepted those blocks holds."""
        best = None
        for tip in sorted(self._tips):
            h = self.get_header(tip)
            while h is not None and h.hash in self._revoked_out:
                h = self.get_header(h.parent_hash)
            if h is None:
                continue
            key = self.fork_key(h)
            if best is None or key > best[0]:
                best = (key, h)
        target = best[1]  # genesis is never revoked, so some block is left
        self._pending = None
        self._move_head(target)

    def _move_head(self, target) -> None:
        """Make the stored ``target`` the head, higher or lower than the current one, with the
        pool bookkeeping of the blocks that join and leave the canonical chain."""
        old_path, new_path = [], []
        a, b = self.head, target
        while a.hash != b.hash:  # walk both back to the common ancestor
            if a.block_number >= b.block_number:
                old_path.append(a.hash)
                a = self.get_header(a.parent_hash)
            else:
                new_path.append(b.hash)
                b = self.get_header(b.parent_hash)
        if new_path:
            self._force_head(target)  # py-evm also de-canonicalises the old blocks above it
        else:
            self._rewind_head(target, len(old_path))
        self._on_head_change(None, tuple(reversed(new_path)), tuple(old_path))

    def _rewind_head(self, ancestor, dropped: int) -> None:
        """Make the canonical ``ancestor`` the head: py-evm never shortens a chain itself, so
        the number -> hash entries above it go as its own de-canonicalisation does."""
        with self._db.atomic_batch() as db:
            gaps = start = HeaderDB._get_header_chain_gaps(db)
            for number in range(ancestor.block_number + 1, ancestor.block_number + 1 + dropped):
                db.delete(SchemaV1.make_block_number_to_hash_lookup_key(number))
                gaps = reopen_gap(number, gaps)
            if gaps != start:
                db.set(SchemaV1.make_header_chain_gaps_lookup_key(), rlp.encode(gaps, sedes=chain_gaps))
            db.set(HEAD_KEY, ancestor.hash)

    def _check_no_ejected_sender(self, block) -> None:
        """Rule ``revoked_sender``: no transaction of a robot revoked as a whole in a block
        stamped at or after its revocation time (judged by the installed list)."""
        if not self._ejects_anyone():
            return
        header = block.header
        i = _ejected_sender_index(block.transactions, header.timestamp, self.revocations)
        if i is not None:
            tx = block.transactions[i]
            raise RevokedSender(
                f"transaction {i} (0x{tx.hash.hex()}) is from 0x{tx.sender.hex()}, revoked as a whole from "
                f"{self.revocations.revoked_from(tx.sender, ALL_SERIALS)} s (list v{self.revocations.version}); "
                f"the block is stamped {header.timestamp}",
                field=f"transactions[{i}]",
                block_hash=header.hash,
            )

    def _ejects_anyone(self) -> bool:
        return self.revocations is not None and self.revocations.ejects_anyone

    def _carries_ejected_sender(self, header, rl) -> bool:
        """Whether a stored block breaks ``revoked_sender`` under a newly installed list."""
        return rl.ejects_anyone and _ejected_sender_index(
            self._block_txs(header.hash), header.timestamp, rl) is not None

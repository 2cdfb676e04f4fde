"""Keccak-target proof of work (the Strobel et al. baseline, without ethash's DAG).

    digest = keccak256(mining_hash || nonce)         # mining_hash: py-evm London header
                                                     #   hash without mix_hash and nonce
    valid  iff digest == mix_hash  and  int(digest) <= 2**256 // difficulty

``difficulty`` is a chain-wide constant (py-evm total difficulty then means "longest chain";
equal lengths break on the lower hash: another hash costs another solution; the vanity is
fixed, ``bad_vanity``).  The author is ``coinbase``.  Sealing searches nonces
for real, at most ``budget`` hashes per :meth:`PoWEngine.seal` call, and resumes where it left
off on the next call for the same work; the first nonce is a deterministic function of
(miner, parent hash), so runs are reproducible and miners do not search the same range.

Work is a rate (``work_scale`` k): a chance per tick to find a block, not a number of
keccaks.  Difficulty D and every budget B are divided by k, so a tick's chance
``1 - (1 - k/D)**(B/k)`` stays ``~B/D`` while the search costs k times fewer keccaks.  The
header carries D/k and every receiver checks the seal against it: the blocks stay real PoW.
Budgets are given unscaled (a robot's mining power, the ratios attacks are set in); a
budget k does not divide is spent as ``floor`` with the remainder carried to the next call,
so the long-run rate is exactly B/k.

Timing (``timing``): ``searched`` builds the candidate block first and finds the tick of its
solution by hashing nonces tick by tick, as a miner does.  ``drawn`` uses that the hashes to a
block's first solution are geometric (each keccak meets the target with chance
``(target + 1) / 2**256``, independently of the header): when a miner starts work on a head it
draws that count from its own seeded stream, spends its budget against it tick by tick, and
only at the solution's tick builds the candidate (with the transactions and timestamp it had
when the work started, as ``searched`` would have) and searches its nonce for real
(:meth:`PoWEngine.solve`).  Same law of block times, same blocks, checked the same way; the
candidates of the heads nobody's work reached are never executed.
"""
from __future__ import annotations

import math
import random
from itertools import chain
from typing import Dict, Optional, Tuple

import sha3  # safe-pysha3: ~10x faster than eth_utils.keccak for the search loop

from ..crypto import VANITY_BYTES, det_int
from ..errors import BadExtraData, PowTargetNotMet, WrongDifficulty
from .base import ChainView, ConsensusEngine, HeaderTemplate, check_vanity, floor_s

__all__ = ["PoWEngine", "pow_digest", "POW_VANITY", "POW_TIMINGS"]

#: how a miner finds the tick of its next block (module docstring)
POW_TIMINGS = ("searched", "drawn")
_SOLVE_CHUNK = 1 << 16

POW_VANITY = b"POI-SWARM/pow/v1".ljust(VANITY_BYTES, b"\x00")
_MASK64 = 2**64 - 1
_MASK256 = 2**256 - 1


def pow_digest(mining_hash: bytes, nonce: bytes) -> bytes:
    return sha3.keccak_256(mining_hash + nonce).digest()


def _search_nonce(mining_hash: bytes, start: int, count: int, target_bytes: bytes):
    """Try ``count`` nonces from ``start`` on (as 8 big-endian bytes: the low 64 bits, so the
    search wraps at 2**64); the first ``(hashes tried, nonce_bytes, digest)`` with ``digest <=
    target_bytes``, or None.  The hot loop of every PoW run: bound methods, no int
    conversion of the digest."""
    fresh = sha3.keccak_256(mining_hash).copy
    low = start & _MASK64
    before_wrap = min(count, _MASK64 + 1 - low)
    for tried, nonce in enumerate(chain(range(low, low + before_wrap), range(count - before_wrap)), 1):
        k = fresh()
        nb = nonce.to_bytes(8, "big")
        k.update(nb)
        d = k.digest()
        if d <= target_bytes:
            return tried, nb, d
    return None


class PoWEngine(ConsensusEngine):
    name = "pow"

    def __init__(
        self,
        coinbase: Optional[bytes] = None,
        *,
        difficulty: int = 2**14,
        hash_budget: int = 20_000,
        work_scale: int = 1,
        allowed_drift_s: int = 1,
        max_extra_bytes: int = 32,
        max_block_age_s: Optional[int] = None,
        timing: str = "searched",
        draw_seed: Optional[bytes] = None,
    ) -> None:
        # No age bound by default: a PoW block carries the time its search began, which an
        # honest miner may finish long after, and a late block wins only what its work paid.
        super().__init__(allowed_drift_s=allowed_drift_s, max_block_age_s=max_block_age_s)
        if difficulty < 1:
            raise ValueError("difficulty must be >= 1")
        if isinstance(work_scale, bool) or not isinstance(work_scale, int) or work_scale < 1:
            raise ValueError(f"work_scale must be an integer >= 1, got {work_scale!r}")
        if difficulty % work_scale:
            raise ValueError(f"work_scale {work_scale} must divide difficulty {difficulty} "
                             "(the header's difficulty is difficulty / work_scale)")
        if timing not in POW_TIMINGS:
            raise ValueError(f"timing must be one of {', '.join(POW_TIMINGS)}, got {timing!r}")
        self._miner = bytes(coinbase) if coinbase is not None else None
        self.timing = timing
        #: drawn timing: this miner's stream of solution distances, and the hashes left to the next
        self._draws = random.Random(b"pow-draws|" + bytes(draw_seed or b"")) if timing == "drawn" else None
        self._hashes_left: Optional[int] = None
        self.work_scale = work_scale
        #: the header difficulty: the configured one over the work scale
        self.difficulty = int(difficulty) // work_scale
        self.target = 2**256 // self.difficulty
        # 32-byte big-endian digests compare as their integers; 2**256 (difficulty 1) admits all
        self._target_bytes = min(self.target, _MASK256).to_bytes(32, "big")
        self._last_mining_hash: Optional[Tuple[object, bytes]] = None
        self.hash_budget = int(hash_budget)
        self.max_extra_bytes = int(max_extra_bytes)
        #: mining_hash -> next nonce to try (resumable search)
        self._search: Dict[bytes, int] = {}
        #: mining_hash -> (first, one past the last nonce hashed ahead, the first solution there or None)
        self._scanned: Dict[bytes, Tuple[int, int, Optional[int]]] = {}
        #: unscaled budget not yet spent (below work_scale): a fraction of a keccak
        self._work_carry = 0
        self.hashes_tried = 0  # keccaks actually computed

    @property
    def miner(self) -> Optional[bytes]:
        return self._miner

    def reset(self) -> None:
        self._search.clear()
        self._scanned.clear()

    def prepare(self, parent, now_s, view: ChainView) -> Optional[HeaderTemplate]:
        if self._miner is None:
            return None
        now = floor_s(now_s)
        ts = max(parent.timestamp + 1, now)
        if ts > now + self.allowed_drift_s:
            return None  # would be a future block for everybody else
        return HeaderTemplate(
            timestamp=ts, difficulty=self.difficulty, coinbase=self._miner, extra_data=POW_VANITY
        )

    def earliest_time(self, parent, view: ChainView) -> Optional[int]:
        return None if self._miner is None else parent.timestamp + 1 - self.allowed_drift_s

    def start_nonce(self, header) -> int:
        return det_int(b"pow-nonce", header.coinbase, header.parent_hash) & _MASK64

    def seal(self, header, budget: Optional[int] = None):
        mining_hash, start, count = self._next_window(header, budget)
        end = start + count
        lo = start  # nonces below lo in this window were hashed ahead (seals_needed)
        origin, scanned, first = self._scanned.get(mining_hash, (None, None, None))
        if origin is not None and origin <= start <= scanned:
            if first is not None and start <= first < end:
                found = (first - start + 1, (first & _MASK64).to_bytes(8, "big"))
                found += (pow_digest(mining_hash, found[1]),)
                return self._sealed(header, mining_hash, *found)
            lo = min(scanned, end)
        hit = _search_nonce(mining_hash, lo, end - lo, self._target_bytes) if end > lo else None
        if hit is None:
            if origin is not None and origin <= start <= scanned < end:
                self._scanned[mining_hash] = (origin, end, None)
            self._spend_window(mining_hash, start, count)
            return None
        tried, nb, d = hit
        return self._sealed(header, mining_hash, lo - start + tried, nb, d)

    def _sealed(self, header, mining_hash: bytes, tried: int, nonce: bytes, digest: bytes):
        self.hashes_tried += tried
        self._search.pop(mining_hash, None)
        self._scanned.pop(mining_hash, None)
        return header.copy(nonce=nonce, mix_hash=digest)

    def _next_window(self, header, budget: Optional[int]):
        """(mining hash, first nonce, keccaks) of the next :meth:`seal` call on ``header``;
        takes this call's share of the unscaled budget (the carry) out."""
        count = self._take_budget(budget)
        mining_hash = self._mining_hash_of(header)
        start = self._search.get(mining_hash)
        if start is None:
            start = self.start_nonce(header)
            if len(self._search) > 64:
                self._search.clear()
        return mining_hash, start, count

    def _spend_window(self, mining_hash: bytes, start: int, count: int) -> None:
        self.hashes_tried += count
        self._search[mining_hash] = start + count

    def seals_needed(self, header, budget: Optional[int], max_calls: int, max_keccaks: int) -> int:
        """The first of the next :meth:`seal` calls on ``header`` (each with ``budget``; 1 =
        the next) that must really run: the one that finds the nonce, or the first past what
        this look-ahead may hash (``max_keccaks`` new keccaks, ``max_calls`` calls). A robot
        that seals once a tick can sleep through the calls before it. The nonces are hashed
        for real, once each per header: :attr:`_scanned` keeps how far (and the first
        solution), and :meth:`seal` does not hash them again; the search state and
        :attr:`hashes_tried` stay as they were."""
        carry, search = self._work_carry, dict(self._search)
        mining_hash = self._mining_hash_of(header)
        origin, scanned, first = self._scanned.get(mining_hash, (None, None, None))
        hashed = 0
        try:
            for call in range(1, max_calls + 1):
                _, start, count = self._next_window(header, budget)
                end = start + count
                if origin is None or not origin <= start <= scanned:
                    origin = scanned = start  # what is known starts here
                    first = None
                if first is not None and start <= first < end:
                    return call
                if end > scanned:
                    if hashed + (end - scanned) > max_keccaks:
                        return call
                    hit = _search_nonce(mining_hash, scanned, end - scanned, self._target_bytes)
                    hashed += end - scanned
                    if hit is not None:
                        first = scanned + hit[0] - 1
                        scanned = first + 1
                        return call
                    scanned = end
                self._search[mining_hash] = end
            return max_calls + 1
        finally:
            self._work_carry, self._search = carry, search
            if mining_hash not in self._scanned and len(self._scanned) > 64:
                self._scanned.clear()
            if origin is not None:
                self._scanned[mining_hash] = (origin, scanned, first)

    def skip_seals(self, header, calls: int, budget: Optional[int]) -> None:
        """The state after ``calls`` :meth:`seal` calls on ``header`` that find nothing (as
        :meth:`seals_needed` said), without hashing them again."""
        for _ in range(calls):
            self._spend_window(*self._next_window(header, budget))

    def _mining_hash_of(self, header) -> bytes:
        """py-evm recomputes ``mining_hash`` (an RLP encoding and a keccak) on every access;
        a pending block is sealed tick after tick with the same header object."""
        last = self._last_mining_hash
        if last is not None and last[0] is header:
            return last[1]
        mining_hash = header.mining_hash
        self._last_mining_hash = (header, mining_hash)  # holds the header: its id stays its own
        return mining_hash

    # -- drawn timing ------------------------------------------------------------------
    @property
    def draws_solutions(self) -> bool:
        """True when :class:`~poi_chain.chain.BlockProducer` builds a candidate only at the
        solution's tick (``timing="drawn"``)."""
        return self._draws is not None

    def solution_chance(self) -> float:
        """The chance one keccak meets this engine's target."""
        return min(1.0, (self.target + 1) / 2**256)

    def draw_work(self) -> None:
        """New work (a new head): draw the hashes to its first solution, geometric."""
        p = self.solution_chance()
        u = 1.0 - self._draws.random()  # in (0, 1]
        self._hashes_left = 1 if p >= 1.0 else 1 + int(math.log(u) / math.log1p(-p))

    def drop_work(self) -> None:
        self._hashes_left = None

    def spend(self, budget: Optional[int]) -> bool:
        """One mining call of the drawn work: spend this call's keccaks (as :meth:`seal`
        would try them, carry included); True once the solution is reached."""
        count = self._take_budget(budget)
        self._hashes_left -= count
        return self._hashes_left <= 0

    def calls_to_solution(self, budget: Optional[int], max_calls: int) -> int:
        """The first of the next :meth:`spend` calls (1 = the next) that reaches the
        solution, or ``max_calls + 1``; the state stays as it was.  After n calls of budget
        b the keccaks spent are ``floor((carry + n b) / k)``, so the first n reaching ``left``
        is the least with ``carry + n b >= left k``."""
        budget = self._budget(budget)
        if self._hashes_left <= 0:
            return 1
        if budget == 0:
            return max_calls + 1
        need = self._hashes_left * self.work_scale - self._work_carry
        return min(max(1, -(-need // budget)), max_calls + 1)

    def skip_spends(self, calls: int, budget: Optional[int]) -> None:
        """The state after ``calls`` :meth:`spend` calls that reach nothing (one division:
        the same keccaks and carry as ``calls`` single spends)."""
        spent, self._work_carry = divmod(self._work_carry + calls * self._budget(budget), self.work_scale)
        self._hashes_left -= spent

    def _budget(self, budget: Optional[int]) -> int:
        """A call's unscaled budget: the engine's own when None, never negative."""
        return max(0, self.hash_budget if budget is None else int(budget))

    def _take_budget(self, budget: Optional[int]) -> int:
        """This call's keccaks out of its budget and the carry (the carry keeps the rest)."""
        count, self._work_carry = divmod(self._work_carry + self._budget(budget), self.work_scale)
        return count

    def solve(self, header):
        """The header sealed with its first nonce from :meth:`start_nonce` that meets the
        target: a real search, however many keccaks it takes."""
        mining_hash = self._mining_hash_of(header)
        start, tried = self.start_nonce(header), 0
        while True:
            hit = _search_nonce(mining_hash, start + tried, _SOLVE_CHUNK, self._target_bytes)
            if hit is not None:
                return self._sealed(header, mining_hash, tried + hit[0], hit[1], hit[2])
            tried += _SOLVE_CHUNK

    def verify_seal(self, header) -> bytes:
        h = header.hash
        if header.difficulty < 1:
            raise WrongDifficulty("difficulty must be >= 1", block_hash=h)
        d = pow_digest(header.mining_hash, header.nonce)
        if d != header.mix_hash:
            raise PowTargetNotMet("mix_hash is not keccak(mining_hash || nonce)", field="mix_hash", block_hash=h)
        if int.from_bytes(d, "big") > 2**256 // header.difficulty:
            raise PowTargetNotMet(
                f"keccak(mining_hash || nonce) above target for difficulty {header.difficulty}",
                block_hash=h,
            )
        return header.coinbase

    #: the coinbase is a free field: it names nobody (no equivocation rule for PoW)
    authenticates_author = False

    def check_header_standalone(self, header, view: ChainView, now_s) -> bytes:
        """A PoW header is paid for by its target: the chain's constant difficulty and a
        nonce meeting it (one keccak), checked before an orphan is kept."""
        h = header.hash
        if len(header.extra_data) > self.max_extra_bytes:
            raise BadExtraData(f"PoW extra_data is limited to {self.max_extra_bytes} bytes", block_hash=h)
        self.check_not_future(header, now_s)
        if header.difficulty != self.difficulty:
            raise WrongDifficulty(
                f"difficulty {header.difficulty}, chain uses constant {self.difficulty}", block_hash=h
            )
        author = self.verify_seal(header)
        check_vanity(header.extra_data, POW_VANITY, h)  # after the target: costs a solution
        return author

    def verify(self, header, parent, view: ChainView, now_s) -> bytes:
        return self.check_header_standalone(header, view, now_s)

    def author(self, header) -> bytes:
        return header.coinbase

    def describe(self) -> dict:
        d = super().describe()
        d.update(difficulty=self.difficulty, hash_budget=self.hash_budget, work_scale=self.work_scale,
                 timing=self.timing)
        return d

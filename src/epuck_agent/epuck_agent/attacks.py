"""Attacker strategies of the chain experiments: Byzantine styles 6-9.

An attacker is a Byzantine robot (it holds and votes black, the minority colour, with
quality 1.0, like style 5) that in addition attacks the chain. The style chooses how:

====  =====================  ===========================================================
style attack                 what the robot does on its chain
====  =====================  ===========================================================
6     ``selfish``            51 % attack: mines at every tick, includes only the
                             attackers' own transactions (honest votes and rule calls are
                             dropped), keeps its blocks off the radio (a private fork) and
                             releases them when they make a chain longer than the public
                             one (Eyal & Sirer's selfish-mining release rule, below)
7     ``collude``            k colluding robots: mine at every opportunity and include
                             only the colluders' transactions (a censoring cartel)
8     ``sybil``              one robot votes as many: it funds ``sybil_identities`` fresh
                             keys from its own account, registers each as black and votes
                             black with each (classical: forged sender ids, see below).
                             Under PoI with the strobel contract only a key holding its own
                             controller certificate can register: an identity presenting the
                             attacker's certificate is refused (code 18) and never votes
9     ``selfish_uncertified`` style 6 under PoI without a controller certificate: the robot
                             skips enrollment and seals with a certificate it issued
                             itself (PoW and PoA have no certificate: same as style 6)
====  =====================  ===========================================================

Release rule (style 6, per step): ``lead = private height - public height``, where the
public height is the highest block this robot holds that it did not withhold.

* the public chain overtook the private one (lead < 0): fork choice has already moved the
  attacker's head to the public chain; the withheld blocks are abandoned;
* the public chain grew since the last step and lead <= 1: release every withheld block
  (lead 1: the private chain is longer and re-orgs the honest robots; lead 0: a race);
* lead >= ``max_lead``: release (bounds the withheld store).

Classical Sybil: the arena stamps every packet with its true sender
(``arena_sim.arena_node``) and the opinion payload carries no id, so a forged id cannot
reach a receiver; the classical style-8 robot is therefore an ordinary style-5 voter.

No rclpy here; :mod:`epuck_agent.chain_backend` calls the hooks.
"""
from __future__ import annotations

from typing import Dict, Iterable, List, Optional, Tuple

from eth_keys import keys
from eth_utils import keccak

from poi_chain.chain import RobotChain, block_hash_of
from poi_chain.engines.poi import PoIEngine
from poi_chain.errors import TransactionRejected
from poi_chain.gossip import KIND_BLOCK, KIND_BLOCKS, Gossip, decode_blocks, encode_blocks

#: Byzantine style -> chain attack
ATTACK_STYLES: Dict[int, str] = {6: "selfish", 7: "collude", 8: "sybil", 9: "selfish_uncertified"}
ATTACKS = ("none",) + tuple(ATTACK_STYLES.values())
MAX_LEAD = 16  # withheld blocks beyond which a selfish miner releases (bounded store)
SYBIL_FUNDING_WEI = 10**17  # per fresh identity: ~40 votes at 100 gwei and 25k gas
MAX_SYBIL_IDENTITIES = 32


class AttackConfigError(ValueError):
    """An attack parameter is invalid; ``key`` names it."""

    def __init__(self, key: str, value, reason: str) -> None:
        self.key = key
        self.value = value
        super().__init__(f"invalid attack {key}={value!r}: {reason}")


def attack_of_style(style: int) -> str:
    """The chain attack of a Byzantine style (``none`` for styles 0-5)."""
    return ATTACK_STYLES.get(int(style), "none")


def censor(chain: RobotChain, allowed_senders: Iterable[bytes]) -> None:
    """Blocks this chain builds include only transactions of ``allowed_senders``."""
    allowed = frozenset(bytes(a) for a in allowed_senders)
    chain.tx_filter = allowed.__contains__


# ----------------------------------------------------------------------------------- 51 %
class WithholdingGossip(Gossip):
    """Gossip that never puts a withheld block on the radio: not as the robot's own block,
    not as a head relay or announcement, not inside a BLOCKS reply to a sync request."""

    def __init__(self, chain: RobotChain, **kwargs) -> None:
        super().__init__(chain, **kwargs)
        self.withheld: set = set()
        self.packets_suppressed = 0

    def outgoing(self, now_s) -> List[Tuple[int, bytes]]:
        out = []
        for kind, payload in super().outgoing(now_s):
            if kind == KIND_BLOCK and block_hash_of(payload) in self.withheld:
                self.packets_suppressed += 1
                continue
            if kind == KIND_BLOCKS:
                raws = decode_blocks(payload)
                kept = [r for r in raws if block_hash_of(r) not in self.withheld]
                if len(kept) != len(raws):
                    self.packets_suppressed += 1
                    if not kept:
                        continue
                    payload = encode_blocks(kept)
            out.append((kind, payload))
        return out


class SelfishMining:
    """A withheld private fork, released by the rule of the module doc."""

    mines_always = True

    def __init__(self, chain: RobotChain, gossip: WithholdingGossip, max_lead: int = MAX_LEAD) -> None:
        if max_lead < 1:
            raise AttackConfigError("max_lead", max_lead, "must be >= 1")
        self.chain = chain
        self.gossip = gossip
        self.max_lead = int(max_lead)
        self._private: List[Tuple[bytes, bytes]] = []  # (hash, raw) withheld, oldest first
        self._public_height = chain.height
        self._last_public_height = chain.height
        self.blocks_withheld = 0
        self.blocks_released = 0
        self.releases = 0
        self.blocks_abandoned = 0

    def on_sealed(self, raw: bytes, now_s) -> bool:
        """A block I sealed: withhold it (True: the caller must not publish it)."""
        h = block_hash_of(raw)
        self._private.append((h, raw))
        self.gossip.withheld.add(h)
        self.blocks_withheld += 1
        self._decide()
        return True

    def on_step(self, backend, agent_state, tick: int) -> None:
        self._decide()

    @property
    def lead(self) -> int:
        return self.chain.height - self._public_height if self._private else 0

    def _observe_public(self) -> None:
        for h in self.chain.tip_hashes():
            if h not in self.gossip.withheld:
                self._public_height = max(self._public_height, self.chain.get_header(h).block_number)

    def _decide(self) -> None:
        self._observe_public()
        grew = self._public_height > self._last_public_height
        self._last_public_height = self._public_height
        if not self._private:
            return
        if self.chain.head_hash not in self.gossip.withheld:
            # the public chain overtook mine: fork choice already follows it
            self.blocks_abandoned += len(self._private)
            self._private.clear()
            return
        lead = self.chain.height - self._public_height
        if (grew and lead <= 1) or lead >= self.max_lead:
            self._release()

    def _release(self) -> None:
        self.releases += 1
        for h, raw in self._private:
            self.gossip.withheld.discard(h)
            self.gossip.publish_block(raw)
            self.blocks_released += 1
        self._public_height = max(self._public_height, self.chain.height)
        self._last_public_height = self._public_height
        self._private.clear()


class Collusion:
    """Colluders mine at every opportunity; censoring is set on the chain (:func:`censor`)."""

    mines_always = True

    def on_sealed(self, raw: bytes, now_s) -> bool:
        return False

    def on_step(self, backend, agent_state, tick: int) -> None:
        return None


# ----------------------------------------------------------------------------------- Sybil
def sybil_keys(attacker_key: bytes, count: int) -> List[keys.PrivateKey]:
    """``count`` fresh keys only the attacker knows (derived from its own private key)."""
    if isinstance(count, bool) or not isinstance(count, int) or not 0 <= count <= MAX_SYBIL_IDENTITIES:
        raise AttackConfigError("sybil_identities", count, f"must be an int in [0, {MAX_SYBIL_IDENTITIES}]")
    return [keys.PrivateKey(keccak(b"sybil-identity" + bytes(attacker_key) + i.to_bytes(4, "big")))
            for i in range(count)]


class SybilVoting:
    """Fund fresh identities, register each as black, vote black with each (quality 1.0).

    The funding transfers go out from the attacker's own account (its normal nonce order);
    an identity registers once its funds are on the attacker's chain and votes every
    vote period, referencing its own assignment, as an honest robot's vote would."""

    mines_always = False

    def __init__(self, identities: List[keys.PrivateKey], colour: int = 2) -> None:
        self.identities = identities
        self.colour = colour
        self._funded = False
        self._nonce: Dict[bytes, int] = {}
        self._registered: set = set()
        self.sybil_txs_sent = 0
        self.sybil_txs_refused = 0

    def on_sealed(self, raw: bytes, now_s) -> bool:
        return False

    def on_step(self, backend, agent_state, tick: int) -> None:
        if not self.identities:
            return
        if not self._funded:
            self._funded = True
            for key in self.identities:
                backend.send_call(b"", tick, to=key.public_key.to_canonical_address(), value=SYBIL_FUNDING_WEI,
                                  gas=21_000)
            return
        due = backend.vote_due(agent_state, tick)
        for key in self.identities:
            addr = key.public_key.to_canonical_address()
            if backend.chain.balance_of(addr) == 0:
                continue  # funding not on my chain yet
            if addr not in self._registered:
                # on a PoI chain the best it has is its own certificate, which names its own address
                if self._send(backend, key, backend.registration_calldata(self.colour), tick):
                    self._registered.add(addr)
                continue
            if not due:
                continue
            a = backend.contract.decode_assignment(backend.chain.view_call(
                backend.contract.address_bytes, backend.contract.assignment_calldata(addr), sender=addr))
            if a is None or a.opinion == 0:
                continue
            self._send(backend, key, backend.contract.vote_calldata(
                self.colour, 10_000, a.stable_block, a.stable_hash), tick)

    def _send(self, backend, key: keys.PrivateKey, data: bytes, tick: int) -> bool:
        addr = key.public_key.to_canonical_address()
        nonce = max(self._nonce.get(addr, 0), backend.chain.nonce_of(addr))
        raw = backend.contract.signed_tx(
            data, nonce=nonce, chain_id=backend.config.chain_id, private_key=key.to_bytes(), gas=250_000,
            max_fee_per_gas=backend.config.max_fee_per_gas,
            max_priority_fee_per_gas=backend.config.max_priority_fee_per_gas)
        try:
            backend.gossip.publish_tx(raw, backend._now_s(tick))
        except TransactionRejected:
            self.sybil_txs_refused += 1
            return False
        self._nonce[addr] = nonce + 1
        self.sybil_txs_sent += 1
        return True


# ------------------------------------------------------------------- no certificate (PoI)
class SelfCertifiedPoIEngine(PoIEngine):
    """A PoI miner without a controller certificate: it issues one to itself (its own key
    as the "controller") and seals regardless. Every honest validator checks certificates
    against the genesis controller, so each of its blocks is refused (``bad_certificate``)."""

    def __init__(self, key: keys.PrivateKey, chain_id: int, **kwargs) -> None:
        from poi_chain.certificate import issue_certificate

        certificate = issue_certificate(key, key.public_key.to_canonical_address(), serial=1,
                                        expiry_s=2**40, chain_id=chain_id)
        super().__init__(key, certificate, **kwargs)

    def _own_cert_ok(self, view, timestamp: int) -> bool:
        return True  # it does not care what the controller says


def make_attack(attack: str, chain: RobotChain, gossip: Gossip, *, coalition: Iterable[bytes],
                attacker_key: Optional[bytes] = None, sybil_identities: int = 0):
    """The strategy object for ``attack`` (None for ``none``); sets the chain's censoring."""
    if attack not in ATTACKS:
        raise AttackConfigError("attack", attack, f"expected one of {ATTACKS}")
    if attack == "none":
        return None
    if attack in ("selfish", "selfish_uncertified"):
        if not isinstance(gossip, WithholdingGossip):
            raise AttackConfigError("gossip", type(gossip).__name__, "a selfish miner needs a WithholdingGossip")
        censor(chain, coalition)
        return SelfishMining(chain, gossip)
    if attack == "collude":
        censor(chain, coalition)
        return Collusion()
    return SybilVoting(sybil_keys(attacker_key or b"", sybil_identities))


__all__ = ["ATTACK_STYLES", "ATTACKS", "AttackConfigError", "Collusion", "SelfCertifiedPoIEngine",
           "SelfishMining", "SybilVoting", "WithholdingGossip", "attack_of_style", "censor", "make_attack",
           "sybil_keys"]

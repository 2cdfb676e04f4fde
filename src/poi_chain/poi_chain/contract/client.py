"""Python side of the decision contract, with no RPC.

* call data for every function, built from the artifact's ABI with eth-abi;
* signed raw transactions (eth-account) for register / apply_rule / vote / publish;
* decoders for view outputs and event logs, so ``RobotChain.view_call(to, data) -> bytes``
  (or py-evm's ``get_transaction_result``) is all a robot needs;
* genesis placement of the runtime code at ``DECISION_CONTRACT_ADDRESS``;
* pure-Python mirrors of the contracts' pseudo-random draws and rules (used by tests only;
  the hand-worked cases in test_contract_rules_table.py do not use them).
"""
from __future__ import annotations

import functools
from typing import Any, Dict, List, NamedTuple, Optional, Sequence, Tuple, Union

import eth_abi
from eth_account import Account
from eth_utils import keccak, to_canonical_address, to_checksum_address

from . import constants as C
from .build import Artifact, load_artifact

AddressLike = Union[str, bytes]
HashLike = Union[str, bytes]


class Assignment(NamedTuple):
    opinion: int
    stable_block: int
    stable_hash: bytes


class RobotInfo(NamedTuple):
    opinion: int
    quality: int           # fixed point (x 10**4)
    is_byzantine: bool
    vote_count: int        # accepted votes (strobel) / publishes (native)
    last_code: int


class DecodedEvent(NamedTuple):
    name: str
    args: Dict[str, Any]


@functools.lru_cache(maxsize=4096)
def _checksummed(a: AddressLike, _type: type) -> str:
    return to_checksum_address(a)


def _addr(a: AddressLike) -> str:
    try:
        return _checksummed(a, type(a))  # one keccak per address, not one per call
    except TypeError:  # unhashable (bytearray)
        return to_checksum_address(a)


def _b32(h: HashLike) -> bytes:
    if isinstance(h, str):
        h = bytes.fromhex(h[2:] if h.startswith("0x") else h)
    h = bytes(h)
    if len(h) != 32:
        raise ValueError("expected a 32-byte hash")
    return h


def _norm_arg(typ: str, value: Any) -> Any:
    if typ == "address":
        return _addr(value)
    if typ == "bytes32":
        return _b32(value)
    return value


def _post(typ: str, value: Any) -> Any:
    return to_checksum_address(value) if typ == "address" else value


@functools.lru_cache(maxsize=4096)
def _encode_call(selector: bytes, inputs: Tuple[str, ...], values: Tuple[Any, ...], types: tuple) -> bytes:
    """ABI call data, memoised: every robot of a composed run asks the same views (each robot's
    end-of-run flags are n calls of is_byzantine, n^2 encodings for n robots without it).
    ``types`` keys the memo too: True == 1, but eth_abi may treat them differently."""
    return selector + eth_abi.encode(list(inputs), list(values))


class _Fn(NamedTuple):
    name: str
    selector: bytes
    inputs: Tuple[str, ...]
    outputs: Tuple[str, ...]


class _Ev(NamedTuple):
    name: str
    topic: bytes
    fields: Tuple[Tuple[str, str, bool], ...]     # (name, type, indexed)


class DecisionContract:
    """ABI encoding/decoding and transaction signing for one decision contract."""

    def __init__(self, artifact: Union[Artifact, str], address: AddressLike = C.DECISION_CONTRACT_ADDRESS):
        if isinstance(artifact, str):
            artifact = load_artifact(artifact)
        self.artifact = artifact
        self.mode = artifact.mode
        self.address = _addr(address)
        self.address_bytes = to_canonical_address(address)
        self._fns: Dict[str, _Fn] = {}
        self._events: Dict[bytes, _Ev] = {}
        for item in artifact.abi:
            if item["type"] == "function":
                ins = tuple(i["type"] for i in item["inputs"])
                sig = f"{item['name']}({','.join(ins)})"
                self._fns[item["name"]] = _Fn(item["name"], keccak(text=sig)[:4], ins,
                                             tuple(o["type"] for o in item["outputs"]))
            elif item["type"] == "event":
                fields = tuple((i["name"], i["type"], bool(i["indexed"])) for i in item["inputs"])
                sig = f"{item['name']}({','.join(t for _, t, _ in fields)})"
                topic = keccak(text=sig)
                self._events[topic] = _Ev(item["name"], topic, fields)

    # ------------------------------------------------------------------ generic
    @property
    def functions(self) -> List[str]:
        return sorted(self._fns)

    def _fn(self, name: str) -> _Fn:
        try:
            return self._fns[name]
        except KeyError:
            raise AttributeError(f"mode {self.mode!r} contract has no function {name!r}") from None

    def calldata(self, name: str, *args: Any) -> bytes:
        fn = self._fn(name)
        if len(args) != len(fn.inputs):
            raise TypeError(f"{name} takes {len(fn.inputs)} arguments, got {len(args)}")
        values = tuple(_norm_arg(t, a) for t, a in zip(fn.inputs, args))
        try:
            return _encode_call(fn.selector, fn.inputs, values, tuple(map(type, values)))
        except TypeError:  # an unhashable argument (a list): encode without the memo
            return fn.selector + eth_abi.encode(list(fn.inputs), list(values))

    def decode(self, name: str, data: bytes) -> Tuple[Any, ...]:
        """Decode the return data of function ``name`` (always a tuple; addresses checksummed)."""
        outs = self._fn(name).outputs
        return tuple(_post(t, v) for t, v in zip(outs, eth_abi.decode(list(outs), bytes(data))))

    def decode_one(self, name: str, data: bytes) -> Any:
        return self.decode(name, data)[0]

    # ------------------------------------------------------------------ call data: views
    def _rule_args(self, name: str, rule: int, quality: Optional[int]) -> Tuple[int, ...]:
        """(rule, quality) for strobel, (rule,) for native: strobel's rules take the caller's
        current quality (fixed point), native's read the published one."""
        if self.mode == "strobel" and quality is None:
            raise TypeError(f"strobel {name} needs the caller's current quality (fixed point, 0..10000)")
        if self.mode != "strobel" and quality is not None:
            raise TypeError(f"{self.mode} {name} takes no quality (the contract reads the published one)")
        return (rule,) if quality is None else (rule, quality)

    def ask_calldata(self, rule: int, quality: Optional[int] = None) -> bytes:
        """Preview of apply_rule for the sender. strobel: ``quality`` = the caller's current
        quality (fixed point), required; native: no quality."""
        return self.calldata("ask", *self._rule_args("ask", rule, quality))

    def decode_ask(self, data: bytes) -> int:
        return self.decode_one("ask", data)

    def ask_for_calldata(self, robot: AddressLike, rule: int, quality: Optional[int] = None) -> bytes:
        """``ask`` for any robot (view_call's default sender works); same ``quality`` rule as ``ask``."""
        return self.calldata("ask_for", robot, *self._rule_args("ask_for", rule, quality))

    def decode_ask_for(self, data: bytes) -> int:
        return self.decode_one("ask_for", data)

    def robot_info_calldata(self, robot: AddressLike) -> bytes:
        return self.calldata("robot_info", robot)

    def decode_robot_info(self, data: bytes) -> RobotInfo:
        return RobotInfo(*self.decode("robot_info", data))

    def opinion_of_calldata(self, robot: AddressLike) -> bytes:
        return self.calldata("opinion_of", robot)

    def decode_opinion_of(self, data: bytes) -> int:
        return self.decode_one("opinion_of", data)

    def is_byzantine_calldata(self, robot: AddressLike) -> bytes:
        return self.calldata("is_byzantine", robot)

    def decode_is_byzantine(self, data: bytes) -> bool:
        return self.decode_one("is_byzantine", data)

    def vote_count_calldata(self, robot: AddressLike) -> bytes:
        return self.calldata("vote_count", robot)

    def decode_vote_count(self, data: bytes) -> int:
        return self.decode_one("vote_count", data)

    def counts_calldata(self) -> bytes:
        return self.calldata("counts")

    def decode_counts(self, data: bytes) -> Tuple[int, int]:
        """(white, black): accepted votes (strobel) / robots currently of that colour (native)."""
        return self.decode("counts", data)

    # strobel only
    def assignment_calldata(self, robot: AddressLike) -> bytes:
        return self.calldata("assignment", robot)

    def decode_assignment(self, data: bytes) -> Assignment:
        return Assignment(*self.decode("assignment", data))

    # ------------------------------------------------------------------ storage reads
    # A getter that only returns stored words reads the same from the state trie as from an
    # EVM call (~5 ms of py-evm a call); a robot asks for its assignment at every new head.
    def storage_slot(self, variable: str, *keys: Union[int, bytes]) -> int:
        """The slot of ``variable`` (``variable[k1][k2]...`` for a HashMap): Vyper keeps a
        HashMap entry at keccak256(slot ++ key), each key a 32-byte word."""
        try:
            slot = self.artifact.storage_slots[variable]
        except KeyError:
            raise KeyError(f"no storage variable {variable!r} in contract {self.mode!r}") from None
        for key in keys:
            word = key.rjust(32, b"\0") if isinstance(key, (bytes, bytearray)) else int(key).to_bytes(32, "big")
            slot = int.from_bytes(keccak(slot.to_bytes(32, "big") + bytes(word)), "big")
        return slot

    def assignment_from_storage(self, read_slot, robot: AddressLike) -> Assignment:
        """What ``assignment(robot)`` returns, from ``read_slot(slot) -> int`` (the contract's
        storage at some state): colour in the low byte of last_assignment, stable block above."""
        key = to_canonical_address(robot)
        packed = read_slot(self.storage_slot("last_assignment", key))
        stable_hash = read_slot(self.storage_slot("last_assignment_hash", key)).to_bytes(32, "big")
        return Assignment(packed & 0xFF, packed >> 8, stable_hash)

    def robot_count_from_storage(self, read_slot) -> int:
        """What ``robot_count()`` returns (robots registered), from ``read_slot``."""
        return read_slot(self.storage_slot("robot_count"))

    def stable_block_calldata(self) -> bytes:
        return self.calldata("stable_block")

    def decode_stable_block(self, data: bytes) -> Tuple[int, bytes]:
        return self.decode("stable_block", data)

    # ------------------------------------------------------------------ call data: transactions
    def register_calldata(self, opinion: int) -> bytes:
        return self.calldata("register", opinion)

    def register_certified_calldata(self, opinion: int, certificate: bytes) -> bytes:
        """strobel on a chain with a controller: register with the sender's own certificate
        (``poi_chain.certificate`` bytes; decoded here, checked by the contract)."""
        from ..certificate import decode_certificate

        _version, _chain_id, _robot, serial, expiry_s, sig = decode_certificate(certificate)
        return self.calldata("register_certified", opinion, serial, expiry_s, sig[64], sig[0:32], sig[32:64])

    def controller_calldata(self) -> bytes:
        return self.calldata("controller")

    def decode_controller(self, data: bytes) -> Optional[bytes]:
        """The controller whose certificates admit voters; None when registration is open."""
        addr = to_canonical_address(self.decode_one("controller", data))
        return None if addr == bytes(20) else addr

    def apply_rule_calldata(self, rule: int, quality: int) -> bytes:
        """strobel: apply ``rule`` with the caller's CURRENT quality (fixed point, 0..10000;
        DC adopts a sampled vote only if its quality is strictly greater; > 10000 is
        rejected with code 14)."""
        return self.calldata("apply_rule", rule, quality)

    def vote_calldata(self, opinion: int, quality: int, stable_block_number: int, stable_block_hash: HashLike) -> bytes:
        return self.calldata("vote", opinion, quality, stable_block_number, stable_block_hash)

    def publish_calldata(self, opinion: int, quality: int) -> bytes:
        return self.calldata("publish", opinion, quality)

    def decode_code(self, data: bytes) -> int:
        """Return value of a mined vote / publish / register (a result code) or apply_rule (a colour)."""
        return eth_abi.decode(["uint8"], bytes(data))[0]

    # ------------------------------------------------------------------ signed transactions
    def signed_tx(self, data: bytes, *, nonce: int, chain_id: int, private_key: Union[bytes, str], gas: int,
                  gas_price: Optional[int] = None, max_fee_per_gas: Optional[int] = None,
                  max_priority_fee_per_gas: Optional[int] = None, to: Optional[AddressLike] = "self",
                  value: int = 0) -> bytes:
        """Signed raw transaction bytes. Legacy (EIP-155) with ``gas_price``; EIP-1559 (type 2)
        with ``max_fee_per_gas`` (priority fee defaults to 0). ``to=None`` makes a contract creation."""
        tx: Dict[str, Any] = {"nonce": nonce, "gas": gas, "value": value, "data": bytes(data), "chainId": chain_id}
        if to == "self":
            tx["to"] = self.address
        elif to is not None:
            tx["to"] = _addr(to)
        if max_fee_per_gas is not None:
            tx["type"] = 2
            tx["maxFeePerGas"] = max_fee_per_gas
            tx["maxPriorityFeePerGas"] = max_priority_fee_per_gas or 0
        elif gas_price is not None:
            tx["gasPrice"] = gas_price
        else:
            raise ValueError("give gas_price (legacy) or max_fee_per_gas (EIP-1559)")
        return bytes(Account.sign_transaction(tx, private_key).raw_transaction)

    def register_tx(self, opinion: int, *, gas: int = 250_000, **tx: Any) -> bytes:
        return self.signed_tx(self.register_calldata(opinion), gas=gas, **tx)

    def register_certified_tx(self, opinion: int, certificate: bytes, *, gas: int = 250_000, **tx: Any) -> bytes:
        return self.signed_tx(self.register_certified_calldata(opinion, certificate), gas=gas, **tx)

    def apply_rule_tx(self, rule: int, quality: int, *, gas: int = 250_000, **tx: Any) -> bytes:
        return self.signed_tx(self.apply_rule_calldata(rule, quality), gas=gas, **tx)

    def vote_tx(self, opinion: int, quality: int, stable_block_number: int, stable_block_hash: HashLike, *,
                nonce: int, chain_id: int, private_key: Union[bytes, str], gas: int = 200_000, **fees: Any) -> bytes:
        return self.signed_tx(self.vote_calldata(opinion, quality, stable_block_number, stable_block_hash),
                              nonce=nonce, chain_id=chain_id, private_key=private_key, gas=gas, **fees)

    def publish_tx(self, opinion: int, quality: int, *, nonce: int, chain_id: int,
                   private_key: Union[bytes, str], gas: int = 200_000, **fees: Any) -> bytes:
        return self.signed_tx(self.publish_calldata(opinion, quality),
                              nonce=nonce, chain_id=chain_id, private_key=private_key, gas=gas, **fees)

    def deploy_tx(self, *, gas: int = 1_500_000, controller: Optional[bytes] = None, **tx: Any) -> bytes:
        """Contract-creation transaction (alternative to genesis placement); strobel's
        constructor gets ``controller`` (None: the zero address, open registration)."""
        code = strobel_init_code(controller) if self.artifact.mode == "strobel" else self.artifact.bytecode
        return self.signed_tx(code, to=None, gas=gas, **tx)

    # ------------------------------------------------------------------ events
    def decode_log(self, topics: Sequence[Union[int, bytes]], data: bytes) -> Optional[DecodedEvent]:
        """Decode one log of this contract (py-evm ``Log.topics`` are ints). None if unknown."""
        tops = [t.to_bytes(32, "big") if isinstance(t, int) else bytes(t) for t in topics]
        if not tops or tops[0] not in self._events:
            return None
        ev = self._events[tops[0]]
        plain = [(n, t) for n, t, ix in ev.fields if not ix]
        values = {n: _post(t, v) for (n, t), v in zip(plain, eth_abi.decode([t for _, t in plain], bytes(data)))}
        for (n, t, ix), topic in zip([f for f in ev.fields if f[2]], tops[1:]):
            values[n] = _post(t, eth_abi.decode([t], topic)[0])
        return DecodedEvent(ev.name, {n: values[n] for n, _, _ in ev.fields})

    def decode_logs(self, logs: Sequence[Any]) -> List[DecodedEvent]:
        """Decode the logs of a py-evm receipt (objects with .address, .topics, .data) emitted by this contract."""
        out = []
        for log in logs:
            if bytes(log.address) != self.address_bytes:
                continue
            ev = self.decode_log(log.topics, log.data)
            if ev is not None:
                out.append(ev)
        return out


# ---------------------------------------------------------------------- genesis placement
def genesis_account(artifact: Union[Artifact, str],
                    address: AddressLike = C.DECISION_CONTRACT_ADDRESS) -> Tuple[bytes, bytes, Dict[int, int]]:
    """(20-byte address, runtime code, storage) for placing the contract in genesis state.

    The runtime code as compiled, constructor not run: all storage starts at zero and
    strobel's ``controller`` is empty (open registration, as on PoW and PoA chains). The
    economy's constructor runs with the default ``EconomyParams`` and no controller.
    """
    if isinstance(artifact, str):
        artifact = load_artifact(artifact)
    if artifact.mode == "economy":  # its constants are immutables: the constructor must run
        from .economy_params import economy_runtime

        return to_canonical_address(address), economy_runtime(), {}
    return to_canonical_address(address), artifact.runtime_bytecode, {}


def strobel_init_code(controller: Optional[AddressLike]) -> bytes:
    """strobel's init code with its constructor argument (None: the zero address, open registration)."""
    return load_artifact("strobel").bytecode + eth_abi.encode(["address"], [_addr(controller or bytes(20))])


def certified_runtime(controller: AddressLike) -> bytes:
    """strobel's runtime code with its constructor run for ``controller`` (a Proof of Identity
    chain: only robots holding that controller's certificate can register and vote)."""
    return _certified_runtime(bytes(to_canonical_address(controller)))


@functools.lru_cache(maxsize=16)
def _certified_runtime(controller: bytes) -> bytes:
    from ..genesis import run_constructor

    runtime, storage = run_constructor(strobel_init_code(controller))
    if storage:  # the constructor only sets an immutable (kept in the code)
        raise ValueError("strobel's constructor wrote storage; genesis placement would lose it")
    return runtime


def genesis_state(artifact: Union[Artifact, str],
                  address: AddressLike = C.DECISION_CONTRACT_ADDRESS) -> Dict[bytes, Dict[str, Any]]:
    """py-evm ``genesis_state`` entry: ``{address: {balance, nonce, code, storage}}``.

    nonce 1 as for an account created by CREATE (EIP-161)."""
    addr, code, storage = genesis_account(artifact, address)
    return {addr: {"balance": 0, "nonce": 1, "code": code, "storage": storage}}


# ---------------------------------------------------------------------- pure-Python mirrors
def _rand(seed: bytes, i: int) -> int:
    return int.from_bytes(keccak(seed + i.to_bytes(32, "big")), "big")


def strobel_draw(stable_hash: HashLike, robot: AddressLike, n_votes: int) -> Tuple[int, int, int]:
    """(i1, i2, pick) as drawn by strobel.vy for ``robot`` from the ``n_votes`` votes mined in
    the stable block whose hash is ``stable_hash``; DMVD/DC use vote i1 if pick == 0 else i2."""
    seed = keccak(_b32(stable_hash) + to_canonical_address(robot))
    return _rand(seed, 0) % n_votes, _rand(seed, 1) % n_votes, _rand(seed, 2) % 2


def strobel_rule(rule: int, own: int, quality: int, votes: Sequence[Tuple[int, int]],
                 stable_hash: HashLike, robot: AddressLike) -> int:
    """Mirror of strobel.vy ``_outcome`` for a registered robot. ``own``: its assigned colour;
    ``quality``: the quality passed to apply_rule/ask (its current one); ``votes``:
    (colour, quality) of the votes mined in the stable block, in mining order."""
    if rule not in (C.RULE_DMVD, C.RULE_DC, C.RULE_DMMD) or quality > C.QUALITY_SCALE:
        return C.NO_COLOUR
    if not votes:
        return own
    i1, i2, pick = strobel_draw(stable_hash, robot, len(votes))
    v1, v2 = votes[i1], votes[i2]
    if rule == C.RULE_DMMD:
        cols = [v1[0], v2[0], own]
        w, b = cols.count(C.WHITE), cols.count(C.BLACK)
        return C.WHITE if w > b else C.BLACK if b > w else own
    s = v1 if pick == 0 else v2
    if rule == C.RULE_DMVD:
        return s[0]
    return s[0] if s[1] > quality else own


def native_pick(prev_hash: HashLike, robot: AddressLike, n_robots: int, own_position: Optional[int]) -> Optional[int]:
    """Index (publication order) of the other robot native.vy samples for ``robot``;
    ``prev_hash`` = hash of the block before the executing one (the head in a view call);
    ``own_position`` = the robot's 0-based index, None if it never published."""
    m = n_robots - (1 if own_position is not None else 0)
    if m <= 0:
        return None
    r = int.from_bytes(keccak(_b32(prev_hash) + to_canonical_address(robot)), "big") % m
    if own_position is not None and r >= own_position:
        r += 1
    return r


def native_rule(rule: int, robot_index: Optional[int], opinions: Sequence[Tuple[int, int]],
                prev_hash: HashLike, robot: AddressLike) -> int:
    """Mirror of native.vy ``_outcome``. ``opinions``: (colour, quality) of every robot that
    published, in publication order; ``robot_index`` the caller's index in it (or None)."""
    own, own_q = opinions[robot_index] if robot_index is not None else (C.NO_COLOUR, 0)
    if rule == C.RULE_DMMD:
        w = sum(1 for c, _ in opinions if c == C.WHITE)
        b = sum(1 for c, _ in opinions if c == C.BLACK)
        return C.WHITE if w > b else C.BLACK if b > w else own
    if rule not in (C.RULE_DMVD, C.RULE_DC):
        return C.NO_COLOUR
    j = native_pick(prev_hash, robot, len(opinions), robot_index)
    if j is None:
        return own
    c, q = opinions[j]
    if rule == C.RULE_DMVD:
        return c
    return c if q > own_q else own


def swarm_genesis(engine_name: str, contract: str, chain_id: int, addresses: Sequence[bytes],
                  controller: Optional[bytes], economy: Optional[Any] = None):
    """(genesis, artifact) of a swarm's chain, as every robot builds it: ``addresses`` fund and
    sign, ``contract`` (``load_artifact`` name) is placed at the decision address; a PoI strobel
    chain with a controller holds the certified runtime (one identity, one vote). ``economy``:
    the ``economy.EconomyParams`` of contract "economy" (None: the defaults); on a PoI chain
    with a controller only certified robots register (one identity, one balance)."""
    from ..genesis import GenesisConfig, build_genesis

    artifact = load_artifact(contract)
    code = artifact.runtime_bytecode
    if economy is not None and contract != "economy":
        raise ValueError(f"economy parameters given for contract {contract!r}")
    if engine_name == "poi" and contract == "strobel" and controller is not None:
        code = certified_runtime(controller)  # voters need the controller's certificate
    if contract == "economy":
        from .economy_params import EconomyParams, economy_runtime

        certifier = controller if engine_name == "poi" else None
        code = economy_runtime(economy if economy is not None else EconomyParams(), certifier)
    genesis = build_genesis(GenesisConfig(
        chain_id=int(chain_id), accounts=tuple(addresses), signers=tuple(addresses), controller=controller,
        contract_code=code))
    return genesis, artifact

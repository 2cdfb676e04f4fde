"""The standard Ethereum read methods on one rebuilt (or live) robot chain.

Answers follow the execution API spec (hex quantities, 0x data, ``null`` for an unknown block
or transaction) so that web3.py, ethers or curl read them as they read geth's. The chain is
read only: every method that would sign, send or mine is refused with -32601 and a message
saying this chain is a replay. Each method's parameters are parsed strictly (:mod:`.params`).
"""
from __future__ import annotations

from collections import OrderedDict
from typing import Any, Callable, Dict, List, Optional

from .params import BLOCK_TAGS, InvalidParams, address, boolean, data, hash32, quantity

__all__ = ["ChainMethods", "ReadOnly", "RpcFailure", "WRITE_METHODS", "MAX_LOGS", "MAX_CALL_GAS"]

#: methods that would change a chain or use a key: refused, never served
WRITE_METHODS = ("eth_sendRawTransaction", "eth_sendTransaction", "eth_sign", "eth_signTransaction",
                 "eth_signTypedData", "eth_signTypedData_v3", "eth_signTypedData_v4", "personal_sign",
                 "personal_sendTransaction", "personal_unlockAccount", "eth_submitWork", "eth_submitHashrate",
                 "miner_start", "miner_stop", "debug_setHead")
#: logs one eth_getLogs answer holds at most (geth-like providers cap it the same way)
MAX_LOGS = 10_000
#: gas one eth_call may burn (the contract's views need under 1 M)
MAX_CALL_GAS = 50_000_000
DEFAULT_CALL_GAS = 10_000_000
#: addresses / alternatives per topic position one log filter may list
MAX_FILTER_VALUES = 64
#: decoded blocks (and their receipts) kept for repeated questions
BLOCK_CACHE = 256
CLIENT_VERSION = "poi-swarm-chain-rpc/0.1.0"
WRITE_REFUSED = -32601
SERVER_ERROR = -32000
LIMIT_EXCEEDED = -32005


class RpcFailure(Exception):
    """An error answer with its JSON-RPC code (not a parameter error)."""

    def __init__(self, code: int, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


class ReadOnly(RpcFailure):
    def __init__(self, method: str, what: str) -> None:
        super().__init__(WRITE_REFUSED, f"{method} is not available: {what} is read-only "
                                        "(no transaction is sent, signed or mined here)")


def _q(n: int) -> str:
    return hex(int(n))


def _d(b: bytes) -> str:
    return "0x" + bytes(b).hex()


def _word(n: int) -> str:
    return "0x" + int(n).to_bytes(32, "big").hex()


def _args(method: str, args: tuple, required: int, total: int) -> list:
    if not required <= len(args) <= total:
        want = f"{required}" if required == total else f"{required} to {total}"
        raise InvalidParams(f"{method}: expected {want} parameters, got {len(args)}")
    return list(args) + [None] * (total - len(args))


class ChainMethods:
    """``ChainMethods(chain, description).table()`` -> {method name: function(*params)}.

    ``chain`` is a :class:`poi_chain.chain.RobotChain`; ``description`` names it in messages
    and in ``web3_clientVersion`` (``replay of run X, robot N``)."""

    def __init__(self, chain: Any, description: str) -> None:
        self.chain = chain
        self.description = description
        # a block and its receipts never change for a given hash: keep the recent ones decoded
        self._blocks: "OrderedDict[bytes, Any]" = OrderedDict()
        self._block_receipts: "OrderedDict[bytes, list]" = OrderedDict()

    @staticmethod
    def _remember(cache: "OrderedDict[bytes, Any]", key: bytes, value: Any) -> Any:
        cache[key] = value
        if len(cache) > BLOCK_CACHE:
            cache.popitem(last=False)
        return value

    def _block(self, block_hash: bytes):
        block = self._blocks.get(block_hash)
        if block is None:
            block = self._remember(self._blocks, block_hash, self.chain.get_block(block_hash))
        return block

    # -- table ---------------------------------------------------------------------------
    def table(self) -> Dict[str, Callable[..., Any]]:
        methods: Dict[str, Callable[..., Any]] = {
            "web3_clientVersion": self.web3_clientVersion,
            "net_version": self.net_version,
            "net_listening": self.net_listening,
            "eth_chainId": self.eth_chainId,
            "eth_syncing": self.eth_syncing,
            "eth_accounts": self.eth_accounts,
            "eth_blockNumber": self.eth_blockNumber,
            "eth_getBlockByNumber": self.eth_getBlockByNumber,
            "eth_getBlockByHash": self.eth_getBlockByHash,
            "eth_getTransactionByHash": self.eth_getTransactionByHash,
            "eth_getTransactionReceipt": self.eth_getTransactionReceipt,
            "eth_getBalance": self.eth_getBalance,
            "eth_getCode": self.eth_getCode,
            "eth_getStorageAt": self.eth_getStorageAt,
            "eth_getTransactionCount": self.eth_getTransactionCount,
            "eth_call": self.eth_call,
            "eth_getLogs": self.eth_getLogs,
        }
        for name in WRITE_METHODS:
            methods[name] = self._refuser(name)
        return methods

    def _refuser(self, name: str) -> Callable[..., Any]:
        def refuse(*args: Any) -> Any:
            raise ReadOnly(name, self.description)
        return refuse

    # -- identity ------------------------------------------------------------------------
    def web3_clientVersion(self, *args: Any) -> str:
        _args("web3_clientVersion", args, 0, 0)
        return f"{CLIENT_VERSION} ({self.description})"

    def net_version(self, *args: Any) -> str:
        _args("net_version", args, 0, 0)
        return str(self.chain.chain_id)

    def net_listening(self, *args: Any) -> bool:
        _args("net_listening", args, 0, 0)
        return False  # a replay has no peers

    def eth_chainId(self, *args: Any) -> str:
        _args("eth_chainId", args, 0, 0)
        return _q(self.chain.chain_id)

    def eth_syncing(self, *args: Any) -> bool:
        _args("eth_syncing", args, 0, 0)
        return False

    def eth_accounts(self, *args: Any) -> list:
        _args("eth_accounts", args, 0, 0)
        return []  # no key is held here

    def eth_blockNumber(self, *args: Any) -> str:
        _args("eth_blockNumber", args, 0, 0)
        return _q(self.chain.height)

    # -- blocks --------------------------------------------------------------------------
    def _number_of(self, tag: Any, name: str) -> Optional[int]:
        """A block tag or number -> a block number (None: beyond the head)."""
        if tag in BLOCK_TAGS:
            return 0 if tag == "earliest" else self.chain.height
        n = quantity(tag, name)
        return n if n <= self.chain.height else None

    def _hash_at(self, number: int) -> bytes:
        """The served chain's block at ``number`` (at most the head's): the number index, or,
        where a followed robot's head moves left it without that number, the head's ancestor."""
        block_hash = self.chain.canonical_hash(number)
        if block_hash is not None:
            return block_hash
        header = self.chain.head
        while header is not None and header.block_number > number:
            header = self.chain.get_header(header.parent_hash)
        if header is None or header.block_number != number:
            raise RpcFailure(SERVER_ERROR, f"block {number} is not on the served chain")
        return header.hash

    def _header_at(self, tag: Any, name: str = "block"):
        """A state method's block parameter (tag, number or EIP-1898 object) -> header."""
        if tag is None:
            tag = "latest"
        if isinstance(tag, dict):
            if set(tag) - {"blockHash", "blockNumber", "requireCanonical"} or len(
                    set(tag) & {"blockHash", "blockNumber"}) != 1:
                raise InvalidParams(f"{name}: expected {{\"blockHash\": ...}} or {{\"blockNumber\": ...}}, "
                                    f"got keys {sorted(tag)[:8]}")
            if "blockHash" in tag:
                header = self.chain.get_header(hash32(tag["blockHash"], f"{name}.blockHash"))
                if header is None or self.chain.canonical_hash(header.block_number) != header.hash:
                    raise RpcFailure(SERVER_ERROR, f"header not found: {tag['blockHash']}")
                return header
            tag = tag["blockNumber"]
        number = self._number_of(tag, name)
        if number is None:
            raise RpcFailure(SERVER_ERROR, f"header not found: block {tag} is beyond the head "
                                           f"#{self.chain.height}")
        return self.chain.get_header(self._hash_at(number))

    def _canonical_block(self, block_hash: bytes):
        header = self.chain.get_header(block_hash)
        if header is None or self.chain.canonical_hash(header.block_number) != block_hash:
            return None
        return self._block(block_hash)

    def eth_getBlockByNumber(self, *args: Any) -> Optional[dict]:
        tag, full = _args("eth_getBlockByNumber", args, 2, 2)
        number = self._number_of(tag, "block")
        full = boolean(full, "full transactions")
        if number is None:
            return None
        return self._block_json(self._block(self._hash_at(number)), full)

    def eth_getBlockByHash(self, *args: Any) -> Optional[dict]:
        h, full = _args("eth_getBlockByHash", args, 2, 2)
        block = self._canonical_block(hash32(h, "block hash"))
        full = boolean(full, "full transactions")
        return None if block is None else self._block_json(block, full)

    def _block_json(self, block, full: bool) -> dict:
        import rlp

        h = block.header
        txs: List[Any] = [self._tx_json(tx, block, i) if full else _d(tx.hash)
                          for i, tx in enumerate(block.transactions)]
        return {
            "number": _q(h.block_number), "hash": _d(h.hash), "parentHash": _d(h.parent_hash),
            "nonce": _d(h.nonce), "mixHash": _d(h.mix_hash), "sha3Uncles": _d(h.uncles_hash),
            "logsBloom": _d(int(h.bloom).to_bytes(256, "big")), "transactionsRoot": _d(h.transaction_root),
            "stateRoot": _d(h.state_root), "receiptsRoot": _d(h.receipt_root), "miner": _d(h.coinbase),
            "difficulty": _q(h.difficulty), "totalDifficulty": _q(self.chain.score(h.hash)),
            "extraData": _d(h.extra_data), "size": _q(len(rlp.encode(block))), "gasLimit": _q(h.gas_limit),
            "gasUsed": _q(h.gas_used), "timestamp": _q(h.timestamp), "baseFeePerGas": _q(h.base_fee_per_gas),
            "transactions": txs, "uncles": [],
        }

    # -- transactions --------------------------------------------------------------------
    def _located(self, tx_hash: bytes):
        loc = self.chain.tx_location(tx_hash)
        if loc is None:
            return None
        number, index = loc
        block_hash = self.chain.canonical_hash(number)
        if block_hash is None:
            return None
        block = self._block(block_hash)
        if index >= len(block.transactions) or block.transactions[index].hash != tx_hash:
            return None
        return block, index

    def _tx_json(self, tx, block, index: int) -> dict:
        h = block.header
        typed = getattr(tx, "type_id", None)
        out = {
            "hash": _d(tx.hash), "nonce": _q(tx.nonce), "blockHash": _d(h.hash), "blockNumber": _q(h.block_number),
            "transactionIndex": _q(index), "from": _d(tx.sender), "to": None if not tx.to else _d(tx.to),
            "value": _q(tx.value), "gas": _q(tx.gas), "input": _d(tx.data), "r": _q(tx.r), "s": _q(tx.s),
            "type": _q(typed or 0), "gasPrice": _q(self._effective_gas_price(tx, h)),
        }
        if typed:
            out.update({"chainId": _q(tx.chain_id), "yParity": _q(tx.y_parity), "v": _q(tx.y_parity),
                        "accessList": [{"address": _d(a), "storageKeys": [_word(k) for k in keys]}
                                       for a, keys in tx.access_list]})
            if typed == 2:
                out.update({"maxFeePerGas": _q(tx.max_fee_per_gas),
                            "maxPriorityFeePerGas": _q(tx.max_priority_fee_per_gas)})
        else:
            out["v"] = _q(tx.v)
        return out

    @staticmethod
    def _effective_gas_price(tx, header) -> int:
        if getattr(tx, "type_id", None) == 2:
            return min(tx.max_fee_per_gas, header.base_fee_per_gas + tx.max_priority_fee_per_gas)
        return tx.gas_price

    def eth_getTransactionByHash(self, *args: Any) -> Optional[dict]:
        (h,) = _args("eth_getTransactionByHash", args, 1, 1)
        found = self._located(hash32(h, "transaction hash"))
        return None if found is None else self._tx_json(found[0].transactions[found[1]], *found)

    def _receipts(self, block) -> list:
        receipts = self._block_receipts.get(block.hash)
        if receipts is None:
            receipts = self._remember(self._block_receipts, block.hash,
                                      [self.chain.receipt_of(tx.hash) for tx in block.transactions])
        return receipts

    def _receipt_json(self, block, index: int, receipts: list) -> dict:
        tx = block.transactions[index]
        r = receipts[index]
        h = block.header
        before = receipts[index - 1].gas_used if index else 0
        first_log = sum(len(x.logs) for x in receipts[:index])
        status = 1 if r.state_root == b"\x01" else 0
        return {
            "transactionHash": _d(tx.hash), "transactionIndex": _q(index), "blockHash": _d(h.hash),
            "blockNumber": _q(h.block_number), "from": _d(tx.sender), "to": None if not tx.to else _d(tx.to),
            "cumulativeGasUsed": _q(r.gas_used), "gasUsed": _q(r.gas_used - before),
            "effectiveGasPrice": _q(self._effective_gas_price(tx, h)), "contractAddress": None,
            "logs": [self._log_json(log, block, index, first_log + k) for k, log in enumerate(r.logs)],
            "logsBloom": _d(int(r.bloom).to_bytes(256, "big")), "status": _q(status),
            "type": _q(getattr(tx, "type_id", None) or 0),
        }

    def eth_getTransactionReceipt(self, *args: Any) -> Optional[dict]:
        (h,) = _args("eth_getTransactionReceipt", args, 1, 1)
        found = self._located(hash32(h, "transaction hash"))
        if found is None:
            return None
        block, index = found
        return self._receipt_json(block, index, self._receipts(block))

    @staticmethod
    def _log_json(log, block, tx_index: int, log_index: int) -> dict:
        h = block.header
        return {"address": _d(log.address), "topics": [_word(t) for t in log.topics], "data": _d(log.data),
                "blockNumber": _q(h.block_number), "blockHash": _d(h.hash),
                "transactionHash": _d(block.transactions[tx_index].hash), "transactionIndex": _q(tx_index),
                "logIndex": _q(log_index), "removed": False}

    # -- state ---------------------------------------------------------------------------
    def _state(self, header):
        # the state at any canonical block, as ChainReader builds its head state
        return self.chain.vm_class.build_state(self.chain._db, header, self.chain._chain_context, ())

    def eth_getBalance(self, *args: Any) -> str:
        a, tag = _args("eth_getBalance", args, 1, 2)
        who = address(a, "address")
        return _q(self._state(self._header_at(tag)).get_balance(who))

    def eth_getTransactionCount(self, *args: Any) -> str:
        a, tag = _args("eth_getTransactionCount", args, 1, 2)
        who = address(a, "address")
        return _q(self._state(self._header_at(tag)).get_nonce(who))

    def eth_getCode(self, *args: Any) -> str:
        a, tag = _args("eth_getCode", args, 1, 2)
        who = address(a, "address")
        return _d(self._state(self._header_at(tag)).get_code(who))

    def eth_getStorageAt(self, *args: Any) -> str:
        a, slot, tag = _args("eth_getStorageAt", args, 2, 3)
        who = address(a, "address")
        position = quantity(slot, "storage slot") if not (isinstance(slot, str) and len(slot) == 66) \
            else int.from_bytes(hash32(slot, "storage slot"), "big")
        return _word(self._state(self._header_at(tag)).get_storage(who, position))

    def eth_call(self, *args: Any) -> str:
        from poi_chain.chain import ViewCallFailed
        from poi_chain.errors import ChainError

        call, tag = _args("eth_call", args, 1, 3)[:2]  # a third (state overrides) is refused below
        if len(args) == 3 and args[2] not in (None, {}):
            raise InvalidParams("eth_call: state overrides are not supported")
        if not isinstance(call, dict):
            raise InvalidParams(f"call: expected a transaction object, got {type(call).__name__}")
        known = {"to", "from", "data", "input", "gas", "gasPrice", "maxFeePerGas", "maxPriorityFeePerGas",
                 "value", "nonce", "type", "chainId", "accessList"}
        unknown = sorted(set(call) - known)
        if unknown:
            raise InvalidParams(f"call: unknown field(s) {', '.join(unknown[:8])}")
        if call.get("to") is None:
            raise InvalidParams("call.to: required (contract creation is not simulated)")
        to = address(call["to"], "call.to")
        sender = address(call["from"], "call.from") if call.get("from") is not None else bytes(20)
        if "data" in call and "input" in call and call["data"] != call["input"]:
            raise InvalidParams("call: data and input differ")
        payload = call.get("input", call.get("data"))
        payload = b"" if payload is None else data(payload, "call.data")
        gas = DEFAULT_CALL_GAS if call.get("gas") is None else quantity(call["gas"], "call.gas")
        if not 21_000 <= gas <= MAX_CALL_GAS:
            raise InvalidParams(f"call.gas: {gas} is outside 21000..{MAX_CALL_GAS}")
        if call.get("value") is not None and quantity(call["value"], "call.value") != 0:
            raise InvalidParams("call.value: value transfers are not simulated (use 0x0)")
        header = self._header_at(tag)
        try:
            return _d(self.chain.view_call(to, payload, sender=sender, gas=gas, at_hash=header.hash))
        except ViewCallFailed as exc:
            raise RpcFailure(SERVER_ERROR, f"execution reverted ({exc})") from None
        except ChainError as exc:
            raise RpcFailure(SERVER_ERROR, str(exc)) from None

    # -- logs ----------------------------------------------------------------------------
    def eth_getLogs(self, *args: Any) -> list:
        (flt,) = _args("eth_getLogs", args, 1, 1)
        if not isinstance(flt, dict):
            raise InvalidParams(f"filter: expected an object, got {type(flt).__name__}")
        unknown = sorted(set(flt) - {"fromBlock", "toBlock", "address", "topics", "blockHash"})
        if unknown:
            raise InvalidParams(f"filter: unknown field(s) {', '.join(unknown[:8])}")
        addresses = self._filter_values(flt.get("address"), "filter.address", address)
        topics_in = flt.get("topics") or []
        if not isinstance(topics_in, list) or len(topics_in) > 4:
            raise InvalidParams("filter.topics: expected a list of at most 4 positions")
        topics = [self._filter_values(t, f"filter.topics[{i}]", lambda v, n: int.from_bytes(hash32(v, n), "big"))
                  for i, t in enumerate(topics_in)]
        if flt.get("blockHash") is not None:
            if flt.get("fromBlock") is not None or flt.get("toBlock") is not None:
                raise InvalidParams("filter: blockHash excludes fromBlock and toBlock")
            block = self._canonical_block(hash32(flt["blockHash"], "filter.blockHash"))
            if block is None:
                raise RpcFailure(SERVER_ERROR, f"unknown block {flt['blockHash']}")
            numbers = [block.header.block_number]
        else:
            first = self._number_of(flt.get("fromBlock") or "latest", "filter.fromBlock")
            last = self._number_of(flt.get("toBlock") or "latest", "filter.toBlock")
            if first is None:
                return []
            last = self.chain.height if last is None else last
            numbers = range(first, last + 1)
        out: list = []
        for number in numbers:
            block = self._block(self._hash_at(number))
            if not block.transactions:
                continue
            k = 0
            for i, receipt in enumerate(self._receipts(block)):
                for log in receipt.logs:
                    if self._matches(log, addresses, topics):
                        if len(out) >= MAX_LOGS:
                            raise RpcFailure(LIMIT_EXCEEDED, f"query returns more than {MAX_LOGS} results; "
                                                             "narrow the block range or the filter")
                        out.append(self._log_json(log, block, i, k))
                    k += 1
        return out

    @staticmethod
    def _filter_values(value: Any, name: str, parse) -> Optional[set]:
        if value is None:
            return None
        values = value if isinstance(value, list) else [value]
        if len(values) > MAX_FILTER_VALUES:
            raise InvalidParams(f"{name}: at most {MAX_FILTER_VALUES} values, got {len(values)}")
        return {parse(v, name) for v in values}

    @staticmethod
    def _matches(log, addresses: Optional[set], topics: list) -> bool:
        if addresses is not None and bytes(log.address) not in addresses:
            return False
        for i, wanted in enumerate(topics):
            if wanted is None:
                continue
            if i >= len(log.topics) or log.topics[i] not in wanted:
                return False
        return True

"""The JSON-RPC front door: an ASGI app on the dashboard's bounded uvicorn configuration.

Framing, batches, ids and the standard errors are the ``json-rpc`` library's
(``JSONRPCResponseManager``); this module bounds what reaches it. A body over
:data:`MAX_BODY_BYTES` is refused (HTTP 413, -32600) before it is parsed, a batch over
:data:`MAX_BATCH` before any of it runs (-32600); headers have the dashboard's size, count
and time limits (:func:`experiment_manager.dashboard.server.server_config`). Methods run one at
a time on the event loop: py-evm's database is not shared between threads, and every method is
bounded (eth_call's gas, eth_getLogs' result count).
"""
from __future__ import annotations

import json
import logging
import re
import socket
from typing import Any, Callable, Dict, Optional

from jsonrpc import Dispatcher, JSONRPCResponseManager
from jsonrpc.exceptions import JSONRPCDispatchException
from jsonrpc.jsonrpc2 import JSONRPC20BatchRequest

from .handlers import RpcFailure
from .params import InvalidParams

__all__ = ["MAX_BODY_BYTES", "MAX_BATCH", "make_dispatcher", "answer", "RpcApp", "serve"]

#: bytes of one request body (a batch of MAX_BATCH eth_calls fits well under it)
MAX_BODY_BYTES = 256 * 1024
#: requests in one batch
MAX_BATCH = 100
#: arrays / objects inside each other: a request needs 4 (batch, request, params, filter);
#: py_ecc raises Python's recursion limit to 100 000, so json's C parser would overflow the C
#: stack (a segfault) on "[[[[..." well within the body bound instead of raising
MAX_NESTING = 32
PARSE_ERROR = -32700
INVALID_REQUEST = -32600
INVALID_PARAMS = -32602
INTERNAL_ERROR = -32603
log = logging.getLogger(__name__)
# json-rpc logs every failing method with its traceback; our methods fail with typed errors
logging.getLogger("jsonrpc.manager").setLevel(logging.CRITICAL)


def _guarded(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    def method(*args: Any, **kwargs: Any) -> Any:
        if kwargs:
            raise JSONRPCDispatchException(INVALID_PARAMS, f"{name}: params must be an array")
        try:
            return fn(*args)
        except InvalidParams as exc:
            raise JSONRPCDispatchException(INVALID_PARAMS, str(exc)) from None
        except RpcFailure as exc:
            raise JSONRPCDispatchException(exc.code, exc.message) from None
        except Exception:  # noqa: BLE001 - a bug must not take the server down nor leak a trace
            log.exception("chain-rpc: %s failed", name)
            raise JSONRPCDispatchException(INTERNAL_ERROR, f"{name}: internal error") from None
    return method


def make_dispatcher(methods: Dict[str, Callable[..., Any]]) -> Dispatcher:
    return Dispatcher({name: _guarded(name, fn) for name, fn in methods.items()})


def _error(code: int, message: str) -> bytes:
    return json.dumps({"jsonrpc": "2.0", "id": None, "error": {"code": code, "message": message}}).encode()


_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"')
_BRACKET = re.compile(rb"[\[\]{}]")


def _nesting(body: bytes) -> int:
    """Deepest nesting of arrays and objects in ``body`` (brackets inside strings not counted)."""
    if body.count(b"[") + body.count(b"{") <= MAX_NESTING:
        return 0  # cannot be deeper than the bound: skip the scan
    depth = deepest = 0
    for m in _BRACKET.finditer(_STRING.sub(b'""', body)):
        depth += 1 if m.group() in (b"[", b"{") else -1
        deepest = max(deepest, depth)
    return deepest


def answer(body: bytes, dispatcher: Dispatcher) -> Optional[bytes]:
    """The JSON answer to one request body (None: only notifications, nothing to send)."""
    if _nesting(body) > MAX_NESTING:
        return _error(PARSE_ERROR, f"Parse error: JSON nested deeper than {MAX_NESTING} levels")
    request, error = JSONRPCResponseManager.parse_request(body)
    if error is not None:
        return error.json.encode()
    if isinstance(request, JSONRPC20BatchRequest):
        size = len(request.requests) + len(getattr(request, "invalid_responses", ()))
        if size > MAX_BATCH:
            return _error(INVALID_REQUEST, f"batch of {size} requests: at most {MAX_BATCH} are accepted")
    response = JSONRPCResponseManager.handle_request(request, dispatcher)
    return None if response is None else response.json.encode()


class RpcApp:
    """ASGI application: ``POST /`` with a JSON-RPC body; anything else is 404/405."""

    def __init__(self, dispatcher: Dispatcher) -> None:
        self.dispatcher = dispatcher

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] == "lifespan":
            while True:
                message = await receive()
                if message["type"] == "lifespan.startup":
                    await send({"type": "lifespan.startup.complete"})
                elif message["type"] == "lifespan.shutdown":
                    await send({"type": "lifespan.shutdown.complete"})
                    return
        if scope["type"] != "http":
            return
        if scope["path"] not in ("/", ""):
            return await self._send(send, 404, _error(INVALID_REQUEST, "not found: POST JSON-RPC to /"))
        if scope["method"] != "POST":
            return await self._send(send, 405, _error(INVALID_REQUEST, "use POST with a JSON-RPC body"),
                                    [(b"allow", b"POST")])
        declared = dict(scope["headers"]).get(b"content-length")
        if declared is not None and (not declared.isdigit() or int(declared) > MAX_BODY_BYTES):
            return await self._send(send, 413, _error(INVALID_REQUEST, f"request body over {MAX_BODY_BYTES} bytes"))
        chunks, size = [], 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > MAX_BODY_BYTES:  # a chunked body without a length: stop reading it here
                return await self._send(send, 413, _error(INVALID_REQUEST, f"request body over {MAX_BODY_BYTES} bytes"))
            chunks.append(chunk)
            if not message.get("more_body"):
                break
        out = answer(b"".join(chunks), self.dispatcher)
        if out is None:
            return await self._send(send, 204, b"")
        await self._send(send, 200, out)

    @staticmethod
    async def _send(send, status: int, body: bytes, extra=()) -> None:
        headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()), *extra]
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": body})


def bind(host: str, port: int) -> socket.socket:
    """A listening socket on ``host`` (port 0: any free port; the caller checked the host)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host.strip("[]"), port))
    sock.listen(128)  # a client that reads the printed port may connect before uvicorn's loop runs
    return sock


def serve(app: RpcApp, sock: socket.socket) -> None:
    """Serve ``app`` on the bound ``sock`` until interrupted."""
    import uvicorn

    from experiment_manager.dashboard.server import server_config

    host, port = sock.getsockname()[:2]
    uvicorn.Server(server_config(app, host, port)).run(sockets=[sock])

"""The public front of the Foxglove server: a WebSocket relay that refuses pages of other origins.

A browser lets any web page open a WebSocket to 127.0.0.1, sending the page's ``Origin``; the
SDK's server accepts every origin and has no hook to check it. So the SDK serves on an internal
port, over TLS with a certificate made for this process alone (a page that finds that port
cannot complete the handshake: its browser does not trust the certificate), and this relay
serves the public port: a handshake whose ``Origin`` is not loopback gets HTTP 403; native
clients (Foxglove desktop, Python clients) send no ``Origin`` and are served. Frames are relayed
unchanged both ways, so the client speaks the SDK's protocol end to end.
"""
from __future__ import annotations

import asyncio
import datetime
import ipaddress
import re
import ssl
import threading
from typing import Optional, Set, Tuple

__all__ = [
    "LOOPBACK_ORIGINS",
    "MAX_CONNECTIONS",
    "MAX_CLIENT_MESSAGE",
    "MAX_SERVER_MESSAGE",
    "RelayError",
    "OriginRelay",
    "loopback_tls",
]

SUBPROTOCOL = "foxglove.sdk.v1"  # the only one the SDK's server speaks
# None: no Origin header (a native client); else a page served from this machine.
LOOPBACK_ORIGINS = (None, re.compile(r"https?://(?:127\.0\.0\.1|localhost|\[::1\])(?::[0-9]{1,5})?"))
MAX_CONNECTIONS = 16  # viewers at once; more get HTTP 503
MAX_CLIENT_MESSAGE = 1 << 20  # a subscribe for every channel of the largest run is far below
MAX_SERVER_MESSAGE = 64 << 20  # the floor of a 200 x 200 tile arena is ~6 MB
START_TIMEOUT_S = 10.0


class RelayError(RuntimeError):
    """The relay cannot serve its port."""


def loopback_tls() -> Tuple[bytes, bytes, ssl.SSLContext]:
    """``(certificate PEM, PKCS#8 key PEM, client context trusting exactly that certificate)``
    for a server on 127.0.0.1: a fresh key each call, never written to disk."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "poi-swarm foxglove (internal)")])
    now = datetime.datetime.now(datetime.timezone.utc)
    cert = (x509.CertificateBuilder().subject_name(name).issuer_name(name).public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=30))
            .add_extension(x509.SubjectAlternativeName([x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]),
                           critical=False)
            .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
            .sign(key, hashes.SHA256()))
    cert_pem = cert.public_bytes(serialization.Encoding.PEM)
    key_pem = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                serialization.NoEncryption())
    client = ssl.create_default_context(ssl.Purpose.SERVER_AUTH, cadata=cert_pem.decode("ascii"))
    return cert_pem, key_pem, client


class OriginRelay:
    """Serves ``host:port`` (0: any free port) and relays each accepted client to
    ``upstream_url``, in an event loop on a thread of its own until :meth:`stop`."""

    def __init__(self, host: str, port: int, upstream_url: str,
                 upstream_ssl: Optional[ssl.SSLContext] = None) -> None:
        self.host, self.upstream_url, self._upstream_ssl = host, upstream_url, upstream_ssl
        self.refused_busy = 0
        self._clients: Set[object] = set()
        self._loop = asyncio.new_event_loop()
        self._server = None
        self._started = threading.Event()
        self._error: Optional[BaseException] = None
        self._thread = threading.Thread(target=self._run, args=(int(port),), name="foxglove-relay", daemon=True)
        self._thread.start()
        if not self._started.wait(START_TIMEOUT_S):
            raise RelayError(f"the relay on {host}:{port} did not start within {START_TIMEOUT_S:g} s")
        if self._error is not None:
            self._thread.join()
            raise RelayError(str(self._error)) from None
        self.port = int(self._server.sockets[0].getsockname()[1])

    # -- the event loop ---------------------------------------------------------------------
    def _run(self, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._server = self._loop.run_until_complete(self._serve(port))
        except BaseException as exc:  # noqa: BLE001 - reported to the starting thread
            self._error = exc
            self._started.set()
            self._loop.close()
            return
        self._started.set()
        try:
            self._loop.run_forever()
        finally:
            self._loop.close()

    async def _serve(self, port: int):
        from websockets.asyncio.server import serve

        return await serve(self._relay, self.host, port, origins=list(LOOPBACK_ORIGINS),
                           subprotocols=[SUBPROTOCOL], process_request=self._admit,
                           max_size=MAX_CLIENT_MESSAGE, compression=None)

    def _admit(self, connection, request):
        if len(self._clients) >= MAX_CONNECTIONS:
            self.refused_busy += 1
            return connection.respond(503, f"at most {MAX_CONNECTIONS} Foxglove connections at once\n")
        return None

    async def _relay(self, client) -> None:
        from websockets.asyncio.client import connect
        from websockets.exceptions import ConnectionClosed, InvalidHandshake

        self._clients.add(client)
        try:
            try:
                upstream = await connect(self.upstream_url, subprotocols=[SUBPROTOCOL], ssl=self._upstream_ssl,
                                         max_size=MAX_SERVER_MESSAGE, compression=None, open_timeout=5,
                                         proxy=None)
            except (OSError, InvalidHandshake, TimeoutError):
                await client.close(1011, "the Foxglove server is not available")
                return
            async with upstream:
                async def pump(src, dst) -> None:
                    try:
                        async for frame in src:
                            await dst.send(frame)
                    except ConnectionClosed:
                        pass

                tasks = [asyncio.ensure_future(pump(client, upstream)), asyncio.ensure_future(pump(upstream, client))]
                try:
                    await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
                finally:
                    for task in tasks:
                        task.cancel()
                    await asyncio.gather(*tasks, return_exceptions=True)
        finally:
            self._clients.discard(client)

    # -- from other threads -----------------------------------------------------------------
    @property
    def connections(self) -> int:
        return len(self._clients)

    def stop(self) -> None:
        """Close every client and the port; returns when the loop has ended."""
        if not self._thread.is_alive():
            return

        async def close() -> None:
            self._server.close()
            await self._server.wait_closed()

        asyncio.run_coroutine_threadsafe(close(), self._loop).result(timeout=15)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=15)

"""A WebSocket handshake shim: the Foxglove protocol under both its names, in front of foxglove-sdk.

foxglove-sdk 0.30's server accepts only the subprotocol ``foxglove.sdk.v1`` (and
``foxglove.sdk.v1.1``) and has no option for more; clients written before the SDK offer
only ``foxglove.websocket.v1``, the same protocol's first name (``@foxglove/ws-protocol``'s
``FoxgloveClient``, Lichtblick before it learned the new name, Foxglove releases before
the SDK, the ``foxglove-websocket`` Python package) and get HTTP 400.  :class:`HandshakeShim`
listens on the public port with the pinned ``websockets`` package, accepts any of
:data:`SUBPROTOCOLS`, and for each client opens a connection to the SDK server on a private
loopback port offering ``foxglove.sdk.v1``; from then on it relays every message both ways
unchanged (text as text, binary as binary), so the protocol itself is the SDK's.  It runs
its own asyncio loop in a daemon thread; it costs a copy of each message (the live view
sends a few a fifth of a second).  See docs/live_view.md.
"""
from __future__ import annotations

import asyncio
import threading

#: the subprotocols the shim accepts, in its order of preference (the SDK's names first)
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
#: the subprotocol the shim offers the SDK server
UPSTREAM_SUBPROTOCOL = "foxglove.sdk.v1"
#: s of wall time the shim waits for its server to listen, or a relay for the SDK server
START_TIMEOUT_S = 30.0


class ShimError(RuntimeError):
    """The shim could not listen (the message says why)."""


class HandshakeShim:
    """Listen on ``host:port`` (0: a free port, then :attr:`port`) and relay to ``upstream`` (ws URL)."""

    def __init__(self, host: str, port: int, upstream: str):
        self.upstream = upstream
        self.port: int | None = None
        self._error: BaseException | None = None
        self._ready = threading.Event()
        self._loop = asyncio.new_event_loop()
        self._stop: asyncio.Event | None = None
        self._thread = threading.Thread(target=self._run, args=(host, port), name="live-shim",
                                        daemon=True)
        self._thread.start()
        if not self._ready.wait(START_TIMEOUT_S):
            raise ShimError("the shim did not start")
        if self._error is not None:
            raise ShimError(str(self._error) or type(self._error).__name__)

    def _run(self, host: str, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._serve(host, port))
        except BaseException as exc:  # noqa: BLE001 - reported to the constructor
            self._error = exc
            self._ready.set()
        finally:
            self._loop.close()

    async def _serve(self, host: str, port: int) -> None:
        from websockets.asyncio.server import serve  # lazy: optional dependency (websockets)
        self._stop = asyncio.Event()
        async with serve(self._relay, host, port, subprotocols=list(SUBPROTOCOLS),
                         max_size=None, compression=None) as server:
            self.port = int(next(iter(server.sockets)).getsockname()[1])
            self._ready.set()
            await self._stop.wait()

    async def _relay(self, client) -> None:
        """Relay one client to its own connection to the SDK server, both ways, until either closes."""
        from websockets.asyncio.client import connect  # lazy: optional dependency (websockets)
        from websockets.exceptions import ConnectionClosed
        try:
            async with connect(self.upstream, subprotocols=[UPSTREAM_SUBPROTOCOL], max_size=None,
                               compression=None, open_timeout=START_TIMEOUT_S) as server:
                async def pump(source, sink):
                    try:
                        async for message in source:
                            await sink.send(message)
                    except ConnectionClosed:
                        pass
                tasks = [asyncio.ensure_future(pump(client, server)),
                         asyncio.ensure_future(pump(server, client))]
                _, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
                for task in pending:
                    task.cancel()
        except (OSError, ConnectionClosed, asyncio.TimeoutError):
            pass
        except Exception:  # noqa: BLE001 - a refused upstream handshake: the client is closed
            pass
        await client.close()

    def close(self) -> None:
        """Stop listening, close every relay and end the thread."""
        if self._stop is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(timeout=START_TIMEOUT_S)

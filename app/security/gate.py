"""Each websocket's incoming frames, and viser's callback pool counted per client.

:class:`ConnectionGate` replaces viser's per-connection message consumer (through
:func:`install_gate`, for connections an :class:`~app.security.http.AccessPolicy` accepted):
frames over ``max_frame_bytes`` close the connection before they are buffered; only the message
types the explorer uses are passed on (anything else, ``GuiFormDirtyMessage`` included, is
dropped, never rebroadcast); upload bytes (parameter files and measurement CSVs) are counted as
they arrive, one upload at a time; each client has at most ``max_in_flight`` callbacks in
viser's pool, repeated updates of one control are coalesced (the latest wins and is never lost)
and extra button clicks dropped; a client that stops reading is closed.
:func:`install_pool_accounting` counts each pool submission against the client that caused it;
the client's tab counts its studies and fits too (:meth:`ConnectionGate.begin_work`): while one
is in flight the client has one callback at a time, the rest of its share being the work's.
"""

from __future__ import annotations

import asyncio
import contextlib
import contextvars
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import msgspec
import viser.infra._infra as viser_infra
import websockets.exceptions
from viser import _messages as vm

from ..limits import MAX_UPLOAD_BYTES

__all__ = ["ALLOWED_MESSAGES", "MAX_FRAME_BYTES", "MAX_IN_FLIGHT", "MAX_QUEUED_FRAMES",
           "REAL_CONSUMER", "SHARE_MESSAGES", "UPLOAD_PART_BYTES", "ConnectionGate",
           "GatePolicy", "gate_of", "gated_consumer", "install_gate", "install_pool_accounting"]

UPLOAD_PART_BYTES = 512 * 1024  # viser's client sends uploads in parts of this size
# The largest honest client message is one upload part (tests/test_security.py measures the
# frame); camera and control messages are a few hundred bytes.
MAX_FRAME_BYTES = UPLOAD_PART_BYTES + 16 * 1024
MAX_QUEUED_FRAMES = 8  # frames websockets buffers per connection before it stops reading
MAX_UPLOAD_PARTS = 64
MAX_IN_FLIGHT = 4  # one client's callbacks in viser's pool (queued or running) at once
MAX_PENDING = 64  # coalesced updates one client may have waiting (one per control)
MAX_ID = 128  # characters in a uuid the client names
# What the explorer's page sends: control values, its camera, uploads (parameter files and
# measurement CSVs), and answers to the server's localStorage requests (viser matches each to
# its request's uuid and ignores the rest; they are handled on the event loop, not in the pool).
ALLOWED_MESSAGES = frozenset({"GuiUpdateMessage", "ViewerCameraMessage",
                              "FileTransferStartUpload", "FileTransferPart",
                              "LocalStorageGetItemResponseMessage"})
SHARE_MESSAGES = frozenset({"ShareUrlRequest", "ShareUrlDisconnect"})


class GatePolicy(Protocol):
    """What a gate reads of the server's access policy."""

    counts: Counter
    allowed_messages: frozenset[str]
    max_in_flight: int
    stall_seconds: float


class _Close(Exception):
    def __init__(self, code: int, reason: str) -> None:
        super().__init__(reason)
        self.code, self.reason = code, reason


class _TypeOnly(msgspec.Struct):
    type: str


_PEEK = msgspec.msgpack.Decoder(_TypeOnly)
# Set while a gate hands a message to viser: the tasks viser creates for it inherit this, so
# the pool submissions they make are counted against the client that sent it.
_DISPATCH: contextvars.ContextVar[tuple[ConnectionGate, Any] | None] = contextvars.ContextVar(
    "scalejam_dispatch", default=None)


@dataclass
class _Upload:
    declared: int
    parts: int
    seen: set[int] = field(default_factory=set)
    received: int = 0


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_id(v: Any) -> bool:
    return isinstance(v, str) and 0 < len(v) <= MAX_ID


class ConnectionGate:
    """The checks on one websocket's incoming messages (runs on viser's event loop)."""

    def __init__(self, policy: GatePolicy) -> None:
        self.policy = policy
        self.counts = policy.counts
        self.in_flight: Counter = Counter()  # key -> dispatches and pool callbacks not done
        self.pending: dict[Any, vm.Message] = {}  # key -> the latest update held back
        self.uploads: dict[str, _Upload] = {}
        self.registered = False  # has sent its first camera message (viser's "connected")
        self.closed = False
        self.working = 0  # the tab's studies and fits in flight (waiting for a core or running)
        self.max_in_flight_seen = 0
        self.max_working_seen = 0  # controls with updates in flight while work was in flight
        self._handle: Callable[[vm.Message], None] | None = None
        self._message_class: Any = vm.Message
        self.loop: asyncio.AbstractEventLoop | None = None

    @property
    def total(self) -> int:
        """The client's share in use: its callbacks, and while it has a study or a fit in
        flight all but one of ``max_in_flight``."""
        work = self.policy.max_in_flight - 1 if self.working else 0
        return sum(self.in_flight.values()) + work

    # called by gated_consumer
    def start(self, handle: Callable[[vm.Message], None], message_class: Any,
              loop: asyncio.AbstractEventLoop) -> None:
        self._handle, self._message_class, self.loop = handle, message_class, loop

    def admit(self, raw: Any) -> None:
        """Pass one frame on to viser, hold it back or drop it; _Close to end the connection."""
        if not isinstance(raw, bytes):
            raise _Close(1003, "text frames are not accepted")
        try:
            kind = _PEEK.decode(raw).type
        except (msgspec.DecodeError, msgspec.ValidationError, RecursionError):
            raise _Close(1007, "malformed message") from None
        first = kind == "ViewerCameraMessage"
        if kind not in self.policy.allowed_messages or not (self.registered or first):
            known = kind in vm.Message._subclass_from_type_string()
            self.counts[f"dropped: {kind}" if known else "dropped: unknown type"] += 1
            return
        try:
            message = self._message_class.deserialize(raw)
        except Exception:
            raise _Close(1007, "malformed message") from None
        if kind == "GuiUpdateMessage":
            self._update(message)
        elif kind == "FileTransferStartUpload":
            self._upload_start(message)
        elif kind == "FileTransferPart":
            self._upload_part(message)
        else:
            self.registered = True
            self._dispatch(message, kind)

    def _update(self, m: vm.GuiUpdateMessage) -> None:
        if not _is_id(m.uuid):
            self.counts["dropped: bad uuid"] += 1
            return
        key = ("gui", m.uuid)
        if key in self.pending:
            self.counts["coalesced"] += 1  # an older value (or click) of this control is gone
            self.pending[key] = m
        elif self.in_flight[key] or self.total >= self.policy.max_in_flight:
            if len(self.pending) >= MAX_PENDING:
                self.counts["dropped: too many pending"] += 1
                return
            self.pending[key] = m
        else:
            self._dispatch(m, key)

    def _upload_start(self, m: vm.FileTransferStartUpload) -> None:
        size, parts = m.size_bytes, m.part_count
        if not (_is_int(size) and 0 <= size <= MAX_UPLOAD_BYTES and _is_int(parts)
                and 0 <= parts <= MAX_UPLOAD_PARTS and (parts == 0) == (size == 0)
                and _is_id(m.transfer_uuid) and _is_id(m.source_component_uuid)):
            self.counts["refused: upload size"] += 1
            return
        if self.uploads or any(k[0] == "upload" for k in self.in_flight):
            self.counts["refused: upload in flight"] += 1
            return
        if parts:
            self.uploads[m.transfer_uuid] = _Upload(size, parts)
        self._dispatch(m, ("upload", m.source_component_uuid))

    def _upload_part(self, m: vm.FileTransferPart) -> None:
        up = self.uploads.get(m.transfer_uuid) if _is_id(m.transfer_uuid) else None
        if up is None:
            self.counts["dropped: upload part"] += 1
            return
        idx, content = m.part_index, m.content
        if not (_is_int(idx) and 0 <= idx < up.parts and idx not in up.seen
                and isinstance(content, bytes) and _is_id(m.source_component_uuid)):
            del self.uploads[m.transfer_uuid]
            raise _Close(1008, "invalid upload part")
        up.received += len(content)
        if up.received > up.declared:
            del self.uploads[m.transfer_uuid]
            self.counts["refused: upload over its size"] += 1
            raise _Close(1009, "upload larger than declared")
        up.seen.add(idx)
        if len(up.seen) == up.parts:
            del self.uploads[m.transfer_uuid]
            if up.received != up.declared:
                raise _Close(1008, "upload smaller than declared")
        self._dispatch(m, ("upload", m.source_component_uuid))

    def _dispatch(self, m: vm.Message, key: Any) -> None:
        assert self._handle is not None and self.loop is not None
        self.in_flight[key] += 1  # held until viser's tasks for it have run their first step
        token = _DISPATCH.set((self, key))
        try:
            self._handle(m)
        finally:
            _DISPATCH.reset(token)
        self.loop.call_soon(self.done, key)
        self._note()

    def submitted(self, key: Any) -> None:
        """A pool callback for ``key`` was queued (on the event loop, from viser's task)."""
        self.in_flight[key] += 1
        self._note()

    def done(self, key: Any) -> None:
        self.in_flight[key] -= 1
        if self.in_flight[key] <= 0:
            del self.in_flight[key]
        self._pump()

    def _pump(self) -> None:
        if self.closed:
            self.pending.clear()
            return
        for key in list(self.pending):
            if self.total >= self.policy.max_in_flight:
                break
            if not self.in_flight[key]:
                self._dispatch(self.pending.pop(key), key)

    def _note(self) -> None:
        self.max_in_flight_seen = max(self.max_in_flight_seen, sum(self.in_flight.values()))
        if self.working:
            controls = sum(1 for k in self.in_flight if isinstance(k, tuple) and k[0] == "gui")
            self.max_working_seen = max(self.max_working_seen, controls)

    # called from the tab's threads (its runner, its fit)
    def begin_work(self) -> None:
        """A study or a fit of this client's tab is in flight (until :meth:`end_work`)."""
        self._on_loop(1)

    def end_work(self) -> None:
        self._on_loop(-1)

    def _on_loop(self, delta: int) -> None:
        loop = self.loop
        if loop is not None:
            with contextlib.suppress(RuntimeError):  # the loop is closed: server stopped
                loop.call_soon_threadsafe(self._work, delta)

    def _work(self, delta: int) -> None:
        self.working += delta
        if delta < 0:
            self._pump()  # the updates held back meanwhile go on

    def close(self) -> None:
        self.closed = True
        self.pending.clear()
        self.uploads.clear()

    async def watch_writes(self, ws: Any) -> None:
        """Close the connection if its socket takes no bytes for ``stall_seconds`` while
        output waits (then websockets' keepalive cannot help: its ping waits behind that
        output). A client that reads nothing while nothing waits misses its pongs instead."""
        stall = self.policy.stall_seconds
        poll = max(0.02, min(1.0, stall / 5))
        resumes = [0]
        real_resume = ws.resume_writing

        def resume_writing() -> None:
            resumes[0] += 1
            real_resume()

        ws.resume_writing = resume_writing  # the transport calls it when its buffer drains
        stalled, last_resumes, last_size = 0.0, 0, -1
        while True:
            await asyncio.sleep(poll)
            size = ws.transport.get_write_buffer_size()
            if not ws.paused or resumes[0] != last_resumes or size < last_size:
                stalled = 0.0
            else:
                stalled += poll
            last_resumes, last_size = resumes[0], size
            if stalled >= stall:
                self.counts["closed: stopped reading"] += 1
                ws.transport.abort()
                return


REAL_CONSUMER = viser_infra._message_consumer


async def gated_consumer(websocket: Any, handle_message: Callable[[Any], None],
                          message_class: Any) -> None:
    gate: ConnectionGate | None = getattr(websocket, "_scalejam_gate", None)
    if gate is None:  # a server without an access policy: viser's own consumer
        await REAL_CONSUMER(websocket, handle_message, message_class)
        return
    gate.start(handle_message, message_class, asyncio.get_running_loop())
    watchdog = asyncio.create_task(gate.watch_writes(websocket))
    try:
        while True:
            try:
                raw = await websocket.recv()
            except websockets.exceptions.ConnectionClosed as e:
                if e.sent is not None and e.sent.code == 1009:
                    gate.counts["closed: frame over max_size"] += 1
                elif e.sent is not None and e.sent.reason == "keepalive ping timeout":
                    gate.counts["closed: stopped reading"] += 1  # no pong: it reads nothing
                raise
            try:
                gate.admit(raw)
            except _Close as c:
                gate.counts[f"closed: {c.reason}"] += 1
                gate.close()
                await websocket.close(c.code, c.reason)
                continue  # recv() now raises ConnectionClosed, which ends the connection
            await asyncio.sleep(0)  # let other clients' messages in between
    finally:
        gate.close()
        watchdog.cancel()


class _AccountingExecutor:
    """viser's callback pool, counting each submission against the client that caused it."""

    def __init__(self, real: Any) -> None:
        self._real = real

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        ctx = _DISPATCH.get()
        fut = self._real.submit(fn, *args, **kwargs)
        if ctx is not None:
            gate, key = ctx
            gate.submitted(key)
            loop = gate.loop

            def finished(_: Any) -> None:
                with contextlib.suppress(RuntimeError):  # the loop is closed: server stopped
                    loop.call_soon_threadsafe(gate.done, key)  # type: ignore[union-attr]

            fut.add_done_callback(finished)
        return fut

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real, name)


def install_pool_accounting(server: Any) -> None:
    """Route a ``ViserServer``'s callback pool through the per-client accounting (before
    clients connect: each ClientHandle takes the server's pool when it is made)."""
    if isinstance(server._thread_executor, _AccountingExecutor):
        return
    ex = _AccountingExecutor(server._thread_executor)
    server._thread_executor = ex
    server.gui._thread_executor = ex
    server.scene._thread_executor = ex


def gate_of(server: Any, client_id: int) -> ConnectionGate | None:
    """The gate of a ``ViserServer``'s client (None: a server without an access policy, or a
    client already gone)."""
    connection = server._websock_server._live_connections.get(client_id)
    return getattr(connection, "_scalejam_gate", None)


def install_gate() -> None:
    """Route viser's per-connection consumer (looked up when each connection starts) through
    :func:`gated_consumer`: connections a policy accepted get a gate, others viser's own."""
    viser_infra._message_consumer = gated_consumer

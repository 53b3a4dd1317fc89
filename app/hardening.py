"""What viser 1.1.1 trusts and the explorer must not: hostile pages, links, files and clients.

viser applies any property a client names in a ``GuiUpdateMessage`` (its callback list
included), rebroadcasts some client messages to every tab, runs every callback on one shared
thread pool with an unbounded queue, accepts 50 MB frames and uploads of any size, and
serves its page to any ``Host`` and ``Origin``, with no content policy. This module puts
checks in front of it, at three places:

* the HTTP handshake (:class:`AccessPolicy`, installed around viser's
  ``websockets.asyncio.server.serve(..., process_request=...)`` call by
  :func:`access_policy`): the ``Host`` must be one the server serves (DNS rebinding), the
  token must be presented (in the path ``/t/<token>/``, as ``?token=``, which redirects there,
  or as ``Authorization: Bearer``; never a cookie, which every port of the host would
  receive), a websocket's ``Origin`` must be the page's own, the number of connections is
  capped, viser's client overrides of its server address (``?websocket=``, ``?playbackPath=``)
  are stripped by a redirect, and every response carries a Content-Security-Policy that lets
  the page talk to its own origin only (:mod:`app.webpage`);
* each websocket's incoming frames (:class:`ConnectionGate`, which replaces viser's per
  connection message consumer): frames over ``max_frame_bytes`` close the connection before
  they are buffered; only the message types the explorer uses are passed on (anything else,
  ``GuiFormDirtyMessage`` included, is dropped, never rebroadcast); upload bytes are counted
  as they arrive, one upload at a time; each client has at most ``max_in_flight`` callbacks
  in viser's pool, repeated updates of one control are coalesced (the latest wins and is never
  lost) and extra button clicks dropped; a client that stops reading is closed;
* the GUI handler (:func:`guard_gui`): only ``value`` changes, of enabled controls, of the
  right type, finite and clamped to the control's range.

All of it relies on viser internals (the handler registry, ``_message_consumer``, the
``serve`` call, ``_thread_executor``); ``tests/test_viser_internals.py`` fails if an upgrade
changes them.
"""

from __future__ import annotations

import asyncio
import contextlib
import contextvars
import hmac
import http
import ipaddress
import math
import string
import threading
import traceback
import weakref
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import parse_qs, quote, unquote_to_bytes, urlsplit

import msgspec
import viser.infra._infra as viser_infra
import websockets.exceptions
from viser import _gui_handles as gh
from viser import _messages as vm
from websockets.datastructures import Headers
from websockets.http11 import Request, Response
from websockets.protocol import State

from .webpage import content_security_policy, message_page, security_headers, strip_overrides

__all__ = ["AccessPolicy", "ConnectionGate", "GuiGuard", "access_policy", "check_token",
           "guard_gui", "install_pool_accounting"]

MAX_UPLOAD_BYTES = 1 << 20  # 1 MiB: the only uploads are parameter files
UPLOAD_PART_BYTES = 512 * 1024  # viser's client sends uploads in parts of this size
# The largest honest client message is one upload part (tests/test_security.py measures the
# frame); camera and control messages are a few hundred bytes.
MAX_FRAME_BYTES = UPLOAD_PART_BYTES + 16 * 1024
MAX_QUEUED_FRAMES = 8  # frames websockets buffers per connection before it stops reading
MAX_UPLOAD_PARTS = 64
MAX_IN_FLIGHT = 4  # one client's callbacks in viser's pool (queued or running) at once
MAX_PENDING = 64  # coalesced updates one client may have waiting (one per control)
MAX_TEXT = 1000  # characters in a text control
MAX_ID = 128  # characters in a uuid the client names
STALL_SECONDS = 30.0  # a client whose socket takes no bytes for this long is closed
PING_INTERVAL = 20.0
PING_TIMEOUT = 20.0
DEFAULT_MAX_SESSIONS = 16
TOKEN_PATH = "/t/"
TOKEN_ALPHABET = frozenset(string.ascii_letters + string.digits + "-._~")
MAX_TOKEN_CHARS = 256
# What the explorer's page sends: control values, its camera, parameter-file uploads, and
# answers to the server's localStorage requests (viser matches each to its request's uuid and
# ignores the rest; they are handled on the event loop, not in the pool).
ALLOWED_MESSAGES = frozenset({"GuiUpdateMessage", "ViewerCameraMessage",
                              "FileTransferStartUpload", "FileTransferPart",
                              "LocalStorageGetItemResponseMessage"})
SHARE_MESSAGES = frozenset({"ShareUrlRequest", "ShareUrlDisconnect"})
_WILDCARD_HOSTS = frozenset({"0.0.0.0", "::", ""})


def check_token(token: str) -> str:
    """``token`` if it can be used, else ValueError saying why (it travels in URL paths)."""
    if not isinstance(token, str) or not token:
        raise ValueError("the token is empty")
    if len(token) > MAX_TOKEN_CHARS:
        raise ValueError(f"the token has {len(token)} characters; at most {MAX_TOKEN_CHARS}")
    bad = sorted({c for c in token if c not in TOKEN_ALPHABET})
    if bad:
        shown = ", ".join(repr(c) for c in bad[:5])
        raise ValueError(f"the token may hold only A-Z a-z 0-9 - . _ ~ (it has {shown})")
    return token


def _ip(name: str) -> ipaddress.IPv4Address | ipaddress.IPv6Address | None:
    try:
        return ipaddress.ip_address(name)
    except ValueError:
        return None


def split_host(value: str | None) -> tuple[str, int | None] | None:
    """(lower-case name, port) of a ``Host`` header, or None if it is not one."""
    if not value or len(value) > 300:
        return None
    value = value.strip()
    if value.startswith("["):
        end = value.find("]")
        if end < 0:
            return None
        name, rest = value[1:end], value[end + 1:]
        if rest and not rest.startswith(":"):
            return None
        port = rest[1:]
        if _ip(name) is None:
            return None
    else:
        name, sep, port = value.rpartition(":")
        if not sep:
            name, port = value, ""
        if ":" in name:
            return None
    if port and not (port.isdigit() and int(port) < 65536):
        return None
    name = name.lower().removesuffix(".")
    if not name or any(c.isspace() or c in "/\\@;,?#" for c in name):
        return None
    return name, int(port) if port else None


@dataclass
class GuiGuard:
    """Counts what the guard let through, changed and refused (tests read these)."""

    counts: Counter = field(default_factory=Counter)
    # Sliders whose typed values the session range-checks itself: a valid value beyond a
    # slider's ends widens the slider, an invalid one is refused with its reason. These pass
    # finite but unclamped (the model's own checks bound them).
    free: set[str] = field(default_factory=set)
    # Presenter mode: (client id, handle) -> True when that client may not change that control
    # now (another tab presents); the refused client is told by ``on_locked``.
    locked: Callable[[Any, Any], bool] | None = None
    on_locked: Callable[[Any, Any], None] | None = None

    def sanitize(self, handle: Any, updates: dict[str, Any]) -> dict[str, Any] | None:
        """The update to apply, or None to drop it."""
        if set(updates) != {"value"}:
            self.counts["refused: not a value"] += 1
            return None
        if getattr(handle, "disabled", False) or getattr(handle, "visible", True) is False:
            self.counts["refused: disabled"] += 1
            return None
        v = updates["value"]
        if isinstance(handle, gh.GuiButtonHandle):
            ok = isinstance(v, bool)
        elif isinstance(handle, (gh.GuiSliderHandle, gh.GuiNumberHandle)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                ok = False
            elif handle._impl.uuid in self.free:
                v, ok = float(v), True
            else:
                lo, hi = handle.min, handle.max
                clamped = float(v)
                if lo is not None:
                    clamped = max(clamped, float(lo))
                if hi is not None:
                    clamped = min(clamped, float(hi))
                if clamped != v:
                    self.counts["clamped"] += 1
                v, ok = clamped, True
        elif isinstance(handle, gh.GuiCheckboxHandle):
            ok = isinstance(v, bool)
        elif isinstance(handle, gh.GuiDropdownHandle):
            ok = isinstance(v, str) and v in handle.options
        elif isinstance(handle, gh.GuiTextHandle):
            ok = isinstance(v, str) and len(v) <= MAX_TEXT
        else:  # uploads arrive through file-transfer messages, not value updates
            ok = False
        if not ok:
            self.counts["refused: bad value"] += 1
            return None
        self.counts["accepted"] += 1
        return {"value": v}


def guard_gui(gui: Any, guard: GuiGuard | None = None) -> GuiGuard:
    """Put the checks in front of one GUI API (the server's or a client's)."""
    guard = guard or GuiGuard()
    iface = gui._websock_interface
    original = gui._handle_gui_updates
    iface.unregister_handler(vm.GuiUpdateMessage, original)

    async def checked(client_id: Any, message: vm.GuiUpdateMessage) -> None:
        handle = gui._gui_input_handle_from_uuid.get(message.uuid)
        if handle is None or not isinstance(message.updates, dict):
            guard.counts["refused: unknown"] += 1
            return
        if guard.locked is not None and guard.locked(client_id, handle):
            guard.counts["refused: locked"] += 1
            if guard.on_locked is not None:
                guard.on_locked(client_id, handle)
            return
        updates = guard.sanitize(handle, message.updates)
        if updates is not None:
            await original(client_id, vm.GuiUpdateMessage(message.uuid, updates))

    iface.register_handler(vm.GuiUpdateMessage, checked)
    start = gui._handle_file_transfer_start
    iface.unregister_handler(vm.FileTransferStartUpload, start)

    def capped(client_id: Any, message: vm.FileTransferStartUpload) -> None:
        size = message.size_bytes
        if not isinstance(size, int) or not 0 <= size <= MAX_UPLOAD_BYTES:
            guard.counts["refused: upload size"] += 1
            return  # never registered: its parts are ignored by viser
        start(client_id, message)

    iface.register_handler(vm.FileTransferStartUpload, capped)
    return guard


# --- one websocket: what its client may send ---------------------------------------------------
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

    def __init__(self, policy: AccessPolicy) -> None:
        self.policy = policy
        self.counts = policy.counts
        self.in_flight: Counter = Counter()  # key -> dispatches and pool callbacks not done
        self.pending: dict[Any, vm.Message] = {}  # key -> the latest update held back
        self.uploads: dict[str, _Upload] = {}
        self.registered = False  # has sent its first camera message (viser's "connected")
        self.closed = False
        self.max_in_flight_seen = 0
        self._handle: Callable[[vm.Message], None] | None = None
        self._message_class: Any = vm.Message
        self.loop: asyncio.AbstractEventLoop | None = None

    @property
    def total(self) -> int:
        return sum(self.in_flight.values())

    # called by _gated_consumer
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
        self.max_in_flight_seen = max(self.max_in_flight_seen, self.total)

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


_REAL_CONSUMER = viser_infra._message_consumer


async def _gated_consumer(websocket: Any, handle_message: Callable[[Any], None],
                          message_class: Any) -> None:
    gate: ConnectionGate | None = getattr(websocket, "_scalejam_gate", None)
    if gate is None:  # a server without an access policy: viser's own consumer
        await _REAL_CONSUMER(websocket, handle_message, message_class)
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


# --- the handshake: who may open the page and the websocket -----------------------------------
def _response(status: http.HTTPStatus, body: bytes, content_type: str = "text/plain",
              extra: dict[str, str] | None = None) -> Response:
    headers = Headers({"Content-Type": f"{content_type}; charset=utf-8",
                       "Content-Length": str(len(body)), **(extra or {})})
    return Response(status, status.phrase, headers, body)


def _refused(status: http.HTTPStatus, reason: str) -> Response:
    return _response(status, f"{status.value} {status.phrase}: {reason}. Open the URL that "
                     "`scalejam serve` printed.\n".encode())


def _redirect(location: str) -> Response:
    return _response(http.HTTPStatus.SEE_OTHER, b"", extra={"Location": location})


def _to_bytes(s: str) -> bytes:
    return s.encode("utf-8", "surrogateescape")  # websockets decodes with surrogateescape


@dataclass(eq=False)
class AccessPolicy:
    """Who may open the page and the websocket, and what one connection may do."""

    token: str | None = None
    allowed_origins: tuple[str, ...] = ()  # besides the page's own
    bind_host: str = "127.0.0.1"
    allowed_hosts: tuple[str, ...] = ()  # --allow-host: names besides the bound address
    max_sessions: int | None = DEFAULT_MAX_SESSIONS  # websocket connections at once
    allow_share: bool = False
    status: Callable[[], str] | None = None  # the /status body (token-protected)
    # ui hook (app/headless.py): (path, query) -> (status, body, content type) or None
    api: Callable[[str, str], tuple[int, bytes, str] | None] | None = None
    stall_seconds: float = STALL_SECONDS
    ping_interval: float | None = PING_INTERVAL
    ping_timeout: float | None = PING_TIMEOUT
    max_frame_bytes: int = MAX_FRAME_BYTES
    max_in_flight: int = MAX_IN_FLIGHT
    counts: Counter = field(default_factory=Counter)

    def __post_init__(self) -> None:
        if self.token is not None:
            check_token(self.token)
        names = {"localhost", self.bind_host.lower().strip("[]").removesuffix(".")}
        for h in self.allowed_hosts:
            parsed = split_host(h)
            if parsed is None or parsed[1] is not None:
                raise ValueError(f"{h!r} is not a host name (give it without scheme or port)")
            names.add(parsed[0])
        self._names = frozenset(names - {""})
        bind_ip = _ip(self.bind_host.strip("[]"))
        self._any_ip = self.bind_host in _WILDCARD_HOSTS
        self._loopback_ips = bool(bind_ip and bind_ip.is_loopback) or self.bind_host == "localhost"
        self._connections: weakref.WeakSet = weakref.WeakSet()
        self.allowed_messages = ALLOWED_MESSAGES | (SHARE_MESSAGES if self.allow_share
                                                    else frozenset())

    # --- checks
    def host_ok(self, name: str) -> bool:
        if name in self._names:
            return True
        ip = _ip(name)  # an IP literal cannot be a DNS-rebinding name
        return ip is not None and (self._any_ip or (self._loopback_ips and ip.is_loopback))

    def token_ok(self, presented: bytes | None) -> bool:
        if self.token is None:
            return True
        if presented is None:
            return False
        return hmac.compare_digest(presented, self.token.encode())

    def origin_ok(self, origin: str, host: str) -> bool:
        if origin in self.allowed_origins or "*" in self.allowed_origins:
            return True
        return urlsplit(origin).netloc.lower() == host.lower()  # the page the server served

    def live_connections(self) -> int:
        return sum(1 for c in list(self._connections) if c.state is not State.CLOSED)

    def full(self) -> bool:
        return self.max_sessions is not None and self.live_connections() >= self.max_sessions

    # --- the request
    def process(self, connection: Any, request: Request, inner: Callable | None) -> Any:
        """The response for an HTTP request (None: go on), with the security headers."""
        host = split_host(request.headers.get("Host"))
        response = self._process(connection, request, inner, host)
        if response is not None:
            ok_host = host if host is not None and self.host_ok(host[0]) else (None, None)
            csp = content_security_policy(*ok_host)
            ctype = response.headers.get("Content-Type", "")
            for k, v in security_headers(csp, html_page=ctype.startswith("text/html")).items():
                response.headers[k] = v
        return response

    def _process(self, connection: Any, request: Request, inner: Callable | None,
                 host: tuple[str, int | None] | None) -> Any:
        headers = request.headers
        host_header = headers.get("Host", "")
        if host is None or not self.host_ok(host[0]):
            self.counts["refused: host"] += 1
            return _refused(http.HTTPStatus.FORBIDDEN, "this Host is not served here (a name "
                            "other than the bound address needs --allow-host NAME)")
        parts = urlsplit(request.path)
        path = parts.path
        if path == "/healthz":
            return _response(http.HTTPStatus.OK, b"ok\n")
        in_path: bytes | None = None
        rest = path
        if path.startswith(TOKEN_PATH):
            segment, slash, tail = path[len(TOKEN_PATH):].partition("/")
            in_path, rest = unquote_to_bytes(_to_bytes(segment)), slash + tail
        query = parse_qs(parts.query, keep_blank_values=True, errors="surrogateescape")
        from_query = query.get("token", [None])[0]
        auth = headers.get("Authorization", "")
        bearer = auth[7:] if auth.startswith("Bearer ") else None
        presented = in_path
        if presented is None and from_query is not None:
            presented = _to_bytes(from_query)
        if presented is None and bearer is not None:
            presented = _to_bytes(bearer)
        if self.token is None and in_path is not None:
            return _refused(http.HTTPStatus.NOT_FOUND, "no such page")
        if not self.token_ok(presented):
            self.counts["refused: token"] += 1
            return _refused(http.HTTPStatus.FORBIDDEN, "a valid token is required")
        if headers.get("Upgrade", "").lower() == "websocket":
            origin = headers.get("Origin")
            if origin is not None and not self.origin_ok(origin, host_header):
                self.counts["refused: origin"] += 1
                return _refused(http.HTTPStatus.FORBIDDEN, f"origin {origin!r} is not allowed")
            if self.full():
                self.counts["refused: full"] += 1
                return _refused(http.HTTPStatus.SERVICE_UNAVAILABLE,
                                f"the explorer is full ({self.max_sessions} sessions)")
            connection._scalejam_gate = ConnectionGate(self)
            self._connections.add(connection)
            self.counts["accepted"] += 1
            return None  # go on with the websocket handshake
        return self._page(connection, request, inner, parts.query, in_path, rest)

    def _page(self, connection: Any, request: Request, inner: Callable | None, query: str,
              in_path: bytes | None, rest: str) -> Any:
        base = f"{TOKEN_PATH}{quote(self.token)}" if self.token is not None else ""
        target, changed = strip_overrides(f"{rest or '/'}?{query}" if query else rest or "/",
                                          drop=frozenset({"token"}))
        if changed:
            self.counts["stripped: client override"] += 1
        if changed or rest == "" or (self.token is not None and in_path is None):
            return _redirect(base + target)  # the page must be at /t/<token>/ to find its ws
        if rest == "/status":
            body = (self.status() if self.status else "ok") + "\n"
            return _response(http.HTTPStatus.OK, body.encode())
        reply = self.api(rest, query) if self.api is not None else None  # ui hook
        if reply is not None:
            return _response(http.HTTPStatus(reply[0]), reply[1], reply[2])
        if self.full() and rest in ("/", "/index.html"):
            self.counts["refused: full"] += 1
            page = message_page("The explorer is full",
                                f"{self.max_sessions} sessions are open, the most this server "
                                "takes. Close another tab of it, or try again later.")
            return _response(http.HTTPStatus.SERVICE_UNAVAILABLE, page, "text/html",
                             {"Retry-After": "30"})
        self.counts["page"] += 1
        if inner is None:
            return None
        return inner(connection, Request(rest, request.headers))


_PENDING: AccessPolicy | None = None
_PENDING_LOCK = threading.Lock()


def _wrap_process_request(policy: AccessPolicy, inner: Callable | None) -> Callable:
    def process_request(connection: Any, request: Any) -> Any:
        try:
            return policy.process(connection, request, inner)
        except Exception:  # a bug, or input nothing above expected: refuse, never a 500
            traceback.print_exc()
            policy.counts["refused: bad request"] += 1
            return _refused(http.HTTPStatus.BAD_REQUEST, "malformed request")

    return process_request


class _Forward:
    """A module stand-in that overrides some attributes and forwards the rest."""

    def __init__(self, real: Any, **overrides: Any) -> None:
        self._real, self._over = real, overrides

    def __getattr__(self, name: str) -> Any:
        if name in self._over:
            return self._over[name]
        return getattr(self._real, name)


_REAL_WEBSOCKETS = viser_infra.websockets


def _serve(*args: Any, process_request: Callable | None = None, **kwargs: Any) -> Any:
    policy = _PENDING
    if policy is not None:
        process_request = _wrap_process_request(policy, process_request)
        kwargs.update(max_size=policy.max_frame_bytes, max_queue=MAX_QUEUED_FRAMES,
                      ping_interval=policy.ping_interval, ping_timeout=policy.ping_timeout)
    return _REAL_WEBSOCKETS.asyncio.server.serve(*args, process_request=process_request,
                                                 **kwargs)


# viser's infra calls ``websockets.asyncio.server.serve(..., process_request=...)`` when its
# server thread binds; route that one call through _serve. Other servers pass unchanged.
viser_infra.websockets = _Forward(  # type: ignore[assignment]  # a module stand-in
    _REAL_WEBSOCKETS,
    asyncio=_Forward(_REAL_WEBSOCKETS.asyncio,
                     server=_Forward(_REAL_WEBSOCKETS.asyncio.server, serve=_serve)))
# ... and its per-connection consumer (looked up when each connection starts) through the gate,
# for connections a policy accepted; others get viser's own.
viser_infra._message_consumer = _gated_consumer


@contextlib.contextmanager
def access_policy(policy: AccessPolicy) -> Iterator[None]:
    """Create a ``ViserServer`` inside this block to give it ``policy``."""
    global _PENDING  # noqa: PLW0603  (read by the server thread while the server binds)
    with _PENDING_LOCK:
        _PENDING = policy
        try:
            yield
        finally:
            _PENDING = None

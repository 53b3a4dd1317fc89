"""The HTTP handshake: who may open the page and the websocket (:class:`AccessPolicy`).

The ``Host`` must be one the server serves (DNS rebinding), the token must be presented (in the
path ``/t/<token>/``, as ``?token=``, which redirects there, or as ``Authorization: Bearer``;
never a cookie, which every port of the host would receive), a websocket's ``Origin`` must be
the page's own, the number of connections is capped (with a token set, a connection without it
is refused before it is counted, so tokenless clients cannot fill the cap), viser's client
overrides of its server address (``?websocket=``, ``?playbackPath=``) are stripped by a
redirect, and every response carries a Content-Security-Policy that lets the page talk to its
own origin only (:mod:`app.webpage`).

:func:`bind` creates a ``ViserServer`` whose one ``websockets.asyncio.server.serve(...,
process_request=...)`` call goes through the policy: viser's module is swapped only while the
server binds, under a lock, and the policy travels in a closure, never a module global.
"""

from __future__ import annotations

import contextlib
import hmac
import http
import ipaddress
import string
import threading
import traceback
import weakref
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, TypeVar
from urllib.parse import parse_qs, quote, unquote_to_bytes, urlsplit

import viser.infra._infra as viser_infra
from websockets.datastructures import Headers
from websockets.http11 import Request, Response
from websockets.protocol import State

from ..limits import DEFAULT_MAX_SESSIONS
from ..webpage import content_security_policy, message_page, security_headers, strip_overrides
from .gate import (
    ALLOWED_MESSAGES,
    MAX_FRAME_BYTES,
    MAX_IN_FLIGHT,
    MAX_QUEUED_FRAMES,
    SHARE_MESSAGES,
    ConnectionGate,
)

__all__ = ["PING_INTERVAL", "PING_TIMEOUT", "STALL_SECONDS", "TOKEN_PATH", "AccessPolicy",
           "bind", "check_token", "split_host"]

STALL_SECONDS = 30.0  # a client whose socket takes no bytes for this long is closed
PING_INTERVAL = 20.0
PING_TIMEOUT = 20.0
TOKEN_PATH = "/t/"
TOKEN_ALPHABET = frozenset(string.ascii_letters + string.digits + "-._~")
MAX_TOKEN_CHARS = 256
_WILDCARD_HOSTS = frozenset({"0.0.0.0", "::", ""})
_BIND_LOCK = threading.Lock()  # one server binds at a time (viser's module is swapped then)
T = TypeVar("T")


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
    # the JSON routes (app/headless.py): (path, query) -> (status, body, content type) or None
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
        reply = self.api(rest, query) if self.api is not None else None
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


@contextlib.contextmanager
def _serving(policy: AccessPolicy) -> Iterator[None]:
    real = viser_infra.websockets

    def serve(*args: Any, process_request: Callable | None = None, **kwargs: Any) -> Any:
        kwargs.update(max_size=policy.max_frame_bytes, max_queue=MAX_QUEUED_FRAMES,
                      ping_interval=policy.ping_interval, ping_timeout=policy.ping_timeout)
        return real.asyncio.server.serve(
            *args, process_request=_wrap_process_request(policy, process_request), **kwargs)

    with _BIND_LOCK:
        viser_infra.websockets = _Forward(  # type: ignore[assignment]  # a module stand-in
            real, asyncio=_Forward(real.asyncio, server=_Forward(real.asyncio.server,
                                                                 serve=serve)))
        try:
            yield
        finally:
            viser_infra.websockets = real


def bind(policy: AccessPolicy, make: Callable[[], T]) -> T:
    """``make()`` (which creates a ``ViserServer``) with ``policy`` in front of its handshake
    and frame limits on its websockets."""
    with _serving(policy):
        return make()

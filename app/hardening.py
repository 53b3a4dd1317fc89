"""What viser 1.1.1 trusts and the explorer must not: hostile clients, foreign pages, big files.

viser applies any property a client names in a ``GuiUpdateMessage`` (its callback list
included), casts values without range or finiteness checks, accepts uploads of any size and
websocket handshakes from any page's origin. This module puts checks in front of it:

* :func:`guard_gui`: replaces a GUI API's update handler with one that passes only ``value``
  changes, of enabled controls, of the right type, finite and clamped to the control's range;
  and refuses uploads over a size cap before any byte is buffered.
* :func:`access_policy`: a context manager under which a new ``ViserServer`` binds with a
  handshake check: a foreign ``Origin`` gets 403 unless allowed, and with a token every page
  and websocket must present it (query ``?token=``, then a cookie; compared in constant time).

Both rely on viser internals (the handler registry, the ``process_request`` hook of its
``websockets.serve`` call); ``tests/test_viser_internals.py`` fails if an upgrade changes them.
"""

from __future__ import annotations

import contextlib
import hmac
import http
import math
import threading
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import parse_qs, urlsplit

import viser.infra._infra as viser_infra
from viser import _gui_handles as gh
from viser import _messages as vm
from websockets.datastructures import Headers
from websockets.http11 import Response

__all__ = ["AccessPolicy", "GuiGuard", "access_policy", "guard_gui"]

MAX_UPLOAD_BYTES = 1 << 20  # 1 MiB: the only uploads are parameter files
MAX_TEXT = 1000  # characters in a text control
TOKEN_COOKIE = "scalejam_token"


@dataclass
class GuiGuard:
    """Counts what the guard let through, changed and refused (tests read these)."""

    counts: Counter = field(default_factory=Counter)
    # Sliders whose typed values the session range-checks itself: a valid value beyond a
    # slider's ends widens the slider, an invalid one is refused with its reason. These pass
    # finite but unclamped (the model's own checks bound them).
    free: set[str] = field(default_factory=set)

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


@dataclass(frozen=True)
class AccessPolicy:
    """Who may open the page and the websocket."""

    token: str | None = None
    allowed_origins: tuple[str, ...] = ()  # besides the server's own host
    status: Callable[[], str] | None = None  # the /healthz body
    counts: Counter = field(default_factory=Counter, compare=False)

    def _token_ok(self, presented: str | None) -> bool:
        if self.token is None:
            return True
        if presented is None:
            return False
        return hmac.compare_digest(presented.encode(), self.token.encode())

    def check(self, request: Any) -> tuple[bool, str, bool]:
        """(allowed, reason, token_came_in_query) for an HTTP or websocket request."""
        headers = request.headers
        query = parse_qs(urlsplit(request.path).query)
        from_query = query.get("token", [None])[0]
        cookie = None
        for part in headers.get("Cookie", "").split(";"):
            name, _, value = part.strip().partition("=")
            if name == TOKEN_COOKIE:
                cookie = value
        auth = headers.get("Authorization", "")
        bearer = auth[7:] if auth.startswith("Bearer ") else None
        presented = from_query or bearer or cookie
        if headers.get("Upgrade", "").lower() == "websocket":
            origin = headers.get("Origin")
            if origin is not None and not self._origin_ok(origin, headers.get("Host", "")):
                self.counts["refused: origin"] += 1
                return False, f"origin {origin!r} is not allowed", False
        if urlsplit(request.path).path == "/healthz":
            return True, "", False
        if not self._token_ok(presented):
            self.counts["refused: token"] += 1
            return False, "a valid token is required", False
        self.counts["accepted"] += 1
        return True, "", from_query is not None

    def _origin_ok(self, origin: str, host: str) -> bool:
        if origin in self.allowed_origins or "*" in self.allowed_origins:
            return True
        netloc = urlsplit(origin).netloc
        return netloc == host  # the page the server itself served


_PENDING: AccessPolicy | None = None
_PENDING_LOCK = threading.Lock()


def _forbidden(reason: str) -> Response:
    body = (f"403 Forbidden: {reason}. Open the URL that `scalejam serve` printed.\n").encode()
    return Response(http.HTTPStatus.FORBIDDEN, "Forbidden",
                    Headers({"Content-Type": "text/plain; charset=utf-8",
                             "Content-Length": str(len(body))}), body)


def _wrap_process_request(policy: AccessPolicy, inner: Callable | None) -> Callable:
    def process_request(connection: Any, request: Any) -> Any:
        ok, reason, from_query = policy.check(request)
        if not ok:
            return _forbidden(reason)
        if urlsplit(request.path).path == "/healthz":
            body = ((policy.status() if policy.status else "ok") + "\n").encode()
            return Response(http.HTTPStatus.OK, "OK", Headers(
                {"Content-Type": "text/plain", "Content-Length": str(len(body))}), body)
        response = inner(connection, request) if inner is not None else None
        if response is not None and from_query and policy.token is not None:
            response.headers["Set-Cookie"] = (
                f"{TOKEN_COOKIE}={policy.token}; HttpOnly; SameSite=Strict; Path=/")
        return response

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
    return _REAL_WEBSOCKETS.asyncio.server.serve(*args, process_request=process_request,
                                                 **kwargs)


# viser's infra calls ``websockets.asyncio.server.serve(..., process_request=...)`` when its
# server thread binds; route that one call through _serve. Other servers pass unchanged.
viser_infra.websockets = _Forward(
    _REAL_WEBSOCKETS,
    asyncio=_Forward(_REAL_WEBSOCKETS.asyncio,
                     server=_Forward(_REAL_WEBSOCKETS.asyncio.server, serve=_serve)))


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


"""A small viser protocol client for tests and benchmarks: connects like a browser tab would.

It speaks viser's wire format (client -> server: msgpack of a message dict; server -> client:
16-byte header, zstd-compressed msgpack ``{"messages": [...]}``, then raw binary buffers),
keeps a table of the GUI elements it was sent, and can change a control's value.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import msgspec
import viser
import viser._messages as vm
import websockets.sync.client
import zstandard


def decode_frame(frame: bytes) -> list[dict[str, Any]]:
    inner_len = int.from_bytes(frame[:8], "little")
    comp_len = int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16:16 + comp_len],
                                                    max_output_size=inner_len)
    return msgspec.msgpack.decode(inner)["messages"]


class ViserTestClient:
    def __init__(self, port: int, host: str = "127.0.0.1", timeout: float = 20.0,
                 origin: str | None = None, token: str | None = None,
                 headers: dict[str, str] | None = None) -> None:
        extra = dict(headers or {})
        if origin:
            extra["Origin"] = origin
        query = f"/t/{token}" if token is not None else ""
        self.ws = websockets.sync.client.connect(
            f"ws://{host}:{port}{query}", subprotocols=[f"viser-v{viser.__version__}"],
            max_size=None, open_timeout=timeout, additional_headers=extra or None)
        self.gui: dict[str, dict[str, Any]] = {}  # uuid -> {"type", "props", "value"}
        self.received: list[tuple[float, dict[str, Any]]] = []
        self._cv = threading.Condition()
        self._closed = False
        self.errors: list[BaseException] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.send(vm.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, -0.17, 0.07), fov=1.0, near=0.01,
            far=100.0, image_height=720, image_width=1280, look_at=(0.0, 0.0, 0.02),
            up_direction=(0.0, 0.0, 1.0)))

    def send(self, message: vm.Message) -> None:
        self.ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def send_raw(self, data: bytes) -> None:
        self.ws.send(data)

    def _read(self) -> None:
        try:
            while True:
                frame = self.ws.recv()
                now = time.perf_counter()
                assert isinstance(frame, bytes)
                with self._cv:
                    for m in decode_frame(frame):
                        self._apply(m)
                        self.received.append((now, m))
                    self._cv.notify_all()
        except websockets.exceptions.ConnectionClosed:
            pass
        except BaseException as e:  # surfaced by tests through .errors
            self.errors.append(e)
        finally:
            with self._cv:
                self._closed = True
                self._cv.notify_all()

    def _apply(self, m: dict[str, Any]) -> None:
        t = m.get("type", "")
        if t == "LocalStorageGetItemRequestMessage":
            # A browser answers from its storage; this client runs no page script, so it has
            # nothing stored: the explorer then uses its defaults (no link, no renderer).
            self.send(vm.LocalStorageGetItemResponseMessage(
                value=None, error=None, request_uuid=m["request_uuid"]))
            return
        if t.startswith("Gui") and t.endswith("Message") and "props" in m and "uuid" in m:
            self.gui[m["uuid"]] = {"type": t, "props": dict(m["props"]), "value": m.get("value")}
        elif t == "GuiUpdateMessage" and m["uuid"] in self.gui:
            entry = self.gui[m["uuid"]]
            for k, v in m["updates"].items():
                if k == "value":
                    entry["value"] = v
                else:
                    entry["props"][k] = v
        elif t == "GuiRemoveMessage":
            self.gui.pop(m.get("uuid", ""), None)

    @property
    def closed(self) -> bool:
        return self._closed

    def notifications(self) -> list[str]:
        """The notifications the server showed this client ("title: body"), oldest first."""
        with self._cv:
            shown = [m.get("props", {}) for _, m in self.received
                     if m.get("type") == "NotificationShowMessage"]
        return [f"{p.get('title', '')}: {p.get('body', '')}" for p in shown]

    def why_closed(self) -> str:
        """How the connection ended ("open" if it has not): the server's close code and reason
        (the explorer's guard names its reason: a stalled reader, a missed pong, ...)."""
        if not self._closed:
            return "open"
        return f"closed ({self.ws.close_code} {self.ws.close_reason!r})"

    def wait_for(self, predicate: Callable[[], bool], timeout: float = 20.0) -> bool:
        with self._cv:
            return self._cv.wait_for(lambda: predicate() or self._closed, timeout) and predicate()

    def find(self, label: str, kind: str | None = None) -> str:
        for uuid, e in self.gui.items():
            if e["props"].get("label") == label and (kind is None or e["type"] == kind):
                return uuid
        raise KeyError(label)

    def find_startswith(self, prefix: str) -> str:
        for uuid, e in self.gui.items():
            if str(e["props"].get("label", "")).startswith(prefix):
                return uuid
        raise KeyError(prefix)

    def plots(self) -> list[str]:
        return [u for u, e in self.gui.items() if e["type"] == "GuiPlotlyMessage"]

    def wait_ready(self, timeout: float = 60.0) -> str:
        """Wait for the session's first result; return the hysteresis plot's uuid."""
        def find() -> str | None:
            for u in self.plots():
                j = self.plot_json(u)
                if '"Force-displacement' in j and '"jammed (' in j:
                    return u
            return None

        if not self.wait_for(lambda: find() is not None, timeout):
            raise TimeoutError("no first result from the explorer")
        u = find()
        assert u is not None
        return u

    def plot_json(self, uuid: str) -> str:
        return str(self.gui[uuid]["props"].get("_plotly_json_str", ""))

    def set_value(self, uuid: str, value: Any) -> None:
        self.send(vm.GuiUpdateMessage(uuid, {"value": value}))

    def close(self) -> None:
        try:
            self.ws.close()
        finally:
            self._reader.join(timeout=5.0)

"""Drive one explorer tab through its public surface: its widgets, uploads and waits.

Tests set a widget's value (``widget(s, "f_t").value = 4.0``: viser runs the callbacks as for
a client's update), upload files as the upload buttons do, and wait for the runner. Widget keys
are setting and option names (``app.controls``), the fields of ``app.panels.Widgets`` and
``Results`` and of the studies' ``StudyControls`` and ``StudyTabs``, with ``plot:KIND``,
``export:KEY`` and ``free:NAME`` for the plots, export buttons and fit checkboxes.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from types import SimpleNamespace
from typing import Any

import viser._messages as vm
from scalejam_app.page import Hello, RecordingPage
from scalejam_app.security.gate import UPLOAD_PART_BYTES
from scalejam_app.server import Explorer
from scalejam_app.session import Session
from viser_client import ViserTestClient

__all__ = ["hysteresis", "open_tab", "presenting", "send_upload", "settle", "upload", "widget"]

_PLOTS = {"map": ("tabs", "map_plot"), "residuals": ("tabs", "residuals")}


def open_tab(server: Any, page: RecordingPage | None = None, *, hello: Hello | None = None,
             preset: str = "tension", fast: bool = True, **kwargs: Any) -> Session:
    """A session on ``server``'s GUI, started and with its first result on screen."""
    page = page if page is not None else RecordingPage(hello_reply=hello or Hello())
    s = Session(server.gui, server.scene, server.atomic, page, preset=preset, fast_render=fast,
                **kwargs)
    assert s.wait_ready(60)
    return s


def settle(s: Session, timeout: float = 60.0) -> None:
    """Wait until every submitted state is computed and shown."""
    assert s.runner.wait_idle(timeout)


def widget(s: Session, key: str) -> Any:
    """The handle of one widget of the tab."""
    kind, _, name = key.partition(":")
    if kind == "plot":
        if name in _PLOTS:
            part, attr = _PLOTS[name]
            return getattr(getattr(s.studies, part), attr)
        return s.results.plot(name)
    if kind == "export":
        return s.w.exports[name]
    if kind == "free":
        return s.studies.controls.free[name]
    if key in s.controls.handles:
        return s.controls.handles[key]
    for part in (s.w, s.results, s.studies.controls, s.studies.tabs):
        if hasattr(part, key):
            return getattr(part, key)
    raise KeyError(key)


def upload(s: Session, name: str, content: bytes, *, measurement: bool = False,
           client: Any = None) -> None:
    """Upload a file as the tab's upload button does (a parameter file, or a measurement)."""
    f = SimpleNamespace(name=name, content=content)
    if measurement:
        s.studies.load_measurement(f, client)
    else:
        s.load_file(f, client)


def hysteresis(s: Session) -> dict[str, Any]:
    """The hysteresis plot's figure as sent to the browser."""
    return json.loads(s.results.hysteresis._plotly_json_str)


def send_upload(c: Any, data: bytes, transfer: str = "t1", name: str = "p.json",
                declared: int | None = None, parts: list[bytes] | None = None,
                button: str = "Load parameters (JSON)") -> None:
    """Upload ``data`` from a websocket client (tests/viser_client.py) as viser's page does:
    a start message, then parts of at most ``UPLOAD_PART_BYTES``."""
    up = c.find(button)
    chunks = parts if parts is not None else [data[i:i + UPLOAD_PART_BYTES]
                                              for i in range(0, len(data), UPLOAD_PART_BYTES)]
    c.send(vm.FileTransferStartUpload(
        source_component_uuid=up, transfer_uuid=transfer, filename=name,
        mime_type="application/json", part_count=len(chunks),
        size_bytes=len(data) if declared is None else declared))
    for i, chunk in enumerate(chunks):
        c.send(vm.FileTransferPart(source_component_uuid=up, transfer_uuid=transfer,
                                   part_index=i, content=chunk))


@contextmanager
def presenting() -> Iterator[tuple[Explorer, ViserTestClient, ViserTestClient]]:
    """A presenter-mode explorer (``serve --shared``, on the software path) and two protocol
    clients: ``a`` presents, ``b`` watches. Stopped, and the clients closed, on exit."""
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, shared=True)
    clients: list[ViserTestClient] = []
    try:
        a, b = ViserTestClient(ex.port), ViserTestClient(ex.port)
        clients += [a, b]
        a.wait_ready()
        b.wait_ready()

        def present_button() -> bool:  # (viser adds it on its pool, maybe after the plot)
            try:
                return bool(a.find_startswith("Present ("))
            except KeyError:
                return False

        assert a.wait_for(present_button, 20)
        a.set_value(a.find_startswith("Present ("), True)
        assert a.wait_for(lambda: ex.presenter is not None and ex.presenter.holder is not None,
                          20)
        yield ex, a, b
    finally:
        for c in clients:
            c.close()
        ex.stop()

"""The viser (and websockets) internals app/security and app/webpage.py rely on, beside
tests/test_viser_internals.py. If an upgrade changes them, these fail.
"""

from __future__ import annotations

import inspect

import viser
from viser import _gui_api


def test_the_message_consumer_is_looked_up_per_connection():
    """app/security replaces ``_message_consumer`` (the gate on each websocket's frames);
    viser's handler must call it through the module global, with these arguments."""
    import viser.infra._infra as infra
    from scalejam_app.security import gate

    gate.install_gate()

    worker = inspect.getsource(infra.WebsockServer._background_worker)
    assert "_message_consumer(connection, handle_incoming, message_class)" in worker
    assert list(inspect.signature(gate.REAL_CONSUMER).parameters) == [
        "websocket", "handle_message", "message_class"]
    assert infra._message_consumer is gate.gated_consumer
    # each message becomes tasks created right away (they inherit the gate's context)
    assert "event_loop.create_task(" in worker and "def handle_incoming" in worker


def test_the_callback_pool_is_taken_from_the_server():
    """Per-client pool accounting swaps ``_thread_executor`` on the server, its GUI and scene
    APIs; each ClientHandle takes the server's when it is made."""
    src = inspect.getsource(viser.ClientHandle.__init__)
    assert src.count("thread_executor=server._thread_executor") >= 2
    init = inspect.getsource(viser.ViserServer.__init__)
    assert "self._thread_executor = ThreadPoolExecutor(max_workers=32)" in init
    gui_src = inspect.getsource(_gui_api.GuiApi._handle_gui_updates)
    assert "self._thread_executor.submit(" in gui_src


def test_a_clients_connection_is_found_by_its_id():
    """gate_of (a tab's studies and fits counted against its client) reads the websocket
    server's ``_live_connections``, filled before the connect callbacks run."""
    import viser.infra._infra as infra

    worker = inspect.getsource(infra.WebsockServer._background_worker)
    assert "self._live_connections[client_id] = connection" in worker
    assert worker.index("self._live_connections[client_id] = connection") < worker.index(
        "self._client_connect_cb")
    assert "self._websock_server = server" in inspect.getsource(viser.ViserServer.__init__)


def test_form_dirty_messages_are_rebroadcast_by_viser():
    """Why the gate drops every client message type the explorer does not use."""
    src = inspect.getsource(_gui_api.GuiApi._handle_gui_form_dirty)
    assert "queue_message(message)" in src


def test_the_websocket_connection_internals_the_watchdog_reads():
    """ConnectionGate.watch_writes reads ``paused`` and wraps ``resume_writing``; a stalled
    ping waits in ``drain`` (why keepalive alone cannot close such a client)."""
    import websockets.asyncio.connection as wc

    assert "self.paused: bool = False" in inspect.getsource(wc.Connection.__init__)
    assert "self.paused = False" in inspect.getsource(wc.Connection.resume_writing)
    assert "await self.drain()" in inspect.getsource(wc.Connection.send_context)
    for name in ("resume_writing", "pause_writing", "state", "remote_address"):
        assert hasattr(wc.Connection, name), name


def test_the_page_layout_the_content_policy_hashes():
    """One loader script with a base-88 zstd payload (CSS then JS) that it inserts as an inline
    module script; app/webpage.py decodes it and hashes both scripts."""
    from scalejam_app import webpage

    page = webpage.client_page()
    assert page.css_bytes > 10_000 and page.app_bytes > 1_000_000
    plugin = (webpage.VISER_INDEX.parents[1] / "vite-plugin-compress-html.mts").read_text()
    assert 'if ("\\"&<>\'`".includes(ch)) continue;' in plugin  # the base-88 alphabet
    assert 'e.type="module";e.textContent=code' in plugin


def test_the_client_takes_its_server_only_from_these_query_keys():
    """The client's URL keys: ``websocket`` and ``playbackPath`` redirect it (stripped by the
    server); the others only change the display. A new key in an upgrade fails here."""
    import re

    from scalejam_app import webpage

    src = webpage.VISER_INDEX.parents[1] / "src"
    keys = set()
    for f in src.rglob("*.ts*"):
        if "test" in f.name or "playground" in f.name:
            continue
        keys |= set(re.findall(r'searchParams\.get(?:All)?\(\s*"([A-Za-z]+)"', f.read_text()))
    keys.add(re.search(r'searchParamKey = "(\w+)"', (src / "SearchParamsUtils.ts").read_text())[1])
    display = {"dummyWindowDimensions", "dummyWindowTitle", "darkMode", "showStats", "fixedDpr",
               "logCamera", "hideViserLogo", "forceOrbitOriginTool", "initialCameraPosition",
               "initialCameraLookAt", "initialCameraUp", "initialCameraFov", "initialCameraNear",
               "initialCameraFar"}
    assert keys - display == set(webpage.CLIENT_OVERRIDE_KEYS), keys - display
    app = (src / "App.tsx").read_text()
    assert "window.location.href" in app and 'server.split("?")[0]' in app  # ws URL = page path

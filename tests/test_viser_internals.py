"""The viser internals the explorer relies on. If a viser upgrade changes them, these fail.

- ``GuiPlotlyHandle._plotly_json_str``: the app sends plotly JSON through this prop directly
  (building a ``go.Figure`` per slider change costs tens of ms).
- ``ViserServer.request_share_url`` is looked up on the instance when a client asks for a share
  tunnel, so the instance override refuses it.
- ``window.__viserTestpoints.rendererInfo`` (browser tests) is checked in test_browser.py.
- ``window.__viserTestpoints.devSettings`` and its ``fixedDpr``: the page script sets the 3D's
  pixel ratio on a software renderer.
- a panel's tab strip names each tab by its container id (``data-dock-tab``) and activates it
  on Enter: the page script brings the Arm tab to the front that way.
- a label's column narrows by 0.6375 em per folder, an unlabelled folder too: the page script
  gives a collapsed folder's labels (app/lazy.py) their labelled folders' width.
- a message buffer's ``message_event`` is set from the queuing thread: app/wakeup.py makes
  that safe.
"""

from __future__ import annotations

import inspect
from pathlib import Path

import viser
from scalejam_app.server import Explorer
from viser import _gui_handles, _messages

VERIFIED = "1.1.1"


def test_viser_is_the_verified_version():
    assert viser.__version__ == VERIFIED, (
        f"viser {viser.__version__} is not the verified {VERIFIED}: re-check the internals "
        "listed in this file, then update pyproject.toml and VERIFIED")


def test_plotly_json_prop_exists_and_is_sent():
    assert "_plotly_json_str" in {f.name for f in _messages.GuiPlotlyProps.__dataclass_fields__
                                  .values()}
    src = inspect.getsource(_gui_handles.GuiPlotlyHandle)
    assert "self._plotly_json_str = json_str" in src


def test_share_request_goes_through_the_instance_attribute():
    src = inspect.getsource(viser.ViserServer.__init__)
    assert "self.request_share_url" in src and "ShareUrlRequest" in src
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    try:
        assert ex.server.request_share_url() is None
    finally:
        ex.stop()


def test_hardening_hooks_exist():
    """app/security swaps viser's own handlers and wraps its websockets.serve call."""
    import viser.infra._infra as infra
    from viser import _gui_api

    src = inspect.getsource(_gui_api.GuiApi.__init__)
    for needle in ("_messages.GuiUpdateMessage, self._handle_gui_updates",
                   "_messages.FileTransferStartUpload, self._handle_file_transfer_start"):
        assert needle in src
    for name in ("_handle_gui_updates", "_handle_file_transfer_start"):
        assert hasattr(_gui_api.GuiApi, name)
    worker = inspect.getsource(infra.WebsockServer._background_worker)
    assert "websockets.asyncio.server.serve(" in worker and "process_request=" in worker
    assert "unregister_handler" in dir(infra.WebsockMessageHandler)
    from scalejam_app.security.http import AccessPolicy, bind

    real, seen = infra.websockets, []
    bind(AccessPolicy(), lambda: seen.append(infra.websockets.asyncio.server.serve))
    assert seen and seen[0] is not real.asyncio.server.serve  # the wrap is in place to bind
    assert infra.websockets is real  # and only then


def test_a_scripts_redundancy_key_decides_what_new_viewers_replay():
    """app/page.py gives presenter mode's setQuery/setTitle scripts a fixed redundancy key:
    viser's broadcast buffer must keep one message per key, asking the message itself."""
    from viser.infra._async_message_buffer import AsyncMessageBuffer

    src = inspect.getsource(AsyncMessageBuffer)
    assert "message.redundancy_key()" in src and "id_from_redundancy_key" in src


def test_the_client_takes_a_fixed_pixel_ratio_from_its_dev_settings():
    """app/web/explorer.js draws a software renderer's 3D coarser by setting viser's own
    ``fixedDpr`` developer setting, through the store the client puts on
    ``window.__viserTestpoints.devSettings``; the canvas then renders at that ratio."""
    src = Path(viser.__file__).parent / "client" / "src"
    app = (src / "App.tsx").read_text()
    assert "devSettings: viewer.useDevSettings" in app and "w.__viserTestpoints" in app
    assert "dpr={fixedDpr ?? undefined}" in app
    assert "fixedDpr: number | null" in (src / "DevSettingsStore.ts").read_text()
    assert "set: (arg: SetArg<T>) => void" in (src / "store.ts").read_text()


def test_a_panels_tab_is_named_by_its_container_id_and_activated_by_enter():
    """app/web/explorer.js brings a result tab to the front (``scalejam.showTab``, the Arm tab
    when a link opens arm mode) by finding ``[data-dock-tab=<the tab handle's _id>]`` and
    pressing Enter on it, as viser's keyboard users do. (The browser side is
    tests/test_browser_arm.py.)"""
    src = Path(viser.__file__).parent / "client" / "src"
    frame = (src / "dock" / "TabGroupFrame.tsx").read_text()
    assert "data-dock-tab={paneId}" in frame and 'role="tab"' in frame
    assert "onActivate: (id) => dock.activateTab(group.id, id)" in frame
    assert 'event.key !== "Enter"' in (src / "dock" / "gestures.ts").read_text()
    dock = (src / "ControlPanel" / "ControlPanelDock.tsx").read_text()
    assert "ids: panel.props._tab_container_ids" in dock
    assert "_id: str  # Used as container ID of children." in inspect.getsource(
        _gui_handles.GuiTabHandle)


def test_a_label_column_narrows_per_folder_unlabelled_ones_too():
    """app/web/explorer.js widens the labels of a collapsed folder's controls (held in a hidden
    unlabelled folder, app/lazy.py) to their labelled folders' depth, by the client's own
    rule; the browser side is tests/test_browser.py's lazy-folder test."""
    src = Path(viser.__file__).parent / "client" / "src" / "components"
    common = (src / "common.tsx").read_text()
    assert "width: `${7.25 - props.folderDepth * 0.6375}em`" in common
    assert "<label htmlFor={props.uuid}>" in common
    folder = (src / "Folder.tsx").read_text()
    unlabelled = folder[folder.index("if (label === null)"):folder.index("const ToggleIcon")]
    assert "folderDepth: guiContext.folderDepth + 1" in unlabelled


def test_a_message_buffer_wakes_its_sender_as_app_wakeup_expects():
    """app/wakeup.py swaps each buffer's ``message_event`` for one that may be set from any
    thread. It relies on viser making it in ``__init__`` (an ``asyncio.Event`` field), setting
    it from the queuing thread and then again through ``call_soon_threadsafe``, and reading
    it nowhere but its own sender (``wait``, ``clear``)."""
    from viser.infra import _async_message_buffer as amb

    src = inspect.getsource(amb)
    assert "message_event: asyncio.Event = dataclasses.field(default_factory=asyncio.Event)" in src
    push = inspect.getsource(amb.AsyncMessageBuffer.push)
    assert "self.message_event.set()" in push
    assert "call_soon_threadsafe(self.message_event.set)" in push
    uses = {line.strip() for line in src.splitlines() if "message_event." in line}
    assert uses <= {"self.message_event.set()", "await self.message_event.wait()",
                    "self.message_event.clear()",
                    "self.event_loop.call_soon_threadsafe(self.message_event.set)"}, uses
    root = Path(viser.__file__).parent
    elsewhere = [p for p in root.rglob("*.py") if p.name != "_async_message_buffer.py"
                 and any("message_event." in line.split("#", 1)[0]
                         for line in p.read_text().splitlines())]
    assert not elsewhere, elsewhere

"""Presenter mode (``scalejam serve --shared``): who presents, and the controls locked to them.

Every viewer shares one session. Each tab sees, at the top of the panel, who presents and a
button of its own: "Present" locks the shared controls to that tab (the others still see every
change, see the controls greyed out, and are told so if they try one anyway); "Stop
presenting" opens them to everyone again. A presenter who closes the tab releases the lock.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import viser
import viser._messages as vm

from .page import call_on
from .security.gui import GuiGuard

__all__ = ["Presenter"]


@dataclass
class _Viewer:
    client: viser.ClientHandle
    status: Any  # a markdown handle only this tab sees
    button: Any
    locked: bool = False  # its page greys out the shared controls (another tab presents)


class Presenter:
    """The lock of one shared session's controls, and every tab's view of it."""

    def __init__(self, server: viser.ViserServer, guard: GuiGuard, shared_uuids: set[str]
                 ) -> None:
        self._lock = threading.RLock()
        self._shared = shared_uuids  # the shared session's controls (the lock covers these)
        self.holder: int | None = None
        self.viewers: dict[int, _Viewer] = {}
        with server.gui.add_folder("Presenter", order=-100.0, expand_by_default=True) as f:
            self.folder = f
        guard.locked = self._locked
        guard.on_locked = self._refused

    # --- tabs -------------------------------------------------------------------------------
    def attach(self, client: viser.ClientHandle) -> None:
        """A new viewer (after :class:`app.viewers.ViewerScenes` has sent it the page
        script, which greys out the controls this sends it)."""
        with self.folder:  # elements only this tab sees, inside the shared folder
            status = client.gui.add_markdown("")
            button = client.gui.add_button("Present (lock the controls to this tab)")
        button.on_click(lambda _: self.toggle(client))
        with self._lock:
            self.viewers[client.client_id] = _Viewer(client, status, button)
        self.refresh()

    def detach(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self.viewers.pop(client.client_id, None)
            if self.holder == client.client_id:  # the presenter left: open to everyone
                self.holder = None
        self.refresh()

    def toggle(self, client: viser.ClientHandle) -> None:
        with self._lock:
            me = client.client_id
            if self.holder is None:
                self.holder = me
            elif self.holder == me:
                self.holder = None
            else:
                client.add_notification("Someone else presents",
                                        f"Tab {self.holder} holds the controls; they can stop "
                                        "presenting, or close their tab.", color="yellow",
                                        auto_close_seconds=6.0)
                return
        self.refresh()

    def refresh(self) -> None:
        with self._lock:
            holder, viewers = self.holder, list(self.viewers.items())
        n = len(viewers)
        for cid, v in viewers:
            if holder is None:
                text = (f"**Open:** any of the {n} viewer{'s' if n != 1 else ''} can change "
                        f"the controls. You are tab {cid}.")
                label, disabled = "Present (lock the controls to this tab)", False
            elif holder == cid:
                text = (f"**You present** (tab {cid}): the controls are yours; "
                        f"{n - 1} other viewer{'s watch' if n != 2 else ' watches'}.")
                label, disabled = "Stop presenting", False
            else:
                text = (f"**Tab {holder} presents:** you watch; the controls are locked to "
                        f"them. You are tab {cid}.")
                label, disabled = "Present (lock the controls to this tab)", True
            try:
                if v.status.content != text:
                    v.status.content = text
                if v.button.label != label:
                    v.button.label = label
                if v.button.disabled != disabled:
                    v.button.disabled = disabled
            except Exception:
                continue
        with self._lock:  # the latest holder's, whichever refresh runs last
            holder = self.holder
            shared = sorted(self._shared)
            for cid, v in self.viewers.items():
                locked = holder is not None and holder != cid
                if v.locked != locked:
                    v.locked = locked
                    call_on(v.client, "lock", shared if locked else [])

    # --- the guard's questions ---------------------------------------------------------------
    def _locked(self, client_id: Any, handle: Any) -> bool:
        with self._lock:
            holder = self.holder
        return (holder is not None and client_id != holder
                and handle._impl.uuid in self._shared)

    def may_change(self, client: Any) -> bool:
        """May ``client`` (a viser ClientHandle) change the shared state now? A refused viewer
        is told so (an upload, say, which the lock on controls does not see)."""
        cid = getattr(client, "client_id", None)
        with self._lock:
            holder = self.holder
            v = self.viewers.get(cid) if isinstance(cid, int) else None
        if holder is None or cid == holder:
            return True
        if v is not None:
            v.client.add_notification("Controls locked", f"Tab {holder} presents; files and "
                                      "controls are theirs until they stop presenting.",
                                      color="yellow", auto_close_seconds=5.0)
        return False

    def _refused(self, client_id: Any, handle: Any) -> None:
        """Tell the refused viewer, and put the control back to the value in force."""
        with self._lock:
            v = self.viewers.get(client_id)
            holder = self.holder
        if v is None:
            return
        v.client._websock_connection.queue_message(
            vm.GuiUpdateMessage(handle._impl.uuid, {"value": handle.value}))
        v.client.add_notification("Controls locked", f"Tab {holder} presents; the controls "
                                  "are theirs until they stop presenting.", color="yellow",
                                  auto_close_seconds=5.0)

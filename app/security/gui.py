"""The GUI handler's checks: only ``value`` changes, of enabled, visible controls (or a hidden
one the page script reports to), of the right type, finite and clamped to the control's range;
uploads refused over the cap before any byte is kept; in presenter mode, a control (or an
upload) of the shared session only from the presenter.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from viser import _gui_handles as gh
from viser import _messages as vm

from ..limits import MAX_UPLOAD_BYTES

__all__ = ["MAX_TEXT", "GuiGuard", "guard_gui"]

MAX_TEXT = 1000  # characters in a text control


@dataclass
class GuiGuard:
    """Counts what the guard let through, changed and refused (tests read these)."""

    counts: Counter = field(default_factory=Counter)
    # Sliders whose typed values the session range-checks itself: a valid value beyond a
    # slider's ends widens the slider, an invalid one is refused with its reason. These pass
    # finite but unclamped (the model's own checks bound them).
    free: set[str] = field(default_factory=set)
    # Hidden controls the page script itself writes (the window's width, app.layout): these
    # take values though hidden, still checked and clamped like any control of their kind.
    reports: set[str] = field(default_factory=set)
    # Presenter mode: (client id, handle) -> True when that client may not change that control
    # now (another tab presents); the refused client is told by ``on_locked``.
    locked: Callable[[Any, Any], bool] | None = None
    on_locked: Callable[[Any, Any], None] | None = None

    def sanitize(self, handle: Any, updates: dict[str, Any]) -> dict[str, Any] | None:
        """The update to apply, or None to drop it."""
        if set(updates) != {"value"}:
            self.counts["refused: not a value"] += 1
            return None
        hidden = getattr(handle, "visible", True) is False and handle._impl.uuid not in self.reports
        if getattr(handle, "disabled", False) or hidden:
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

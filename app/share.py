"""Copy link: the scenario, the pins and the camera in one link, within a sane length."""

from __future__ import annotations

from typing import Any

from scalejam_core.paramfile import Pin
from scalejam_core.scenario import Scenario

from .links import MAX_LINK_CHARS, camera_of, copy_link
from .page import Page

__all__ = ["copy_shared_link"]


def copy_shared_link(page: Page, origin: str, state: Scenario, pins: tuple[Pin, ...],
                     client: Any, arm: str = "") -> None:
    """Copy the link of ``state``, its ``pins``, ``client``'s camera and the arm's keys
    (``arm``, in arm mode) to the clipboard, and say what it carries (the scenario alone,
    and why, when the whole would be too long)."""
    cam = getattr(client, "camera", None)
    link, whole = copy_link(origin, state, pins,
                            None if cam is None else camera_of(cam.position, cam.look_at), arm)
    if not whole:
        page.notify("Link too long", f"With its pins the link would be longer than "
                    f"{MAX_LINK_CHARS:,} characters, which mail and chat tools may cut; the "
                    "copied link carries the scenario only. 'Download parameters and pins "
                    "(JSON)' under Export carries the pins.", "warning", client)
    what = "this state" + (f", pins {', '.join(p.name for p in pins)}" if pins and whole
                           else " (without pins)" if pins else "")
    page.call("copy", link)
    page.notify("Link copied", f"Paste it anywhere: it reopens {what} and the view (the token, "
                "if the server needs one, is not in it).", "success", client)

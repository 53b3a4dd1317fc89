"""Copy link: the scenario, the pins, the camera and the arm (with its pins) in one link,
within a sane length."""

from __future__ import annotations

from typing import Any

from scalejam_core.paramfile import Pin
from scalejam_core.scenario import Scenario

from .arm_model import ArmState, arm_pins_query
from .links import MAX_LINK_CHARS, camera_of, copy_link
from .page import Page

__all__ = ["copy_shared_link"]


def copy_shared_link(page: Page, origin: str, state: Scenario, pins: tuple[Pin, ...],
                     client: Any, arm: str = "",
                     arm_pins: tuple[tuple[str, ArmState], ...] = ()) -> None:
    """Copy the link of ``state``, its ``pins``, ``client``'s camera, the arm's keys (``arm``,
    in arm mode) and the pinned arms (as ``armpin.A=...``) to the clipboard, and say what it
    carries (the scenario and the arm alone, and why, when the whole would be too long)."""
    cam = getattr(client, "camera", None)
    link, whole = copy_link(origin, state, pins,
                            None if cam is None else camera_of(cam.position, cam.look_at), arm,
                            arm_pins_query(arm_pins))
    names = [p.name for p in pins] + [f"arm {n}" for n, _ in arm_pins]
    if not whole:
        page.notify("Link too long", f"With its pins the link would be longer than "
                    f"{MAX_LINK_CHARS:,} characters, which mail and chat tools may cut; the "
                    "copied link carries the scenario only. 'Download parameters and pins "
                    "(JSON)' under Export carries the pins.", "warning", client)
    what = "this state" + (f", pins {', '.join(names)}" if names and whole
                           else " (without pins)" if names else "")
    page.call("copy", link)
    page.notify("Link copied", f"Paste it anywhere: it reopens {what} and the view (the token, "
                "if the server needs one, is not in it).", "success", client)
